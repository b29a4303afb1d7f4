//! Aerodynamic drag beyond the thesis: rotor drag (the "H-force") with its
//! induced-inflow term, and parasitic body drag, acting on the velocity
//! relative to the air.
//!
//! The thesis has no drag at all (§3 writes only thrust, the rotor moment
//! `k_M u` and gravity), so a type II vehicle spins up for ever. Real
//! vehicles settle at a steady spin (Mueller & D'Andrea, "Relaxed hover
//! solutions for multicopters: application to algorithmic redundancy and
//! novel vehicles", IJRR 35(8), 2016). The model is RotorPy's
//! (Folk, Paulos, Kumar, "RotorPy: A Python-based multirotor simulator with
//! aerodynamics for education and research", arXiv:2306.04485, 2023;
//! `rotorpy/vehicles/multirotor.py`, `compute_body_wrench`):
//!
//! * at each hub `i` (body position `r_i`, rotor speed `ω_i` in rad/s) the
//!   local airspeed is `v_i = v_b + Ω × r_i`, `v_b = Bᵀ (ṙ − w)` the body
//!   airspeed (`w` the wind, inertial) and `Ω` the body rates;
//! * rotor drag `H_i = −ω_i diag(k_d, k_d, k_z) v_i` acts at the hub
//!   (k_d: the in-plane H-force, the blade-flapping / rotor-drag effect that
//!   Faessler, Franchi, Scaramuzza, RA-L 3(2), 2018 write as a drag linear in
//!   velocity and rotor speed; k_z: the induced-inflow change along the rotor
//!   axis);
//! * parasitic drag `D = −|v_b| diag(c_x, c_y, c_z) v_b` acts at the centre of mass;
//! * the body wrench is `F = Σ H_i + D`, `τ = Σ r_i × H_i`.
//!
//! (RotorPy's translational lift `k_h` and flapping moment `k_flap` are not
//! drag and are left out; its Hummingbird sets `k_flap = 0`.)
//!
//! Every term does negative work in the air's frame: the power
//! `F·v_b + τ·Ω = −Σ ω_i v_iᵀ K v_i − |v_b| v_bᵀ C v_b ≤ 0` ([`AeroWrench`]
//! and the proptest `drag_never_does_positive_work`).
//!
//! Coefficients: RotorPy's AscTec Hummingbird (`hummingbird_params.py`:
//! k_d = 1.19e−4, k_z = 2.32e−4 kg/rad, c = (0.5e−2, 0.5e−2, 1e−2) N/(m/s)²,
//! k_η = 5.57e−6 N/(rad/s)², arm 0.17 m), scaled to the thesis's rotors by
//! geometric similarity at the same air density: thrust `k_η ∝ ρ R⁴` and
//! H-force `k_d, k_z ∝ ρ R³` (blade element: the H-force coefficient grows
//! with the advance ratio μ = v/(ωR), so `H ∝ ρ π R² (ωR)² · v/(ωR)`), hence
//! `k_d ∝ k_η^{3/4}`; body drag `c ∝` frontal area `∝ ℓ²`. See
//! [`RotorDrag::thesis_scaled`] and docs/physics.md.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::ModelError;

/// rpm → rad/s.
pub const RPM_TO_RAD_S: f64 = std::f64::consts::PI / 30.0;

/// RotorPy's Hummingbird (`hummingbird_params.py`): rotor drag coefficient (kg/rad).
pub const HUMMINGBIRD_K_D: f64 = 1.19e-4;
/// RotorPy's Hummingbird: induced-inflow coefficient (kg/rad).
pub const HUMMINGBIRD_K_Z: f64 = 2.32e-4;
/// RotorPy's Hummingbird: parasitic drag (N/(m/s)²), body x, y, z.
pub const HUMMINGBIRD_C_D: [f64; 3] = [0.5e-2, 0.5e-2, 1e-2];
/// RotorPy's Hummingbird: thrust coefficient (N/(rad/s)²).
pub const HUMMINGBIRD_K_ETA: f64 = 5.57e-6;
/// RotorPy's Hummingbird: arm length (m).
pub const HUMMINGBIRD_ARM: f64 = 0.17;

/// The drag coefficients of one vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorDrag {
    /// In-plane rotor drag (H-force) coefficient k_d (N per (rad/s · m/s) = kg/rad).
    pub k_d: f64,
    /// Induced-inflow coefficient k_z along the rotor axis (kg/rad).
    pub k_z: f64,
    /// Parasitic body drag c_x, c_y, c_z (N/(m/s)²).
    #[serde(default)]
    pub c_d: [f64; 3],
}

impl RotorDrag {
    /// The Hummingbird's coefficients scaled to a rotor of thrust coefficient
    /// `k_f` (N/rpm²) on arms of length `arm` (m): `k_d, k_z × (k_F/k_η,HB)^{3/4}`,
    /// `c_d × (ℓ/ℓ_HB)²` (geometric similarity, see the module docs).
    pub fn scaled(k_f_per_rpm2: f64, arm: f64) -> Self {
        let k_f = k_f_per_rpm2 / (RPM_TO_RAD_S * RPM_TO_RAD_S);
        let rotor = (k_f / HUMMINGBIRD_K_ETA).powf(0.75);
        let body = (arm / HUMMINGBIRD_ARM).powi(2);
        RotorDrag {
            k_d: HUMMINGBIRD_K_D * rotor,
            k_z: HUMMINGBIRD_K_Z * rotor,
            c_d: HUMMINGBIRD_C_D.map(|c| c * body),
        }
    }

    /// Every coefficient multiplied by `factor` (the 0.5×, 2× studies).
    pub fn times(self, factor: f64) -> Self {
        RotorDrag {
            k_d: self.k_d * factor,
            k_z: self.k_z * factor,
            c_d: self.c_d.map(|c| c * factor),
        }
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, v) in [
            ("drag.k_d", self.k_d),
            ("drag.k_z", self.k_z),
            ("drag.c_d[0]", self.c_d[0]),
            ("drag.c_d[1]", self.c_d[1]),
            ("drag.c_d[2]", self.c_d[2]),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: name.into(),
                    reason: format!("must be finite and ≥ 0, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// The aerodynamic force and torque on the body (body frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AeroWrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

impl AeroWrench {
    /// The power of the wrench in the air's frame, `F·v_b + τ·Ω` (W); never positive.
    pub fn power(&self, body_airspeed: &Vector3<f64>, body_rates: &Vector3<f64>) -> f64 {
        self.force.dot(body_airspeed) + self.torque.dot(body_rates)
    }
}

/// The drag of a vehicle with its hubs at `hubs` (body frame, m).
#[derive(Debug, Clone, PartialEq)]
pub struct DragModel {
    pub coefficients: RotorDrag,
    /// Hub positions r_i in the body frame (m), one per motor slot.
    pub hubs: Vec<Vector3<f64>>,
}

impl DragModel {
    /// The wrench for body airspeed `v_b`, body rates `Ω` and rotor speeds `ω_i`
    /// (rad/s, ≥ 0; one per hub).
    #[inline]
    pub fn wrench(
        &self,
        v_b: &Vector3<f64>,
        omega: &Vector3<f64>,
        rotor_rad_s: &[f64],
    ) -> AeroWrench {
        let c = &self.coefficients;
        let speed = v_b.norm();
        let mut force = Vector3::new(
            -speed * c.c_d[0] * v_b.x,
            -speed * c.c_d[1] * v_b.y,
            -speed * c.c_d[2] * v_b.z,
        );
        let mut torque = Vector3::zeros();
        for (i, &w) in rotor_rad_s.iter().enumerate().take(self.hubs.len()) {
            let rotor = self.rotor_wrench(i, v_b, omega, w);
            force += rotor.force;
            torque += rotor.torque;
        }
        AeroWrench { force, torque }
    }

    /// One term of [`DragModel::wrench`]'s sum: the rotor drag `H_i` of hub
    /// `i` alone at speed `w` (rad/s) and its torque `r_i × H_i`; zero for
    /// `w ≤ 0` or a hub that does not exist. What a motor's loss takes away
    /// besides its thrust and moment (the detector's signatures).
    #[inline]
    pub fn rotor_wrench(
        &self,
        i: usize,
        v_b: &Vector3<f64>,
        omega: &Vector3<f64>,
        w: f64,
    ) -> AeroWrench {
        let Some(r) = self.hubs.get(i).filter(|_| w > 0.0) else {
            return AeroWrench::default();
        };
        let c = &self.coefficients;
        let v = v_b + omega.cross(r);
        let h = Vector3::new(-w * c.k_d * v.x, -w * c.k_d * v.y, -w * c.k_z * v.z);
        AeroWrench {
            force: h,
            torque: r.cross(&h),
        }
    }

    /// Yaw damping `γ = −∂τ_z/∂r` (N m s/rad) at rotor speeds `ω_i` (rad/s),
    /// for hubs in the plane of the centre of mass: `k_d Σ ω_i (x_i² + y_i²)`.
    pub fn yaw_damping(&self, rotor_rad_s: &[f64]) -> f64 {
        self.hubs
            .iter()
            .zip(rotor_rad_s)
            .map(|(r, &w)| self.coefficients.k_d * w.max(0.0) * (r.x * r.x + r.y * r.y))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_rule_gives_the_documented_coefficients() {
        let d = RotorDrag::thesis_scaled();
        assert!((d.k_d - 2.666e-4).abs() < 1e-7, "{}", d.k_d);
        assert!((d.k_z - 5.197e-4).abs() < 1e-7, "{}", d.k_z);
        assert!((d.c_d[0] - 0.02305).abs() < 1e-5, "{:?}", d.c_d);
        // the Hummingbird scaled to itself is itself
        let hb = RotorDrag::scaled(
            HUMMINGBIRD_K_ETA * RPM_TO_RAD_S * RPM_TO_RAD_S,
            HUMMINGBIRD_ARM,
        );
        assert!((hb.k_d - HUMMINGBIRD_K_D).abs() < 1e-15);
        assert!((hb.c_d[2] - HUMMINGBIRD_C_D[2]).abs() < 1e-15);
        assert!(RotorDrag { k_d: -1.0, ..d }.validate().is_err());
    }

    #[test]
    fn a_pure_spin_is_damped_about_the_spin_axis_only() {
        let l = 0.365;
        let m = DragModel {
            coefficients: RotorDrag::thesis_scaled(),
            hubs: vec![
                Vector3::new(-l, 0.0, 0.0),
                Vector3::new(0.0, -l, 0.0),
                Vector3::new(l, 0.0, 0.0),
                Vector3::new(0.0, l, 0.0),
            ],
        };
        let w = [500.0; 4];
        let r = 8.0;
        let a = m.wrench(&Vector3::zeros(), &Vector3::new(0.0, 0.0, r), &w);
        assert!(a.force.norm() < 1e-12, "{}", a.force);
        assert!(a.torque.x.abs() < 1e-15 && a.torque.y.abs() < 1e-15);
        assert!((a.torque.z + m.yaw_damping(&w) * r).abs() < 1e-12);
        assert!(a.power(&Vector3::zeros(), &Vector3::new(0.0, 0.0, r)) < 0.0);
    }

    #[test]
    fn the_wrench_is_the_body_drag_and_each_rotor_s_term() {
        let l = 0.365;
        let m = DragModel {
            coefficients: RotorDrag::thesis_scaled(),
            hubs: vec![
                Vector3::new(-l, 0.0, 0.0),
                Vector3::new(0.0, -l, 0.0),
                Vector3::new(l, 0.0, 0.0),
                Vector3::new(0.0, l, 0.0),
            ],
        };
        let (v, om) = (Vector3::new(3.0, -1.0, 0.5), Vector3::new(5.0, 66.0, 2.0));
        let w = [900.0, 0.0, 1000.0, 700.0];
        let whole = m.wrench(&v, &om, &w);
        let body = m.wrench(&v, &om, &[0.0; 4]);
        let (mut f, mut t) = (body.force, body.torque);
        for (i, &wi) in w.iter().enumerate() {
            let r = m.rotor_wrench(i, &v, &om, wi);
            f += r.force;
            t += r.torque;
        }
        assert!((f - whole.force).norm() < 1e-12 && (t - whole.torque).norm() < 1e-12);
        // a stopped rotor and a hub that does not exist give nothing
        assert_eq!(m.rotor_wrench(1, &v, &om, 0.0), AeroWrench::default());
        assert_eq!(m.rotor_wrench(7, &v, &om, 500.0), AeroWrench::default());
        // at 66 rad/s the hubs move at ~24 m/s: the H-force is of the order of a thrust
        assert!(m.rotor_wrench(0, &v, &om, 1000.0).force.norm() > 5.0);
    }
}
