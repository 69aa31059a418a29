//! [`Params`]: every quantity a user may change while a run goes on (gains, gamma, alpha, f_d,
//! k_e, sensor noise, path speed), as plain typed data. Named values (`forcelab run --set`,
//! `forcelab sweep --grid`, the GUI's sliders, the tuner) reach these fields through the name
//! table in `crate::tuning` (a tier above this one); the analyses that vary the contact
//! stiffness use [`Params::with_constant_stiffness`].

use serde::Serialize;

use crate::contact::StiffnessSchedule;
use crate::control::ControlParams;

/// The tunable parameters of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Params {
    /// The controller's: law, inner loop, gains, contact detection, f_d, path speed.
    pub control: ControlParams,
    /// The environment's stiffness k_e (in time and along the surface).
    pub stiffness: StiffnessSchedule,
    /// Standard deviation of the force sensor's noise on each axis, N.
    pub sensor_noise_std_n: f64,
}

impl Params {
    /// These parameters with the contact stiffness k_e held at `stiffness_n_per_m` throughout
    /// (what the analyses over k_e vary: the bound maps, the sweep's boundary lines).
    pub fn with_constant_stiffness(&self, stiffness_n_per_m: f64) -> Self {
        Self {
            stiffness: StiffnessSchedule::Constant { stiffness_n_per_m },
            ..self.clone()
        }
    }

    /// Every stiffness the schedule takes, N/m (the stability analysis checks each).
    pub fn stiffness_values(&self) -> Vec<f64> {
        match &self.stiffness {
            StiffnessSchedule::Constant { stiffness_n_per_m } => vec![*stiffness_n_per_m],
            StiffnessSchedule::PiecewiseTime { segments } => segments.iter().map(|s| s.1).collect(),
            StiffnessSchedule::Regions {
                default_n_per_m,
                regions,
            } => std::iter::once(*default_n_per_m)
                .chain(regions.iter().map(|r| r.stiffness_n_per_m))
                .collect(),
        }
    }
}
