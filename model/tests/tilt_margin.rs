//! Operating points with margin ([`multirotor_model::tilt_margin`], beyond
//! the thesis; docs/physics.md "Operating points with margin"): the search
//! over the static operating points of the remaining motors, its LP against
//! independent per-direction LPs, the sets it moves and flies, and the sets
//! where no static point has a margin.

use multirotor_model::scenario::{run, stabilizer_for, Scenario, StabilizerConfig};
use multirotor_model::tilt_margin::DIRECTIONS;
use multirotor_model::{
    Allocation, Allocator, Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind, Method,
    RowSet,
};

fn solve(frame: Frame, kind: FrameKind, failed: &[u32]) -> Allocation {
    Allocator::new(frame, FaultSet::new(kind, failed).unwrap())
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap()
}

/// Octo {1,3,5}: type I by rank, but no input within the limits holds yaw
/// too, so the thesis's allocation is infeasible (and stays so in the
/// thesis's model). Giving up yaw, the search finds a static point with
/// every motor inside its limits and a tilt margin of 223.5 rad/s²; it spins
/// at ψ̇* with drag. Flown from ±0.01 rad pitch and roll it takes the tilt
/// back below 1e-3 rad within 10 s, in the air, at its spin.
#[test]
fn octo_135_is_flown_at_its_margin_point_and_takes_back_tilts() {
    let kind = FrameKind::Octo;
    let thesis = solve(Frame::thesis(kind), kind, &[1, 3, 5]);
    assert_eq!(
        thesis.fault_type,
        FaultType::Infeasible,
        "{}",
        thesis.message
    );
    let off = Allocator::new(
        Frame::physical(kind),
        FaultSet::new(kind, &[1, 3, 5]).unwrap(),
    )
    .unwrap()
    .with_tilt_margin_search(false)
    .solve(&FlightState::hover())
    .unwrap();
    assert_eq!(off.fault_type, FaultType::Infeasible, "search off");
    let a = solve(Frame::physical(kind), kind, &[1, 3, 5]);
    assert_eq!(a.method, Some(Method::TiltMargin), "{}", a.message);
    assert_eq!(
        (a.fault_type, a.rows),
        (FaultType::TypeII, Some(RowSet::NoYaw))
    );
    assert!(
        (a.tilt_margin - 223.5).abs() < 0.1,
        "tilt margin {}",
        a.tilt_margin
    );
    assert!(a.message.contains("largest tilt margin"), "{}", a.message);
    let spin = a.psi_dot_equilibrium.unwrap();
    assert!(spin.abs() > 1.0, "ψ̇* = {spin}");
    // a static point: thrust = weight, no roll or pitch torque, every motor
    // within its limits, the failed ones at 0
    let frame = Frame::physical(kind);
    let p = frame.params();
    let u = a.u.unwrap();
    let thrust: f64 = u.iter().sum::<f64>() * p.k_f;
    assert!((thrust - p.mass * p.g).abs() < 1e-7 * p.mass * p.g);
    let tau = FaultSet::new(kind, &[1, 3, 5])
        .unwrap()
        .delete_columns(frame.s_rot())
        * u;
    assert!(tau[0].abs() < 1e-6 && tau[1].abs() < 1e-6, "{tau:?}");
    for j in 0..8 {
        if [0, 2, 4].contains(&j) {
            assert_eq!(u[j], 0.0);
        } else {
            assert!(
                u[j] > p.u_min + 0.1 * p.u_max && u[j] < 0.9 * p.u_max,
                "{u:?}"
            );
        }
    }
    for offset in [
        [0.0, 0.01, 0.0],
        [0.0, -0.01, 0.0],
        [0.0, 0.0, 0.01],
        [0.0, 0.0, -0.01],
    ] {
        let mut sc = Scenario::new(frame.clone(), FaultSet::new(kind, &[1, 3, 5]).unwrap());
        sc.duration = 10.0;
        sc.step = 2e-3;
        sc.initial_offset = offset;
        sc.stabilizer = Some(StabilizerConfig::default());
        let r = run(&sc, |_| {}).unwrap();
        assert!(r.stabilizer_error.is_none(), "{:?}", r.stabilizer_error);
        assert!(!r.cannot_hold && !r.on_ground, "{offset:?}");
        let s = r.final_state;
        let tilt = (s.x[1].cos() * s.x[2].cos()).clamp(-1.0, 1.0).acos();
        assert!(tilt < 1e-3, "{offset:?}: tilt {tilt}");
        assert!(
            (s.r[2] - 3.0).abs() < 0.05,
            "{offset:?}: altitude {}",
            s.r[2]
        );
        assert!(
            (s.xdot[0] - spin).abs() < 0.02 * spin.abs(),
            "{offset:?}: ψ̇ = {} vs ψ̇* = {spin}",
            s.xdot[0]
        );
    }
}

/// The joint LP's margin equals the smallest of four independent LPs: the
/// per-direction LPs on the allocation's rows ([`OperatingPoints::reach`])
/// and the stabilizer's own LPs on the linearization's G
/// ([`multirotor_model::FeedbackLaw::tilt_reach`]), for every feasible
/// thesis fault set at its published point (the thesis's or the one moved
/// to). Hexa {1} is not trivially 0 (122.1 rad/s²), although holding yaw in
/// each δu would leave a direction out of reach (its yaw authority is
/// one-sided), which is why the margin leaves yaw free.
#[test]
fn the_margin_lp_equals_each_directions_own_lp() {
    let mut checked = 0;
    for kind in FrameKind::ALL {
        for faults in FaultSet::all_in_thesis(kind) {
            let frame = Frame::physical(kind);
            let al = Allocator::new(frame.clone(), faults).unwrap();
            let a = al.solve(&FlightState::hover()).unwrap();
            let Some(u) = a.u else { continue };
            let (rows, b) = al.physical_rows(&FlightState::hover()).unwrap();
            let ops = al.operating_points(&rows, b);
            let eps = ops.tolerance();
            let per_direction = DIRECTIONS
                .iter()
                .map(|&d| ops.reach(&u, false, d).unwrap())
                .fold(f64::INFINITY, f64::min);
            let law = stabilizer_for(
                &Dynamics::new(frame.clone(), faults).unwrap(),
                &a,
                &StabilizerConfig::default(),
            )
            .unwrap();
            let from_g = law.tilt_reach().into_iter().fold(f64::INFINITY, f64::min);
            let tol = 1e-6 * a.tilt_margin.max(1.0) + eps;
            for (name, m) in [("per direction", per_direction), ("G", from_g)] {
                assert!(
                    (m.max(0.0) - a.tilt_margin).abs() < tol.max(1e-6 * m.abs()),
                    "{kind} {}: joint LP {} vs {name} {m}",
                    faults.label(),
                    a.tilt_margin
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 232, "feasible thesis sets in the physical model");
    let a = solve(Frame::physical(FrameKind::Hexa), FrameKind::Hexa, &[1]);
    assert!((a.tilt_margin - 122.12).abs() < 0.01, "{}", a.tilt_margin);
    let al = Allocator::new(
        Frame::physical(FrameKind::Hexa),
        FaultSet::new(FrameKind::Hexa, &[1]).unwrap(),
    )
    .unwrap();
    let (rows, b) = al.physical_rows(&FlightState::hover()).unwrap();
    let ops = al.operating_points(&rows, b);
    let held_yaw = DIRECTIONS
        .iter()
        .map(|&d| ops.reach(&a.u.unwrap(), true, d).unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(held_yaw <= ops.tolerance(), "yaw held: {held_yaw}");
}

/// The 18 hexa sets that cannot hold (the adjacent pairs and the twelve
/// triples whose survivors' yaw torques cancel) have margin 0 at every
/// static operating point, keeping yaw or giving it up: the LP's optimum is
/// 0 although static points exist. Their allocation stays the thesis's and
/// says margin 0. The optimum is a real one: the same LP finds 122.1 rad/s²
/// for hexa {1,3}.
#[test]
fn sets_that_cannot_hold_have_margin_zero_at_every_static_point() {
    let kind = FrameKind::Hexa;
    let frame = Frame::physical(kind);
    let adjacent = [[1u32, 2], [2, 3], [3, 4], [4, 5], [5, 6], [1, 6]];
    let triples = [
        [1u32, 2, 4],
        [1, 2, 5],
        [1, 3, 4],
        [1, 3, 6],
        [1, 4, 5],
        [1, 4, 6],
        [2, 3, 5],
        [2, 3, 6],
        [2, 4, 5],
        [2, 5, 6],
        [3, 4, 6],
        [3, 5, 6],
    ];
    let sets = adjacent
        .iter()
        .map(|s| s.to_vec())
        .chain(triples.iter().map(|s| s.to_vec()));
    let mut n = 0;
    for failed in sets {
        let faults = FaultSet::new(kind, &failed).unwrap();
        let al = Allocator::new(frame.clone(), faults).unwrap();
        let a = al.solve(&FlightState::hover()).unwrap();
        assert!(a.is_feasible(), "{failed:?}");
        assert_ne!(a.method, Some(Method::TiltMargin), "{failed:?}");
        assert_eq!(a.tilt_margin, 0.0, "{failed:?}");
        let (rows, b) = al.physical_rows(&FlightState::hover()).unwrap();
        let ops = al.operating_points(&rows, b);
        let free = ops.best(false).expect("static points exist giving up yaw");
        assert!(
            free.margin <= ops.tolerance(),
            "{failed:?}: {}",
            free.margin
        );
        if failed.len() == 2 {
            let kept = ops.best(true).expect("the thesis's point keeps yaw");
            assert!(
                kept.margin <= ops.tolerance(),
                "{failed:?}: {}",
                kept.margin
            );
            // the two motors beside the gap sit at u_min at every static point
            let (j, k) = (
                ((failed[0] + 2) % 6) as usize,
                ((failed[0] + 3) % 6) as usize,
            );
            let beside = if failed == [1, 6] { (2, 3) } else { (j, k) };
            for m in [beside.0, beside.1] {
                let (_, hi) = ops.input_range(m, false).unwrap();
                assert!(
                    hi <= 1e-6 * frame.params().u_max,
                    "{failed:?}: motor {}",
                    m + 1
                );
            }
        }
        n += 1;
    }
    assert_eq!(n, 18);
    let a = solve(frame, kind, &[1, 3]);
    assert!((a.tilt_margin - 122.12).abs() < 0.01, "{}", a.tilt_margin);
}
