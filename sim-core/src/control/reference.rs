//! What the controller tracks besides the wall: the motion along the path ([`PathPlan`], whose
//! speed is a parameter) and the desired force's time profile ([`ForceProfile`], a ramp or a
//! parabola added to f_d).

use serde::{Deserialize, Serialize};

/// Where the motion along the path starts and how far it goes. Its speed is a parameter
/// ([`super::ControlParams::path_speed_m_per_s`]); when the speed changes during a run the plan is
/// re-anchored where the reference is ([`PathPlan::reanchor`]), so that it does not jump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPlan {
    /// Path coordinate at the start, m.
    pub start_m: f64,
    /// When the motion starts, s.
    pub start_time_s: f64,
    /// Length of the motion, m.
    pub length_m: f64,
}

impl PathPlan {
    /// Desired path coordinate, velocity and acceleration at `t_s` for `speed_m_per_s`.
    pub fn at(&self, speed_m_per_s: f64, t_s: f64) -> (f64, f64, f64) {
        let duration = if speed_m_per_s > 0.0 {
            self.length_m / speed_m_per_s
        } else {
            0.0
        };
        let s = (t_s - self.start_time_s).clamp(0.0, duration);
        let moving = t_s >= self.start_time_s && t_s < self.start_time_s + duration;
        (
            self.start_m + speed_m_per_s * s,
            if moving { speed_m_per_s } else { 0.0 },
            0.0,
        )
    }

    /// True while the reference moves along the path.
    pub fn moving_at(&self, speed_m_per_s: f64, t_s: f64) -> bool {
        self.at(speed_m_per_s, t_s).1 != 0.0
    }

    /// Starts the rest of the path where the reference is at `t_s` (it moved at
    /// `old_speed_m_per_s` until then), so that a new speed does not make it jump.
    pub fn reanchor(&mut self, old_speed_m_per_s: f64, t_s: f64) {
        let (s_now, _, _) = self.at(old_speed_m_per_s, t_s);
        let travelled = s_now - self.start_m;
        self.length_m = (self.length_m - travelled).max(0.0);
        self.start_m = s_now;
        self.start_time_s = self.start_time_s.max(t_s);
    }
}

/// A time-varying force command (the paper mentions ramp and parabolic ones): an offset added to
/// f_d from `start_time_s` for `duration_s`, then held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ForceProfile {
    /// f_d is constant.
    #[default]
    Constant,
    /// `f_d + rate (t - start)`.
    Ramp {
        /// When the ramp starts, s.
        start_time_s: f64,
        /// N/s.
        rate_n_per_s: f64,
        /// How long it ramps, s.
        duration_s: f64,
    },
    /// `f_d + accel (t - start)^2 / 2`.
    Parabola {
        /// When it starts, s.
        start_time_s: f64,
        /// N/s^2.
        accel_n_per_s2: f64,
        /// How long it lasts, s.
        duration_s: f64,
    },
}

impl ForceProfile {
    /// The offset added to f_d at `t_s`, N.
    pub fn offset_n(&self, t_s: f64) -> f64 {
        match *self {
            Self::Constant => 0.0,
            Self::Ramp {
                start_time_s,
                rate_n_per_s,
                duration_s,
            } => rate_n_per_s * (t_s - start_time_s).clamp(0.0, duration_s),
            Self::Parabola {
                start_time_s,
                accel_n_per_s2,
                duration_s,
            } => 0.5 * accel_n_per_s2 * (t_s - start_time_s).clamp(0.0, duration_s).powi(2),
        }
    }

    /// The largest offset over the profile, N.
    pub fn max_offset_n(&self) -> f64 {
        match *self {
            Self::Constant => 0.0,
            Self::Ramp {
                start_time_s,
                duration_s,
                ..
            }
            | Self::Parabola {
                start_time_s,
                duration_s,
                ..
            } => self.offset_n(start_time_s + duration_s).max(0.0),
        }
    }
}
