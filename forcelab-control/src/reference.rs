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
    /// Acceleration limit along the path, m/s^2 (infinite: the speed steps, as the paper's
    /// straight paths do).
    pub acceleration_m_per_s2: f64,
    /// Whether the motion starts from rest at `start_m` (false after a re-anchoring while
    /// moving: it goes on at the new speed).
    pub from_rest: bool,
}

/// Duration of one rest-to-rest piece of length `len` entered at `v0`, with top speed `v` and
/// acceleration `a`, and the evaluation of its (s, v, a) at time `tau` into it.
#[derive(Clone, Copy, Debug)]
struct Piece {
    v0: f64,
    peak: f64,
    accel: f64,
    decel: f64,
    t1: f64,
    t2: f64,
    t3: f64,
    d1: f64,
    d2: f64,
}

impl Piece {
    fn new(len: f64, v0: f64, v: f64, a: f64) -> Self {
        let v0 = v0.min(v);
        let mut peak = v.min(((2.0 * a * len + v0 * v0) / 2.0).sqrt()).max(v0);
        let mut decel = a;
        let mut d3 = (peak * peak / (2.0 * a)).min(len);
        // (Not `d1 + d3 > len`: for a triangular profile that sum equals len up to rounding.)
        if v0 * v0 > 2.0 * a * len * (1.0 + 1e-9) {
            // Entered too fast to stop at a: brake harder over the whole piece.
            peak = v0;
            d3 = len;
            decel = if len > 0.0 {
                v0 * v0 / (2.0 * len)
            } else {
                f64::INFINITY
            };
        }
        let d1 = (peak * peak - v0 * v0) / (2.0 * a);
        let d2 = (len - d1 - d3).max(0.0);
        Self {
            v0,
            peak,
            accel: a,
            decel,
            t1: (peak - v0) / a,
            t2: if peak > 0.0 { d2 / peak } else { 0.0 },
            t3: if decel.is_finite() && decel > 0.0 {
                peak / decel
            } else {
                0.0
            },
            d1,
            d2,
        }
    }

    fn duration(&self) -> f64 {
        self.t1 + self.t2 + self.t3
    }

    fn at(&self, tau: f64) -> (f64, f64, f64) {
        if tau < self.t1 {
            return (
                self.v0 * tau + 0.5 * self.accel * tau * tau,
                self.v0 + self.accel * tau,
                self.accel,
            );
        }
        let tau = tau - self.t1;
        if tau < self.t2 {
            return (self.d1 + self.peak * tau, self.peak, 0.0);
        }
        let tau = (tau - self.t2).min(self.t3);
        (
            self.d1 + self.d2 + self.peak * tau - 0.5 * self.decel * tau * tau,
            self.peak - self.decel * tau,
            -self.decel,
        )
    }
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
    pub fn moving_at(&self, speed_m_per_s: f64, t_s: f64, stops_m: &[f64]) -> bool {
        let (_, v, a) = self.motion(speed_m_per_s, t_s, stops_m);
        v != 0.0 || a != 0.0
    }

    /// Path coordinate, velocity and acceleration at `t_s` when the motion comes to rest at
    /// every arc length in `stops_m` (ascending; those behind `start_m` are passed) and at the
    /// end, with the acceleration limited. With no stops and no limit this is [`Self::at`].
    pub fn motion(&self, speed_m_per_s: f64, t_s: f64, stops_m: &[f64]) -> (f64, f64, f64) {
        if stops_m.is_empty() && self.acceleration_m_per_s2.is_infinite() {
            return self.at(speed_m_per_s, t_s);
        }
        let end = self.start_m + self.length_m;
        let mut tau = t_s - self.start_time_s;
        if tau < 0.0 || speed_m_per_s <= 0.0 || self.length_m <= 0.0 {
            return (self.start_m, 0.0, 0.0);
        }
        let start = self.start_m;
        let mut from = start;
        let mut v0 = if self.from_rest { 0.0 } else { speed_m_per_s };
        let ahead = stops_m.iter().copied().filter(|&s| s > start + 1e-12 && s < end);
        for to in ahead.chain(std::iter::once(end)) {
            let piece = Piece::new(to - from, v0, speed_m_per_s, self.acceleration_m_per_s2);
            if tau < piece.duration() {
                let (ds, v, a) = piece.at(tau);
                return (from + ds, v, a);
            }
            tau -= piece.duration();
            from = to;
            v0 = 0.0;
        }
        (end, 0.0, 0.0)
    }

    /// Starts the rest of the path where the reference is at `t_s` (it moved at
    /// `old_speed_m_per_s` until then), so that a new speed does not make it jump.
    pub fn reanchor(&mut self, old_speed_m_per_s: f64, t_s: f64, stops_m: &[f64]) {
        let (s_now, v_now, _) = self.motion(old_speed_m_per_s, t_s, stops_m);
        let travelled = s_now - self.start_m;
        self.length_m = (self.length_m - travelled).max(0.0);
        self.start_m = s_now;
        self.start_time_s = self.start_time_s.max(t_s);
        self.from_rest = v_now == 0.0;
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
