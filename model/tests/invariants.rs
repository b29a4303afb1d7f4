//! Physical invariants and property tests of the allocation.

use multirotor_model::allocation::RowSet;
use multirotor_model::scenario::{run, Scenario, StabilizerConfig};
use multirotor_model::{
    Allocator, FaultSet, FaultType, FlightState, Frame, FrameKind, MotorVector,
};
use proptest::prelude::*;

/// Relative residual of each kept physical row: |P_i u − b_i| / (|P_i|·|u| + |b_i|).
fn worst_row_residual(alloc: &Allocator, fs: &FlightState, u: &MotorVector, rows: RowSet) -> f64 {
    let (p, b) = alloc.physical_rows(fs).unwrap();
    rows.rows()
        .iter()
        .map(|&i| {
            let row = p.row(i).transpose();
            let lhs = row.dot(u);
            let scale = row.abs().dot(&u.abs()) + b[i].abs();
            (lhs - b[i]).abs() / scale.max(1e-300)
        })
        .fold(0.0, f64::max)
}

fn kind_strategy() -> impl Strategy<Value = FrameKind> {
    prop_oneof![
        Just(FrameKind::Quad),
        Just(FrameKind::Hexa),
        Just(FrameKind::Octo)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, .. ProptestConfig::default() })]

    #[test]
    fn allocation_satisfies_its_rows_and_limits(
        kind in kind_strategy(),
        mask in any::<u8>(),
        theta in -0.6f64..0.6,
        phi in -0.6f64..0.6,
        psi_ddot in -3.0f64..3.0,
        theta_ddot in -5.0f64..5.0,
        phi_ddot in -5.0f64..5.0,
        c in -3.0f64..3.0,
    ) {
        let n = kind.motors();
        let mask = u16::from(if n == 8 { mask } else { mask & ((1u8 << n) - 1) });
        let faults = FaultSet::from_mask(kind, mask).unwrap();
        prop_assume!(faults.within_thesis());
        let frame = Frame::thesis(kind);
        let (u_min, u_max) = (frame.params().u_min, frame.params().u_max);
        let alloc = Allocator::new(frame, faults).unwrap();
        let fs = FlightState { theta, phi, psi_ddot, theta_ddot, phi_ddot, c };
        let a = alloc.solve(&fs).unwrap();
        if let (Some(u), Some(rows)) = (a.u, a.rows) {
            let res = worst_row_residual(&alloc, &fs, &u, rows);
            prop_assert!(res < 1e-9, "{} {:?}: residual {res:e} ({})", kind, faults.failed_motors(), a.message);
            for j in 0..n {
                if faults.is_failed(j) {
                    prop_assert_eq!(u[j], 0.0);
                } else {
                    prop_assert!(u[j] >= u_min && u[j] <= u_max, "u_{} = {:e}", j + 1, u[j]);
                }
            }
            prop_assert!(a.rpm().iter().all(|w| w.is_finite() && *w >= 0.0));
        } else {
            prop_assert_eq!(a.fault_type, FaultType::Infeasible);
            prop_assert!(!a.message.is_empty());
        }
    }
}

/// The reflection across the E1 axis maps motor k (0-based, angle 180° + k·360°/n)
/// to motor (n − k) mod n; it flips roll torque and keeps pitch, thrust and, since
/// mirrored motors have the same spin parity, the yaw moment.
fn mirror(kind: FrameKind, u: &MotorVector) -> MotorVector {
    let n = kind.motors();
    MotorVector::from_fn(|k, _| if k < n { u[(n - k) % n] } else { 0.0 })
}

#[test]
fn mirror_symmetric_commands_give_mirror_symmetric_speeds() {
    for kind in FrameKind::ALL {
        let alloc = Allocator::new(Frame::thesis(kind), FaultSet::none(kind)).unwrap();
        let cmd = FlightState {
            phi_ddot: 3.0,
            theta_ddot: 1.0,
            psi_ddot: 0.5,
            c: 0.4,
            ..Default::default()
        };
        let mirrored_cmd = FlightState {
            phi_ddot: -3.0,
            ..cmd
        };
        let a = alloc.solve(&cmd).unwrap().u.unwrap();
        let b = alloc.solve(&mirrored_cmd).unwrap().u.unwrap();
        // the physics is mirror symmetric: the mirrored inputs realize the mirrored command
        let res = worst_row_residual(&alloc, &mirrored_cmd, &mirror(kind, &a), RowSet::All);
        assert!(
            res < 1e-12,
            "{kind}: mirrored inputs miss the mirrored command by {res:e}"
        );
        // and where Q is mirror symmetric too (quad: no Q; octo (5.2)), so is the allocation;
        // the hexa's (5.1) is not (it ties motors 2=3 and 4=5, whose mirrors are 6=5 and 4=3)
        if kind != FrameKind::Hexa {
            let m = mirror(kind, &a);
            for k in 0..kind.motors() {
                assert!(
                    (m[k] - b[k]).abs() < 1e-9 * a.amax(),
                    "{kind} motor {}: {} vs {}",
                    k + 1,
                    m[k],
                    b[k]
                );
            }
        }
    }
}

#[test]
fn every_thesis_fault_set_is_classified_and_simulated_for_one_second() {
    let mut table = String::from("| frame | n | I | I (largest margin) | II | II (largest margin) | II (line, case D) | infeasible |\n|---|---|---|---|---|---|---|---|\n");
    for kind in FrameKind::ALL {
        let mut counts: std::collections::BTreeMap<(usize, &str), usize> =
            std::collections::BTreeMap::new();
        for faults in FaultSet::all_in_thesis(kind) {
            let frame = Frame::thesis(kind);
            let a = Allocator::new(frame.clone(), faults)
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            let class = match (a.fault_type, a.is_line_case(), a.method) {
                (FaultType::Infeasible, _, _) => "infeasible",
                (FaultType::TypeII, true, _) => "II (line, case D)",
                (t, _, Some(multirotor_model::Method::LargestMargin)) => {
                    if t == FaultType::TypeI {
                        "I (largest margin)"
                    } else {
                        "II (largest margin)"
                    }
                }
                (FaultType::TypeI, _, _) => "I",
                (FaultType::TypeII, _, _) => "II",
            };
            *counts.entry((faults.count(), class)).or_insert(0usize) += 1;
            let mut sc = Scenario::new(frame, faults);
            sc.duration = 1.0;
            sc.step = 5e-4;
            sc.stabilizer = Some(StabilizerConfig::default());
            let r = run(&sc, |_| {}).unwrap_or_else(|e| panic!("{kind} {}: {e}", faults.label()));
            assert!(r.final_state.r.iter().all(|v| v.is_finite()));
            if a.fault_type == FaultType::TypeI {
                assert!(
                    r.max_altitude_deviation < 0.05,
                    "{kind} {}: type I loses altitude {}",
                    faults.label(),
                    r.max_altitude_deviation
                );
            }
        }
        for n in 0..=kind.max_failures_in_thesis() {
            let c = |k: &str| counts.get(&(n, k)).copied().unwrap_or(0);
            table.push_str(&format!(
                "| {kind} | {n} | {} | {} | {} | {} | {} | {} |\n",
                c("I"),
                c("I (largest margin)"),
                c("II"),
                c("II (largest margin)"),
                c("II (line, case D)"),
                c("infeasible")
            ));
        }
    }
    eprintln!("{table}");
}
