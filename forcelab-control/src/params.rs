//! What a controller is given: its configuration as a scenario writes it
//! ([`ControllerConfig`]) and the values a user may change while it runs ([`ControlParams`]:
//! the law and gamma, the inner loop and alpha, the gains per task axis, f_d, the path speed).

use serde::{Deserialize, Serialize};

use crate::inner::{InnerLoop, InnerLoopSpec};
use crate::outer::{AxisGains, ContactDetectorParams, ForceLaw};
use crate::reference::ForceProfile;

/// Everything that defines a controller, as a scenario gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The force law.
    pub law: ForceLaw,
    /// The inner loop (TDE's alpha may be left out: [`alpha_rule`]).
    pub inner_loop: InnerLoopSpec,
    /// Gains of the force, lateral and path axes.
    pub gains: TaskGains,
    /// Control rate, Hz.
    pub control_rate_hz: f64,
    /// Contact detection.
    #[serde(default)]
    pub contact: ContactDetectorParams,
}

/// What a user may change while the controller runs (the control rate is not here: it is the
/// controller's sample time, part of the model).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControlParams {
    /// The force law (and its gamma).
    pub law: ForceLaw,
    /// The inner loop (and its alpha).
    pub inner_loop: InnerLoop,
    /// Impedance gains per task axis.
    pub gains: TaskGains,
    /// Contact detection thresholds.
    pub contact: ContactDetectorParams,
    /// Desired force, N (> 0: pushing).
    pub force_desired_n: f64,
    /// Speed along the path, m/s.
    pub path_speed_m_per_s: f64,
    /// How the desired force changes over time, added to `force_desired_n`.
    pub force_profile: ForceProfile,
}

impl ControlParams {
    /// The scenario's controller settings with its inner loop resolved (TDE's alpha given or
    /// by [`alpha_rule`]), its desired force (and its profile) and path speed.
    pub fn new(
        config: &ControllerConfig,
        inner_loop: InnerLoop,
        force_desired_n: f64,
        force_profile: ForceProfile,
        path_speed_m_per_s: f64,
    ) -> Self {
        Self {
            law: config.law,
            inner_loop,
            gains: config.gains.clone(),
            contact: config.contact.clone(),
            force_desired_n,
            path_speed_m_per_s,
            force_profile,
        }
    }

    /// The desired force at `t_s`, N.
    pub fn force_desired_at(&self, t_s: f64) -> f64 {
        self.force_desired_n + self.force_profile.offset_n(t_s)
    }

    /// gamma of the proposed law (0 for the conventional one).
    pub fn gamma(&self) -> f64 {
        match self.law {
            ForceLaw::Proposed { gamma } => gamma,
            ForceLaw::Conventional => 0.0,
        }
    }

    /// TDE's alpha (None with computed torque).
    pub fn alpha(&self) -> Option<f64> {
        match self.inner_loop {
            InnerLoop::Tde { alpha } => Some(alpha),
            InnerLoop::NominalTde | InnerLoop::ComputedTorque => None,
        }
    }
}

/// Impedance gains per task axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskGains {
    /// Force direction (its k is the free-space stiffness; the proposed law sets it to 0 at contact).
    pub force: AxisGains,
    /// Lateral direction.
    pub lateral: AxisGains,
    /// Path direction.
    pub path: AxisGains,
    /// Rotation (6-DOF arms only; the same gains about every axis).
    #[serde(default)]
    pub rotation: Option<AxisGains>,
}
