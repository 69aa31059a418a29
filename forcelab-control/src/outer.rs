//! The outer (impedance) loop: desired task accelerations from force and position errors.
//!
//! Force axis, with `e2 = xe_est - x` (the estimated wall minus the ball centre) and
//! `eps = f_d - f_e`:
//!
//! - conventional (eq. 2): `m e2'' + b e2' + k e2 = f_e - f_d` always, so
//!   `v = xe'' + (eps + b e2' + k e2) / m`;
//! - proposed, free space (eq. 7): the same law (f_e is zero there);
//! - proposed, in contact (eqs. 8, 10): `k = 0` and the integral term:
//!   `v = xe'' + (eps + b e2' + I) / m`, with the integral's term itself the state,
//!   `I_k = I_{k-1} + gamma eps_k` (N), updated once per control period while in contact,
//!   before it is used (so a gamma changed mid-run does not rescale what has accumulated).
//!   gamma is dimensionless per sample; the equivalent continuous-time gain is `gamma / lambda`
//!   (1/s). docs/integral-gain.md derives the closed loop and its bound.
//!
//! The estimate xe_est is constant (xe', xe'' = 0), as in the paper's simulations.

use serde::{Deserialize, Serialize};

/// Mass, damping and stiffness of one task axis (kg, N s/m, N/m; or the rotational equivalents).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisGains {
    /// Target inertia m.
    pub m: f64,
    /// Target damping b.
    pub b: f64,
    /// Target stiffness k.
    pub k: f64,
}

/// The force-direction law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ForceLaw {
    /// Eq. 2 with its fixed K: the paper's experimental baseline.
    Conventional,
    /// K's force entry set to zero at contact; `gamma` > 0 adds the per-sample integral (eq. 10).
    Proposed {
        /// Per-sample integral gain (0: no integral, the Fig. 2 case).
        #[serde(default)]
        gamma: f64,
    },
}

impl ForceLaw {
    /// Desired acceleration along the force axis. `e2 = xe_est - x`, `e2_dot = -x_dot`.
    pub(crate) fn force_acceleration(
        &self,
        g: &AxisGains,
        in_contact: bool,
        f_d: f64,
        f_e: f64,
        e2: f64,
        e2_dot: f64,
        integral_n: &mut f64,
    ) -> f64 {
        let eps = f_d - f_e;
        match *self {
            ForceLaw::Conventional => (eps + g.b * e2_dot + g.k * e2) / g.m,
            ForceLaw::Proposed { gamma } => {
                if in_contact {
                    // The term itself is the state (`I_k = I_{k-1} + gamma eps_k`, N), not the
                    // sum of eps: a gamma changed during a run (a GUI slider, a probe) then
                    // changes how fast the term moves from here on, not the term itself.
                    *integral_n += gamma * eps;
                    (eps + g.b * e2_dot + *integral_n) / g.m
                } else {
                    // Free space: the integral is frozen, the stiffness acts.
                    (eps + g.b * e2_dot + g.k * e2) / g.m
                }
            }
        }
    }

    /// The integral's contribution to the force axis, N, from the stored term (none under the
    /// conventional law, which does not use it).
    pub(crate) fn integral_term(&self, integral_n: f64) -> f64 {
        match *self {
            ForceLaw::Conventional => 0.0,
            ForceLaw::Proposed { .. } => integral_n,
        }
    }
}

/// Eq. 22: `v = xd'' + (b (xd' - x') + k (xd - x)) / m`.
pub(crate) fn position_acceleration(g: &AxisGains, xd: f64, xd_dot: f64, xd_ddot: f64, x: f64, x_dot: f64) -> f64 {
    xd_ddot + (g.b * (xd_dot - x_dot) + g.k * (xd - x)) / g.m
}

/// Contact detection from the measured force, with hysteresis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactDetectorParams {
    /// Contact starts when the measured force reaches this, N.
    pub on_threshold_n: f64,
    /// Contact is lost when the force stays below this ...
    pub off_threshold_n: f64,
    /// ... for this long, s.
    pub off_time_s: f64,
}

impl Default for ContactDetectorParams {
    fn default() -> Self {
        Self {
            on_threshold_n: 1.0,
            off_threshold_n: 0.2,
            off_time_s: 0.005,
        }
    }
}

/// The detector's state: in contact once the force reaches `on_threshold_n`; out of contact
/// again once it has stayed below `off_threshold_n` for `off_time_s` (a bounce shorter than
/// that keeps the contact law, so the integral and k = 0 do not chatter). The thresholds are
/// parameters ([`ContactDetectorParams`]), handed in at every update, so that a change of them
/// takes effect at the next step without touching this state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactDetector {
    in_contact: bool,
    below_for_s: f64,
}

impl ContactDetector {
    /// The contact state after the last sample.
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Feeds one sample; returns the contact state.
    pub fn update(&mut self, params: &ContactDetectorParams, force_n: f64, dt_secs: f64) -> bool {
        if self.in_contact {
            if force_n < params.off_threshold_n {
                self.below_for_s += dt_secs;
                if self.below_for_s >= params.off_time_s - 1e-12 {
                    self.in_contact = false;
                }
            } else {
                self.below_for_s = 0.0;
            }
        } else if force_n >= params.on_threshold_n {
            self.in_contact = true;
            self.below_for_s = 0.0;
        }
        self.in_contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detector_has_hysteresis_and_a_release_time() {
        let p = ContactDetectorParams {
            on_threshold_n: 1.0,
            off_threshold_n: 0.2,
            off_time_s: 0.003,
        };
        let mut d = ContactDetector::default();
        assert!(!d.update(&p, 0.9, 0.001));
        assert!(d.update(&p, 1.0, 0.001));
        assert!(d.update(&p, 0.5, 0.001)); // between thresholds: stays
        assert!(d.update(&p, 0.1, 0.001));
        assert!(d.update(&p, 0.1, 0.001));
        assert!(d.update(&p, 0.3, 0.001)); // back above off: the timer resets
        assert!(d.update(&p, 0.1, 0.001));
        assert!(d.update(&p, 0.1, 0.001));
        assert!(!d.update(&p, 0.1, 0.001)); // 3 ms below: lost
    }

    #[test]
    fn proposed_law_drops_k_and_integrates_only_in_contact() {
        let g = AxisGains {
            m: 1.0,
            b: 440.0,
            k: 300.0,
        };
        let law = ForceLaw::Proposed { gamma: 0.3 };
        let mut s = 0.0;
        // Free space: k acts, the term stays.
        let v = law.force_acceleration(&g, false, 20.0, 0.0, 0.01, 0.0, &mut s);
        assert!((v - (20.0 + 3.0)).abs() < 1e-12 && s == 0.0);
        // Contact: no k, the term grows by gamma eps and enters as it is.
        let v = law.force_acceleration(&g, true, 20.0, 15.0, 0.01, 0.0, &mut s);
        assert!((s - 0.3 * 5.0).abs() < 1e-12 && (v - (5.0 + 0.3 * 5.0)).abs() < 1e-12);
        let conv = ForceLaw::Conventional.force_acceleration(&g, true, 20.0, 15.0, 0.01, 0.0, &mut s);
        assert!((conv - (5.0 + 3.0)).abs() < 1e-12);
    }
}
