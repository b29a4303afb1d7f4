use multirotor_model::{scenario::{run, Scenario, StabilizerConfig}, FaultSet, Frame, FrameKind};
fn main() {
    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();
    let kind = match a[0] as u32 { 4 => FrameKind::Quad, 6 => FrameKind::Hexa, _ => FrameKind::Octo };
    let failed: Vec<u32> = a[7..].iter().map(|v| *v as u32).collect();
    let mut sc = Scenario::new(Frame::physical(kind), FaultSet::new(kind, &failed).unwrap());
    sc.initial_offset = [a[1], a[2], a[3]];
    sc.initial_body_rates = [a[4], a[5], a[6]];
    sc.initial_position = [0.0, 0.0, 50.0];
    sc.duration = 8.0; sc.step = 1e-3;
    sc.stabilizer = Some(StabilizerConfig::default());
    let mut n = 0;
    run(&sc, |s| {
        if n % 200 == 0 {
            let b = s.plant.rotation();
            let st = s.plant.state_vector();
            let w = s.plant.body_rates();
            let u: Vec<String> = s.command.iter().take(kind.motors()).map(|v| format!("{:.0}", v.max(0.0).sqrt())).collect();
            println!("t {:.2} tilt {:.3} rec {} z {:.2} vz {:.2} Ω [{:.2} {:.2} {:.2}] x [{:.2} {:.2} {:.2}] rpm {}", s.t, b[(2,2)].clamp(-1.0,1.0).acos(), s.recovering, st[8], st[11], w[0], w[1], w[2], st[0], st[1], st[2], u.join(" "));
        }
        n += 1;
    }).unwrap();
}
