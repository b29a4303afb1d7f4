//! Wind: a constant mean plus, optionally, seeded Dryden turbulence (beyond
//! the thesis). It acts only through the drag of [`multirotor_thesis::aero`], on the
//! velocity relative to the air.
//!
//! Turbulence is the Dryden model of MIL-HDBK-1797 (low altitude, below
//! 1000 ft) as MATLAB's "Dryden Wind Turbulence Model" block implements it:
//! with h the altitude in feet and W20 the wind speed at 20 ft,
//! `σ_w = 0.1 W20`, `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`,
//! `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2` (ft), and the forming
//! filters, V the mean airspeed,
//! `H_u(s) = σ_u √(2L_u/(πV)) / (1 + (L_u/V) s)`,
//! `H_v(s) = σ_v √(L_v/(πV)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²` (and `H_w` alike),
//! driven by unit white noise. u is along the mean wind, v across it, w up.
//! Here W20 is the mean wind's speed, or the intensity's ([`Turbulence`]:
//! light, moderate, severe = 15, 30, 45 kt), and V = max(mean speed, 1 m/s) (a hovering
//! vehicle's airspeed is the wind's); the noise is a seeded xorshift64* with
//! Box–Muller, so a run is reproducible.

use multirotor_thesis::error::ModelError;

/// Feet → metres.
const FT: f64 = 0.3048;

/// Mixed into a seed to give the generator's state.
const SEED_MIX: u64 = 0x9E37_79B9_7F4A_7C15;

/// A small seeded generator of standard normal numbers (xorshift64*, Box–Muller).
#[derive(Debug, Clone)]
pub(crate) struct Normal {
    state: u64,
    spare: Option<f64>,
}

impl Normal {
    /// Every seed its own numbers: the state is `seed ^ SEED_MIX`, a
    /// bijection, except that the one seed it maps to 0 (which xorshift
    /// cannot take) gives seed 0's numbers. (Until issue 23 the state was
    /// `seed ^ SEED_MIX | 1`, which dropped the seed's lowest bit: seeds 2k
    /// and 2k + 1 gave the same numbers. Even seeds keep theirs.)
    pub(crate) fn new(seed: u64) -> Self {
        let state = match seed ^ SEED_MIX {
            0 => SEED_MIX,
            s => s,
        };
        Normal { state, spare: None }
    }
    fn uniform(&mut self) -> f64 {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        // 53 random bits in (0, 1)
        ((x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub(crate) fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// The turbulence intensities of MIL-HDBK-1797's low-altitude model: the
/// wind speed at 20 ft, W20 = 15, 30 and 45 kt (MIL-F-8785C, 3.7.3.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turbulence {
    Light,
    Moderate,
    Severe,
}

/// A knot in m/s.
const KNOT: f64 = 0.514_444;

impl Turbulence {
    /// W20 (m/s).
    pub fn w20(self) -> f64 {
        KNOT * match self {
            Turbulence::Light => 15.0,
            Turbulence::Moderate => 30.0,
            Turbulence::Severe => 45.0,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Turbulence::Light => "light",
            Turbulence::Moderate => "moderate",
            Turbulence::Severe => "severe",
        }
    }
}

impl std::str::FromStr for Turbulence {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, ModelError> {
        match s {
            "light" => Ok(Turbulence::Light),
            "moderate" => Ok(Turbulence::Moderate),
            "severe" => Ok(Turbulence::Severe),
            other => Err(ModelError::InvalidParameter {
                name: "turbulence".into(),
                reason: format!("unknown `{other}` (expected light, moderate or severe)"),
            }),
        }
    }
}

/// A discrete gust of the "1 − cosine" shape (MIL-F-8785C, 3.7.3.3; here
/// the full pulse, up and back down): from `start` (s) for `duration` (s)
/// the wind gains `peak/2 · (1 − cos(2π (t − start)/duration))` (m/s,
/// world frame), `peak` at the middle, nothing before or after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gust {
    pub start: f64,
    pub duration: f64,
    pub peak: [f64; 3],
}

impl Gust {
    /// Refuse a gust that is not finite, starts before 0 or lasts no time.
    pub fn validate(&self) -> Result<(), ModelError> {
        let ok = self.start.is_finite()
            && self.start >= 0.0
            && self.duration.is_finite()
            && self.duration > 0.0
            && self.peak.iter().all(|v| v.is_finite());
        if ok {
            Ok(())
        } else {
            Err(ModelError::InvalidParameter {
                name: "gust".into(),
                reason: format!(
                    "needs a start ≥ 0 s, a duration > 0 s and a finite peak, got {self:?}"
                ),
            })
        }
    }

    /// The gust's wind (m/s, world frame) at `t`.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let tau = (t - self.start) / self.duration;
        if !(0.0..=1.0).contains(&tau) {
            return [0.0; 3];
        }
        let k = 0.5 * (1.0 - (std::f64::consts::TAU * tau).cos());
        self.peak.map(|p| p * k)
    }
}

/// Dryden turbulence about a mean wind (see the module docs).
#[derive(Debug, Clone)]
pub struct Dryden {
    /// Unit vectors of u (along the mean wind), v (across), w (up), inertial.
    axes: [[f64; 3]; 3],
    sigma: [f64; 3],
    /// L/V (s) per axis.
    tau: [f64; 3],
    /// Filter states: u first order; v, w second order (two each).
    x_u: f64,
    x_v: [f64; 2],
    x_w: [f64; 2],
    noise: Normal,
}

impl Dryden {
    /// Turbulence for the mean wind `mean` (m/s, inertial) at `altitude` (m), seeded.
    pub fn new(mean: [f64; 3], altitude: f64, seed: u64) -> Result<Self, ModelError> {
        Self::with_intensity(mean, altitude, None, seed)
    }

    /// Turbulence of an intensity ([`Turbulence`]: W20 given) about the mean
    /// wind `mean` (its direction and airspeed); None: W20 = the mean wind's speed.
    pub fn with_intensity(
        mean: [f64; 3],
        altitude: f64,
        intensity: Option<Turbulence>,
        seed: u64,
    ) -> Result<Self, ModelError> {
        for v in mean {
            multirotor_thesis::error::finite("wind", v)?;
        }
        multirotor_thesis::error::finite("altitude", altitude)?;
        let speed = (mean[0] * mean[0] + mean[1] * mean[1]).sqrt();
        let w20 = intensity.map_or(speed, Turbulence::w20);
        let h = (altitude.max(0.5) / FT).min(1000.0);
        let sigma_w = 0.1 * w20;
        let ratio = (0.177 + 0.000823 * h).powf(0.4);
        let sigma_uv = sigma_w / ratio;
        let l_w = h * FT;
        let l_uv = h / (0.177 + 0.000823 * h).powf(1.2) * FT;
        let v = speed.max(1.0);
        let along = if speed > 0.0 {
            [mean[0] / speed, mean[1] / speed, 0.0]
        } else {
            [1.0, 0.0, 0.0]
        };
        Ok(Dryden {
            axes: [along, [-along[1], along[0], 0.0], [0.0, 0.0, 1.0]],
            sigma: [sigma_uv, sigma_uv, sigma_w],
            tau: [l_uv / v, l_uv / v, l_w / v],
            x_u: 0.0,
            x_v: [0.0; 2],
            x_w: [0.0; 2],
            noise: Normal::new(seed),
        })
    }

    /// Standard deviations σ_u, σ_v, σ_w (m/s).
    pub fn sigma(&self) -> [f64; 3] {
        self.sigma
    }

    /// Advance the forming filters by `h` (s) and give the gust (m/s, inertial).
    pub fn step(&mut self, h: f64) -> [f64; 3] {
        // white noise sampled at h, of intensity π so that ∫₀^∞ |H(jω)|² dω = σ²
        // (the handbook's one-sided spectra): N(0, π/h)
        let scale = (std::f64::consts::PI / h.max(1e-9)).sqrt();
        let n = [
            self.noise.sample() * scale,
            self.noise.sample() * scale,
            self.noise.sample() * scale,
        ];
        // u: τ ẋ = −x + σ √(2τ/π) n, exact for the step
        let (t, s) = (self.tau[0], self.sigma[0]);
        let a = (-h / t).exp();
        self.x_u = a * self.x_u + (1.0 - a) * s * (2.0 * t / std::f64::consts::PI).sqrt() * n[0];
        let gu = self.x_u;
        let second = |x: &mut [f64; 2], t: f64, s: f64, n: f64| {
            // (1 + √3 τ s)/(1 + τ s)² as two first-order lags: y = x2 + √3 τ ẋ2
            let k = s * (t / std::f64::consts::PI).sqrt();
            let a = (-h / t).exp();
            let x1 = a * x[0] + (1.0 - a) * k * n;
            let x2 = a * x[1] + (1.0 - a) * x1;
            let x2dot = (x1 - x2) / t;
            x[0] = x1;
            x[1] = x2;
            x2 + 3f64.sqrt() * t * x2dot
        };
        let gv = second(&mut self.x_v, self.tau[1], self.sigma[1], n[1]);
        let gw = second(&mut self.x_w, self.tau[2], self.sigma[2], n[2]);
        let mut g = [0.0; 3];
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = self.axes[0][i] * gu + self.axes[1][i] * gv + self.axes[2][i] * gw;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gust_rises_to_its_peak_at_the_middle_and_is_gone_after() {
        let g = Gust {
            start: 1.0,
            duration: 2.0,
            peak: [4.0, 0.0, -1.0],
        };
        assert!(g.validate().is_ok());
        assert_eq!(g.at(0.99), [0.0; 3]);
        assert_eq!(g.at(3.01), [0.0; 3]);
        let m = g.at(2.0);
        assert!((m[0] - 4.0).abs() < 1e-12 && (m[2] + 1.0).abs() < 1e-12);
        assert!((g.at(1.5)[0] - 2.0).abs() < 1e-12);
        assert!(Gust { duration: 0.0, ..g }.validate().is_err());
    }

    #[test]
    fn turbulence_is_seeded_and_has_the_dryden_intensity() {
        let mut a = Dryden::new([5.0, 0.0, 0.0], 3.0, 7).unwrap();
        let mut b = Dryden::new([5.0, 0.0, 0.0], 3.0, 7).unwrap();
        let h = 1e-2;
        let n = 400_000;
        let mut sum2 = [0.0f64; 3];
        for _ in 0..n {
            let ga = a.step(h);
            assert_eq!(ga, b.step(h), "same seed, same gusts");
            for i in 0..3 {
                sum2[i] += ga[i] * ga[i];
            }
        }
        let s = a.sigma();
        // σ_w = 0.1 · 5 m/s; σ_u ≈ 1.96 σ_w at 10 ft
        assert!((s[2] - 0.5).abs() < 1e-12);
        assert!((s[0] / s[2] - 1.963).abs() < 0.01, "{:?}", s);
        for i in 0..3 {
            let rms = (sum2[i] / n as f64).sqrt();
            assert!(
                (rms / s[i] - 1.0).abs() < 0.2,
                "axis {i}: rms {rms} vs σ {}",
                s[i]
            );
        }
        let mut c = Dryden::new([5.0, 0.0, 0.0], 3.0, 8).unwrap();
        assert_ne!(
            c.step(h),
            Dryden::new([5.0, 0.0, 0.0], 3.0, 7).unwrap().step(h)
        );
        // every seed its own turbulence: 2k and 2k + 1 too (they were the same)
        for k in [0u64, 1, 2, 21] {
            let first = |seed| Dryden::new([5.0, 0.0, 0.0], 3.0, seed).unwrap().step(h);
            assert_ne!(
                first(2 * k),
                first(2 * k + 1),
                "seeds {} and {}",
                2 * k,
                2 * k + 1
            );
        }
        // even seeds keep the numbers they had (state seed ^ SEED_MIX, odd)
        let mut old = Normal::new(0);
        old.state = 0x9E37_79B9_7F4A_7C15 | 1;
        assert_eq!(Normal::new(0).uniform(), old.uniform());
        // no mean wind, no turbulence
        let mut calm = Dryden::new([0.0; 3], 3.0, 1).unwrap();
        assert_eq!(calm.step(h), [0.0; 3]);
    }
}
