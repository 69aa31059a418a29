//! Realistic sensing and actuation between the controller and the plant, each a scenario option
//! (`[hardware]`), all off by default (the paper's simulations) and on in the experiments:
//!
//! - **encoder quantisation**: the controller reads each joint angle rounded to the encoder's
//!   resolution, `2 pi / (counts per revolution at the motor x |gear ratio|)` (the gear ratio from
//!   the URDF's drive data);
//! - **one or more control periods of computation delay**: the torque computed at step k reaches
//!   the drives at step k + d (until then the drives hold the start torque);
//! - **torque saturation**: the drives clamp each joint's torque to its limit. The controller
//!   does not know: TDE's "previous torque" stays the commanded one, as on a real controller
//!   that reads back its own command.
//!
//! The joint-rate filter (a first-order low-pass on the differenced rates and accelerations) is
//! the controller's own computation (`crate::control::Controller::rate_filter`); the force
//! sensor's bias and sample rate are the sensor's (`crate::contact::SensorParams`).

use std::collections::VecDeque;

use crate::linalg::{JointArray, MAX_DOF};
use crate::model::RobotModel;

pub use crate::scenario::HardwareSpec;

/// The hardware as built for one arm.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hardware {
    /// Per-joint angle resolution of the encoders, rad (None: exact).
    pub encoder_resolution_rad: Option<Vec<f64>>,
    /// Control periods of computation delay.
    pub compute_delay_steps: usize,
    /// Per-joint torque limits, N m (None: unlimited).
    pub torque_limit_n_m: Option<Vec<f64>>,
}

impl Hardware {
    /// Builds the hardware for `model` (n joints); errors name the field and what was expected.
    pub fn new(spec: &HardwareSpec, model: &RobotModel) -> Result<Self, (String, String)> {
        let n = model.dof();
        let encoder_resolution_rad = match spec.encoder_counts_per_rev {
            None => None,
            Some(c) if !(c.is_finite() && c >= 1.0) => {
                return Err((
                    "hardware.encoder_counts_per_rev".into(),
                    format!("{c} is not a count >= 1"),
                ));
            }
            Some(c) => Some(
                model
                    .joints
                    .iter()
                    .map(|j| match &j.drive {
                        Some(d) if d.gear_ratio != 0.0 => Ok(std::f64::consts::TAU / (c * d.gear_ratio.abs())),
                        _ => Err((
                            "hardware.encoder_counts_per_rev".into(),
                            format!(
                                "joint '{}' has no drive data (gear ratio) in the URDF, which encoder counts at the motor need",
                                j.name
                            ),
                        )),
                    })
                    .collect::<Result<Vec<f64>, _>>()?,
            ),
        };
        if let Some(f) = spec.joint_rate_filter_hz
            && !(f.is_finite() && f > 0.0)
        {
            return Err((
                "hardware.joint_rate_filter_hz".into(),
                format!("{f} is not a cut-off > 0 in Hz"),
            ));
        }
        if spec.compute_delay_steps > 10 {
            return Err((
                "hardware.compute_delay_steps".into(),
                format!("{} is more than 10 control periods", spec.compute_delay_steps),
            ));
        }
        if let Some(limits) = &spec.torque_limit_n_m {
            if limits.len() != n {
                return Err((
                    "hardware.torque_limit_n_m".into(),
                    format!("{} values for {n} moving joints", limits.len()),
                ));
            }
            if let Some(bad) = limits.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
                return Err((
                    "hardware.torque_limit_n_m".into(),
                    format!("{bad} is not a torque limit > 0 in N m"),
                ));
            }
        }
        Ok(Self {
            encoder_resolution_rad,
            compute_delay_steps: spec.compute_delay_steps as usize,
            torque_limit_n_m: spec.torque_limit_n_m.clone(),
        })
    }

    /// The joint angles as the encoders report them.
    pub fn measure(&self, q: &[f64]) -> JointArray {
        let mut out = [0.0; MAX_DOF];
        out[..q.len()].copy_from_slice(q);
        if let Some(res) = &self.encoder_resolution_rad {
            for (o, r) in out.iter_mut().zip(res) {
                *o = (*o / r).round() * r;
            }
        }
        out
    }

    /// The torque the drives apply: `tau` after the delay line, clamped to the limits.
    pub fn actuate(&self, queue: &mut VecDeque<JointArray>, tau: &JointArray) -> JointArray {
        let mut applied = if self.compute_delay_steps == 0 {
            *tau
        } else {
            queue.push_back(*tau);
            // The queue holds `compute_delay_steps` torques before each push (SimData::new).
            queue.pop_front().unwrap_or(*tau)
        };
        if let Some(limits) = &self.torque_limit_n_m {
            for (a, l) in applied.iter_mut().zip(limits) {
                *a = a.clamp(-l, *l);
            }
        }
        applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::puma;

    #[test]
    fn encoders_round_to_counts_through_the_gear_and_torques_are_delayed_and_clamped() {
        let model = puma(true);
        let spec = HardwareSpec {
            encoder_counts_per_rev: Some(1000.0),
            compute_delay_steps: 2,
            torque_limit_n_m: Some(vec![10.0; 6]),
            ..HardwareSpec::default()
        };
        let hw = Hardware::new(&spec, &model).unwrap();
        let res = hw.encoder_resolution_rad.as_ref().unwrap();
        let g = model.joints[1].drive.as_ref().unwrap().gear_ratio.abs();
        assert!((res[1] - std::f64::consts::TAU / (1000.0 * g)).abs() < 1e-18);
        let q = [0.1234567, 0.7654321, -1.0, 0.0, 0.5, 0.25];
        let m = hw.measure(&q);
        for i in 0..6 {
            assert!((m[i] - q[i]).abs() <= 0.5 * res[i] + 1e-15, "joint {i}");
            assert!(((m[i] / res[i]) - (m[i] / res[i]).round()).abs() < 1e-9);
        }
        let mut queue: VecDeque<JointArray> = VecDeque::from(vec![[1.0; MAX_DOF]; 2]);
        let a = hw.actuate(&mut queue, &[50.0; MAX_DOF]);
        assert_eq!(a[0], 1.0);
        let b = hw.actuate(&mut queue, &[-50.0; MAX_DOF]);
        assert_eq!(b[0], 1.0);
        let c = hw.actuate(&mut queue, &[0.0; MAX_DOF]);
        assert_eq!(c[..6], [10.0; 6], "the first command arrives two periods late, clamped");
        let bad = HardwareSpec {
            torque_limit_n_m: Some(vec![1.0; 3]),
            ..HardwareSpec::default()
        };
        let (field, msg) = Hardware::new(&bad, &model).unwrap_err();
        assert_eq!(field, "hardware.torque_limit_n_m");
        assert!(msg.contains("3 values for 6 moving joints"), "{msg}");
    }
}
