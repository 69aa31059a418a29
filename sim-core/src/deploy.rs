//! From a scenario (or a tuned TOML written by `forcelab tune` or the GUI's Save as scenario) to
//! the controller that runs on the robot: the same [`Controller`] the simulation builds and
//! steps, wrapped as a [`RtController`] (docs/deploy.md). Building through the simulation's own
//! route ([`crate::tuning::build_run`]) is what makes the two the same code with the same
//! numbers: the nominal model from the scenario's URDF, the tool, the task frame or surface
//! path, the gains, gamma, alpha, f_d and the control rate.

use std::path::Path;

use crate::control::{RtController, RtOptions};
use crate::scenario::{LoadedScenario, ScenarioError};

/// The scenario's controller with `overrides` applied (the `--set` names), at rest at the
/// scenario's start pose.
pub fn rt_controller(
    loaded: &LoadedScenario,
    overrides: &[(String, f64)],
    options: RtOptions,
) -> Result<RtController, ScenarioError> {
    let (model, params) = crate::tuning::build_run(loaded, overrides)?;
    let n = model.dof();
    Ok(RtController::new(
        model.controller.clone(),
        params.control,
        &model.q0[..n],
        model.path,
        options,
    ))
}

/// [`rt_controller`] from a scenario file, with its robot's URDF replaced by `urdf` when given
/// (the robot's own description; a relative path is taken from the working directory).
pub fn rt_controller_from_file(
    scenario: &Path,
    urdf: Option<&Path>,
    overrides: &[(String, f64)],
    options: RtOptions,
) -> Result<RtController, ScenarioError> {
    let mut loaded = crate::scenario::load_file(scenario)?;
    if let Some(urdf) = urdf {
        let absolute = std::env::current_dir()
            .map(|d| d.join(urdf))
            .unwrap_or_else(|_| urdf.to_path_buf());
        loaded.scenario.robot.urdf = absolute.display().to_string();
    }
    rt_controller(&loaded, overrides, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::RtStatus;
    use crate::sim::Simulation;

    fn crack() -> LoadedScenario {
        let text = include_str!("../../assets/scenarios/paper-crack-integral.toml");
        crate::scenario::load_str(text, "paper-crack-integral.toml", Path::new(".")).unwrap()
    }

    /// The controller a robot runs, stepped around the simulator's plant, gives the simulator's
    /// own trace bit for bit (the same code, the same numbers).
    #[test]
    fn the_rt_controller_around_the_plant_gives_the_simulators_trace_bit_for_bit() {
        let loaded = crack();
        let mut own = Simulation::new(loaded.clone()).unwrap();
        own.run().unwrap();
        let mut outside = Simulation::new(loaded.clone()).unwrap();
        let mut rt = rt_controller(&loaded, &[], RtOptions::default()).unwrap();
        let n = rt.dof();
        while !outside.finished() {
            let sensed = outside.sense();
            let f = sensed.force_sensor_n.to_array();
            let status = rt.step(sensed.time_s, &sensed.q_measured[..n], &[], &f);
            assert_eq!(status, RtStatus::Ok, "at t = {}", sensed.time_s);
            outside.actuate(sensed, *rt.last_step()).unwrap();
        }
        assert_eq!(own.data.trace.rows.len(), outside.data.trace.rows.len());
        assert!(own.data.trace.rows.len() > 5000);
        assert_eq!(own.data.trace.rows, outside.data.trace.rows);
        assert_eq!(own.data.trace.joint_values, outside.data.trace.joint_values);
        assert_eq!(own.data.state.q, outside.data.state.q);
    }

    #[test]
    fn bad_input_gives_the_safe_output_and_a_status_and_leaves_the_state() {
        let loaded = crack();
        let mut rt = rt_controller(&loaded, &[], RtOptions::default()).unwrap();
        let n = rt.dof();
        let hold = rt.torques().to_vec();
        let q0 = crate::sim::SimModel::new(loaded.clone()).unwrap().q0;
        let q = &q0[..n];
        assert_eq!(rt.step(0.0, &q[..n - 1], &[], &[0.0; 3]), RtStatus::WrongLength);
        assert_eq!(rt.step(0.0, q, &[0.0; 1], &[0.0; 3]), RtStatus::WrongLength);
        assert_eq!(rt.step(0.0, q, &[], &[0.0; 4]), RtStatus::WrongLength);
        let mut nan = q.to_vec();
        nan[1] = f64::NAN;
        assert_eq!(rt.step(0.0, &nan, &[], &[0.0; 3]), RtStatus::NotFinite);
        assert_eq!(rt.step(f64::INFINITY, q, &[], &[0.0; 3]), RtStatus::NotFinite);
        assert_eq!(rt.step(0.0, q, &[], &[0.0, f64::NAN, 0.0]), RtStatus::NotFinite);
        assert_eq!(rt.torques(), &hold[..], "held the start torque");
        assert_eq!(rt.faults(), 6);
        // A good step, then a time step twice the period: refused, the last torque held.
        assert_eq!(rt.step(10.0, q, &[], &[0.0; 6]), RtStatus::Ok);
        let good = rt.torques().to_vec();
        let dt = rt.dt_secs();
        assert_eq!(rt.step(10.0 + 2.0 * dt, q, &[], &[0.0; 3]), RtStatus::RateOff);
        assert_eq!(
            rt.step(10.0, q, &[], &[0.0; 3]),
            RtStatus::RateOff,
            "time did not advance"
        );
        assert_eq!(rt.torques(), &good[..]);
        assert_eq!(rt.step(10.0 + dt, q, &[], &[0.0; 3]), RtStatus::Ok);
        // Zero torque on a fault when asked.
        let mut zero = rt_controller(
            &loaded,
            &[],
            RtOptions {
                on_fault: crate::control::FaultAction::ZeroTorque,
                ..RtOptions::default()
            },
        )
        .unwrap();
        assert_eq!(zero.step(0.0, &nan, &[], &[0.0; 3]), RtStatus::NotFinite);
        assert!(zero.torques().iter().all(|t| *t == 0.0));
    }

    #[test]
    fn reset_starts_the_same_run_again() {
        let loaded = crack();
        // Inputs as a robot gives them: the first 1.5 s of the crack, contact included.
        let mut sim = Simulation::new(loaded.clone()).unwrap();
        let mut rt = rt_controller(&loaded, &[], RtOptions::default()).unwrap();
        let n = rt.dof();
        let mut inputs = Vec::new();
        let mut first = Vec::new();
        while sim.time_s() < 1.5 {
            let sensed = sim.sense();
            let f = sensed.force_sensor_n.to_array();
            inputs.push((sensed.time_s, sensed.q_measured, f));
            assert_eq!(rt.step(sensed.time_s, &sensed.q_measured[..n], &[], &f), RtStatus::Ok);
            first.extend_from_slice(rt.torques());
            sim.actuate(sensed, *rt.last_step()).unwrap();
        }
        assert!(rt.in_contact(), "the crack run is in contact at 1.5 s");
        assert!(rt.integral_n() != 0.0, "the integral moved");
        rt.reset();
        assert_eq!(rt.integral_n(), 0.0);
        assert!(!rt.in_contact());
        let mut again = Vec::new();
        for (t, q, f) in &inputs {
            // On another clock: the reference starts at the first step after the reset.
            assert_eq!(rt.step(100.0 + t, &q[..n], &[], f), RtStatus::Ok);
            again.extend_from_slice(rt.torques());
        }
        let worst = first.iter().zip(&again).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "torques after the reset differ by {worst} N m");
        assert_eq!(rt.reset_at(&inputs[0].1[..n - 1]), RtStatus::WrongLength);
    }
}
