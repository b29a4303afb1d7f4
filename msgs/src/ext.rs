//! Hand-written conveniences on generated types.

use crate::{builtin_interfaces, geometry_msgs, std_msgs};

const NANOS_PER_SEC: i64 = 1_000_000_000;

impl builtin_interfaces::Time {
    /// The time `nanos` nanoseconds after the epoch (negative allowed);
    /// `nanosec` stays in `[0, 1e9)` as ROS requires.
    pub fn from_nanos(nanos: i64) -> Self {
        Self {
            sec: nanos.div_euclid(NANOS_PER_SEC) as i32,
            nanosec: nanos.rem_euclid(NANOS_PER_SEC) as u32,
        }
    }

    /// Nanoseconds since the epoch.
    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * NANOS_PER_SEC + i64::from(self.nanosec)
    }

    /// The time `secs` seconds after the epoch, rounded to the nanosecond.
    pub fn from_secs_f64(secs: f64) -> Self {
        Self::from_nanos((secs * 1e9).round() as i64)
    }

    /// Seconds since the epoch.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The wall-clock time now (zero if the clock is before 1970).
    pub fn now() -> Self {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
    }
}

impl builtin_interfaces::Duration {
    /// A duration of `nanos` nanoseconds (negative allowed).
    pub fn from_nanos(nanos: i64) -> Self {
        Self {
            sec: nanos.div_euclid(NANOS_PER_SEC) as i32,
            nanosec: nanos.rem_euclid(NANOS_PER_SEC) as u32,
        }
    }

    /// Length in nanoseconds.
    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * NANOS_PER_SEC + i64::from(self.nanosec)
    }

    /// A duration of `secs` seconds, rounded to the nanosecond.
    pub fn from_secs_f64(secs: f64) -> Self {
        Self::from_nanos((secs * 1e9).round() as i64)
    }

    /// Length in seconds.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

impl std_msgs::Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: builtin_interfaces::Time, frame_id: impl Into<String>) -> Self {
        Self {
            stamp,
            frame_id: frame_id.into(),
        }
    }
}

impl geometry_msgs::Vector3 {
    /// `(x, y, z)`.
    pub fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

impl geometry_msgs::Point {
    /// `(x, y, z)`.
    pub fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

impl geometry_msgs::Quaternion {
    /// The quaternion `w + xi + yj + zk`.
    pub fn new(x: f64, y: f64, z: f64, w: f64) -> Self {
        Self { x, y, z, w }
    }

    /// The rotation of ZYX (yaw `psi`, pitch `theta`, roll `phi`) Euler
    /// angles, in radians: `R = Rz(psi) Ry(theta) Rx(phi)`.
    pub fn from_euler_zyx(psi: f64, theta: f64, phi: f64) -> Self {
        let (sy, cy) = (psi * 0.5).sin_cos();
        let (sp, cp) = (theta * 0.5).sin_cos();
        let (sr, cr) = (phi * 0.5).sin_cos();
        Self {
            w: cr * cp * cy + sr * sp * sy,
            x: sr * cp * cy - cr * sp * sy,
            y: cr * sp * cy + sr * cp * sy,
            z: cr * cp * sy - sr * sp * cy,
        }
    }
}
