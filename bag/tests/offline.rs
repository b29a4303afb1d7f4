//! The offline parts end to end: a scenario written as a bag, read back,
//! plotted, cut as if the writer had been killed, and recovered.

use multirotor_bag::{examples, plot, read_bag, read_lenient, recover, WriterOptions};
use multirotor_model::{FaultSet, Frame, FrameKind, Scenario, StabilizerConfig};
use multirotor_msgs::msg::{Allocation, MultirotorState};

fn hexa_scenario() -> Scenario {
    let mut sc = Scenario::new(
        Frame::thesis(FrameKind::Hexa),
        FaultSet::new(FrameKind::Hexa, &[1]).unwrap(),
    );
    sc.fail_at = Some(0.05);
    sc.duration = 0.2;
    sc.stabilizer = Some(StabilizerConfig::default());
    sc
}

#[test]
fn scenario_bag_reads_back_plots_and_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hexa.mcap");
    let w = examples::write_scenario(
        &hexa_scenario(),
        &path,
        examples::Rates::default(),
        &WriterOptions {
            chunk_size: 4 * 1024, // several chunks
            ..WriterOptions::default()
        },
    )
    .unwrap();
    assert!(w.stopped.is_none());
    let bag = read_bag(&path).unwrap();
    assert_eq!(bag.profile, "ros2");
    assert_eq!(bag.messages.len() as u64, w.messages);
    let states: Vec<(u64, MultirotorState)> = bag.decode("state").unwrap();
    assert_eq!(states.len(), 41); // 200 Hz over 0.2 s, both ends
    assert_eq!(states[1].1.header.stamp.as_secs_f64(), 0.005);
    let allocs: Vec<(u64, Allocation)> = bag.decode("/allocation").unwrap();
    assert_eq!(allocs.len(), 2);
    assert_eq!(allocs[1].1.failed_motors, vec![1]);
    // wrong type asked for: an error, not garbage
    assert!(bag.decode::<Allocation>("state").is_err());

    let s = plot::series(&bag).unwrap();
    assert_eq!(s.fault_at, Some(0.05));
    assert_eq!(s.rpm.len(), 6);
    let mut pngs = plot::plot_bag(&bag, &dir.path().join("plots"), (400, 300)).unwrap();
    // and the vehicle the bag flew, from its robot_description: the hexa written out
    let vehicle = pngs.pop().unwrap();
    assert_eq!(vehicle.file_name().unwrap(), "vehicle.yaml");
    let flown =
        multirotor_model::vehicle::from_text(&std::fs::read_to_string(&vehicle).unwrap()).unwrap();
    assert_eq!(flown.motors(), 6);
    assert_eq!(flown.label(), "hexa");
    assert_eq!(pngs.len(), 5);
    for p in pngs {
        assert_eq!(&std::fs::read(p).unwrap()[..4], b"\x89PNG");
    }

    // cut the file in the middle, as a SIGKILL would
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 4]).unwrap();
    assert!(read_bag(&cut)
        .unwrap_err()
        .to_string()
        .contains("bag recover"));
    let partial = read_lenient(&bytes[..bytes.len() / 4]).unwrap();
    assert!(!partial.complete && partial.error.is_some());
    assert!(
        !partial.messages.is_empty() && partial.messages.len() < bag.messages.len(),
        "{} of {} messages, {} bytes",
        partial.messages.len(),
        bag.messages.len(),
        bytes.len()
    );
    let fixed = dir.path().join("fixed.mcap");
    let r = recover::recover(&cut, &fixed).unwrap();
    assert_eq!(r.messages, partial.messages.len());
    let again = read_bag(&fixed).unwrap();
    assert_eq!(again.messages.len(), partial.messages.len());
    assert_eq!(again.topics.len(), bag.topics.len());
    let t = again.topic("state").unwrap();
    assert!(t.metadata["topic_type_hash"].starts_with("RIHS01_"));
    assert!(again.metadata.iter().any(|(n, _)| n == "rosbag2"));
}

#[test]
fn every_example_is_defined() {
    let all = examples::all().unwrap();
    assert_eq!(all.len(), 8);
    let mut names: Vec<_> = all.iter().map(|e| e.file).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 8);
}
