//! Fitting the simulation to a measured log (`forcelab fit`): the parameters a user otherwise
//! guesses (the contact's stiffness, damping and friction, where the surface really is and,
//! for a flat part, how it is tilted, the sensor's bias and delay) from a log of the robot, each with its standard deviation, the
//! correlations, and those the log does not excite reported as not identifiable, left at the
//! prior.
//!
//! Two stages. The equation-error stage, no simulation: [`contact`], the measured force against
//! the penetration computed from the measured joint angles; [`joints`], each joint's friction
//! from the commanded torque minus the rigid-body model, when the log has torques. Its rows are
//! solved robustly ([`lsq`]); the joint rates come from the log or from its angles filtered and
//! differentiated without lag ([`signal`]). Then the output-error refinement of the contact and
//! the sensor ([`output_error`]): the contact law, the sensor's filter and delay simulated along
//! the log's motion from the first stage's answer until the simulated force matches the log's.

pub mod contact;
mod fitted;
pub mod joints;
pub mod lsq;
pub mod output_error;
mod parameters;
mod prediction;
pub mod signal;

use serde::Serialize;
use thiserror::Error;

use crate::measured::MeasuredLog;
use crate::sim::SimModel;

pub use contact::{ContactFitOptions, SampleCounts};
pub use fitted::fitted_scenario;
pub use prediction::{Prediction, prediction};

use parameters::{NAMES, joint_parameters, report};

/// A fit that cannot be made.
#[derive(Debug, Error)]
pub enum FitError {
    /// The log and the scenario do not go together, or the log has nothing to fit.
    #[error("{log}: {message}")]
    Log {
        /// The log's file.
        log: String,
        /// What is wrong.
        message: String,
    },
    /// The fitted scenario does not load (a fitted value out of its field's range).
    #[error("the fitted scenario: {0}")]
    Scenario(crate::scenario::ScenarioError),
    /// Stopped (Ctrl-C) before the contact stage had a result: nothing to report.
    #[error("{log}: interrupted before {phase}: nothing was fitted")]
    Interrupted {
        /// The log's file.
        log: String,
        /// The phase that was not started.
        phase: &'static str,
    },
}

/// The phases of a fit, in order (what [`fit_with`]'s `go_on` is told before each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FitPhase {
    /// The joint rates (the log's own, or its angles filtered and differentiated).
    Rates,
    /// The tool's position and the penetration at every sample.
    Kinematics,
    /// The contact and sensor stage (the delay search and the robust solve).
    Contact,
    /// The output-error refinement of the contact and the sensor.
    Refinement,
    /// The joints' friction stage.
    Joints,
}

impl FitPhase {
    /// What the phase does, for a progress line.
    pub fn text(self) -> &'static str {
        match self {
            Self::Rates => "the joint rates",
            Self::Kinematics => "the kinematics of every sample",
            Self::Contact => "the contact and sensor stage",
            Self::Refinement => "the output-error refinement",
            Self::Joints => "the joints' friction stage",
        }
    }
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitParameter {
    /// The scenario's TOML path (as `--set` takes it), or a name for what the scenario has
    /// no field for (`surface_offset_m`, `sensor_delay_s`).
    pub name: String,
    /// The fitted value, or the prior where not identifiable.
    pub value: f64,
    /// Its standard deviation (None where not identifiable).
    pub std: Option<f64>,
    /// The prior's value.
    pub prior: f64,
    /// Whether the log determines it.
    pub identifiable: bool,
    /// The unit.
    pub unit: &'static str,
    /// Why it is not identifiable, or what to know about it.
    pub note: String,
}

/// The residual of the fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Residual {
    /// The robust scale of the force residual (1.4826 MAD), N.
    pub sigma_n: f64,
    /// Its weighted RMS, N.
    pub rms_n: f64,
    /// Rows (force components) fitted.
    pub rows: usize,
    /// Samples in contact, away from the surface, sliding.
    pub samples_in_contact: usize,
    /// Samples away from the surface.
    pub samples_free: usize,
    /// Samples in contact and sliding.
    pub samples_sliding: usize,
}

/// A fit's whole answer (`forcelab fit --json` prints it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// The log's file.
    pub log: String,
    /// The log's samples.
    pub samples: usize,
    /// The stage that made the numbers.
    pub stage: &'static str,
    /// The parameters.
    pub parameters: Vec<FitParameter>,
    /// The correlation matrix of the identifiable parameters, in [`Self::correlation_names`]'
    /// order.
    pub correlation: Vec<Vec<f64>>,
    /// The names of the correlation matrix's rows.
    pub correlation_names: Vec<String>,
    /// The residual.
    pub residual: Residual,
    /// The sensor's delay (the force's lag behind the kinematics), s.
    pub lag_s: f64,
    /// The commanded torque's shift against the angles the joints' stage found, samples (None
    /// without torques in the log).
    pub torque_shift_samples: Option<usize>,
    /// What reading the log chose that a user should know of (the log's own notes).
    pub log_notes: Vec<String>,
}

impl FitReport {
    /// The parameter called `name`.
    pub fn parameter(&self, name: &str) -> Option<&FitParameter> {
        self.parameters.iter().find(|p| p.name == name)
    }
}

/// How to fit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitOptions {
    /// The contact stage's settings.
    pub contact: ContactFitOptions,
    /// Parameters held at the prior (their names as in the report).
    pub fixed: Vec<String>,
    /// The joints' stage's settings.
    pub joints: joints::JointFitOptions,
    /// Only the equation-error stage (no output-error refinement of the contact and sensor).
    pub equation_error_only: bool,
}

impl FitOptions {
    /// Checks the settings (what the CLI's and Python's options become): `--fix` names, the
    /// delay, the thresholds and the rate filter.
    pub fn check(&self) -> Result<(), String> {
        if let Some(bad) = self.fixed.iter().find(|f| !FIXABLE.contains(&f.as_str())) {
            return Err(format!(
                "--fix {bad}: not a fitted parameter; expected one of {}",
                FIXABLE.join(", ")
            ));
        }
        let c = &self.contact;
        let checks = [
            (
                c.max_delay_s.is_finite() && c.max_delay_s >= 0.0,
                "the longest delay searched",
                c.max_delay_s,
                "a delay >= 0 s",
            ),
            (
                c.contact_force_n.is_finite() && c.contact_force_n > 0.0,
                "the contact threshold",
                c.contact_force_n,
                "a force > 0 N",
            ),
            (
                c.free_force_n.is_finite() && c.free_force_n > 0.0,
                "the free-space threshold",
                c.free_force_n,
                "a force > 0 N",
            ),
            (
                c.rate_cutoff_hz.is_finite() && c.rate_cutoff_hz > 0.0,
                "the rate filter's cut-off",
                c.rate_cutoff_hz,
                "a frequency > 0 Hz",
            ),
        ];
        match checks.iter().find(|c| !c.0) {
            Some((_, what, value, expected)) => Err(format!("{what} is {value}; expected {expected}")),
            None => Ok(()),
        }
    }
}

/// The scenario's names of the contact stage's parameters, in the report's order.
pub const STIFFNESS: &str = "environment.contact.stiffness";
/// The contact's damping.
pub const DAMPING: &str = "environment.contact.damping_n_s_per_m";
/// The friction coefficient.
pub const FRICTION: &str = "environment.contact.friction_coefficient";
/// The surface's offset along its normal (no scenario field: it moves the placement's origin).
pub const OFFSET: &str = "surface_offset_m";
/// The sensor's bias per sensor axis.
pub const BIAS: [&str; 3] = ["sensor.bias_n.0", "sensor.bias_n.1", "sensor.bias_n.2"];
/// The sensor's delay (no scenario field: reported).
pub const DELAY: &str = "sensor_delay_s";
/// A flat part's tilt: its normal turned towards the prior surface's x axis (the path
/// direction) and y axis, rad (no scenario field: it turns `environment.placement.normal`).
pub const TILT: [&str; 2] = ["surface_tilt_x_rad", "surface_tilt_y_rad"];
/// Every parameter the fit reports (what `--fix` takes).
pub const FIXABLE: [&str; 10] = [
    STIFFNESS, OFFSET, DAMPING, FRICTION, BIAS[0], BIAS[1], BIAS[2], TILT[0], TILT[1], DELAY,
];

/// Fits `model`'s contact, sensor and (with torques in the log) joint friction to `log` (the
/// equation-error stage, then the output-error refinement of the contact and the sensor unless
/// [`FitOptions::equation_error_only`]).
pub fn fit(model: &SimModel, log: &MeasuredLog, options: &FitOptions) -> Result<FitReport, FitError> {
    fit_with(model, log, options, &mut |_| true)
}

/// [`fit`], telling `go_on` each phase before it starts (and the refinement before each of its
/// steps); `go_on` returning false stops the fit there (Ctrl-C): before the contact stage with
/// [`FitError::Interrupted`], before or during the refinement and before the joints' stage
/// with the contact stage's report so far (the joints' friction not fitted, the stage says so).
pub fn fit_with(
    model: &SimModel,
    log: &MeasuredLog,
    options: &FitOptions,
    go_on: &mut dyn FnMut(FitPhase) -> bool,
) -> Result<FitReport, FitError> {
    let source = log.source.clone();
    let phase = |go_on: &mut dyn FnMut(FitPhase) -> bool, p: FitPhase| {
        if go_on(p) {
            Ok(())
        } else {
            Err(FitError::Interrupted {
                log: source.clone(),
                phase: p.text(),
            })
        }
    };
    let log_error = |message: String| FitError::Log {
        log: log.source.clone(),
        message,
    };
    same_joints(model, log).map_err(log_error)?;
    phase(go_on, FitPhase::Rates)?;
    let rates = joint_rates(log, options.contact.rate_cutoff_hz);
    phase(go_on, FitPhase::Kinematics)?;
    let kin = contact::kinematics(model, log, &rates).map_err(log_error)?;
    let prior = priors(model);
    let setup = contact_setup(model, options, &prior);
    phase(go_on, FitPhase::Contact)?;
    let stage = contact::fit(&kin, log.mean_period_s(), &setup).map_err(log_error)?;
    if stage.held[0].is_none()
        && (stage.solution.x[0].is_nan() || stage.solution.x[0] <= 0.0)
        && stage.solution.determined[0]
    {
        return Err(log_error(format!(
            "the fitted contact stiffness is {:.3e} N/m, not positive: the log's force does not grow with the penetration the prior's surface gives (is the surface where the prior puts it, within a few mm, and the force on the tool, not on the surface?)",
            stage.solution.x[0]
        )));
    }
    let mut report = report(log, &stage, &prior, options);
    if let Some(note) = schedule_note(model) {
        report.log_notes.push(note);
    }
    let (mut refined, mut refinement_stopped) = (false, false);
    if !options.equation_error_only {
        if phase(go_on, FitPhase::Refinement).is_err() {
            report.stage = "equation error (contact, sensor; interrupted before the output-error refinement and the joints' friction, which were not made)";
            return Ok(report);
        }
        (refined, refinement_stopped) = refine(model, &kin, log.mean_period_s(), &setup, &mut report, go_on);
    }
    let bias: Vec<f64> = BIAS
        .iter()
        .map(|b| report.parameter(b).map_or(0.0, |p| p.value))
        .collect();
    let bias = glam::DVec3::new(bias[0], bias[1], bias[2]);
    if refinement_stopped || (log.tau.is_some() && phase(go_on, FitPhase::Joints).is_err()) {
        report.stage = if refinement_stopped {
            "output error (contact, sensor; interrupted during the refinement: its best values so far); the joints' friction was not fitted"
        } else if refined {
            "output error (contact, sensor: simulated along the log's motion; interrupted before the joints' friction, which was not fitted)"
        } else {
            "equation error (contact, sensor; interrupted before the joints' friction, which was not fitted)"
        };
        return Ok(report);
    }
    if let Some(joint_fit) = joints::fit(model, log, &kin, bias, &options.joints) {
        report.parameters.extend(joint_parameters(model, &joint_fit));
        report.torque_shift_samples = Some(joint_fit.shift);
    }
    Ok(report)
}

/// What to know when the prior's contact stiffness is a schedule: the fit has one constant
/// stiffness (its prior the schedule's value at the start), not the schedule.
fn schedule_note(model: &SimModel) -> Option<String> {
    use crate::contact::StiffnessSchedule as S;
    let kind = match model.scenario_params().stiffness {
        S::Constant { .. } => return None,
        S::PiecewiseTime { .. } => "changes over time (piecewise_time)",
        S::Regions { .. } => "changes along the surface (regions)",
    };
    Some(format!(
        "the prior's contact stiffness {kind}: the fit gives one constant stiffness over the whole log, its prior the schedule's value at the start; the schedule itself is not fitted"
    ))
}

/// Whether the log's joints are the scenario's arm's, in its order.
fn same_joints(model: &SimModel, log: &MeasuredLog) -> Result<(), String> {
    let arm_joints: Vec<&str> = model.plant.model.joints.iter().map(|j| j.name.as_str()).collect();
    if log
        .joint_names
        .iter()
        .map(String::as_str)
        .eq(arm_joints.iter().copied())
    {
        Ok(())
    } else {
        Err(format!(
            "the log's joints ({}) are not the scenario's arm's ({})",
            log.joint_names.join(", "),
            arm_joints.join(", ")
        ))
    }
}

/// The output-error refinement from the equation-error answer in `report`: the parameters it
/// found identifiable varied, the others held at their values (the prior), the prior's sensor
/// filter and friction ramp; its answer replaces the first stage's where it lowers the robust
/// cost (it always does, or the refinement takes no step). A stop (`go_on` false between steps)
/// keeps the best values so far. Returns whether its answer went into `report`, and whether it
/// was stopped.
fn refine(
    model: &SimModel,
    kin: &contact::Kinematics,
    period_s: f64,
    setup: &contact::Setup,
    report: &mut FitReport,
    go_on: &mut dyn FnMut(FitPhase) -> bool,
) -> (bool, bool) {
    let mut start = [0.0; output_error::Q];
    let mut vary = [false; output_error::Q];
    for (i, name) in parameters::REFINED_NAMES.iter().enumerate() {
        if let Some(p) = report.parameter(name) {
            start[i] = p.value;
            vary[i] = p.identifiable;
        }
    }
    // Without a contact parameter to vary the log has no contact to simulate.
    if !vary[..4].iter().any(|v| *v) {
        return (false, false);
    }
    let sensor = output_error::SensorModel::of(model, period_s, setup.options.max_delay_s);
    let mut stopped = false;
    let mut more = || {
        stopped = !go_on(FitPhase::Refinement);
        !stopped
    };
    let refinement = output_error::refine(kin, &sensor, &start, &vary, &mut more).filter(|r| r.steps > 0);
    if let Some(refinement) = &refinement {
        parameters::apply_refinement(report, refinement);
    }
    (refinement.is_some(), stopped)
}

/// The contact stage's setup: the `--fix`ed parameters held at the prior (a fixed delay: no
/// delay searched), the thresholds, the prior's friction ramp.
fn contact_setup(model: &SimModel, options: &FitOptions, prior: &[f64; contact::P]) -> contact::Setup {
    let mut held = [None; contact::P];
    for (i, name) in NAMES.iter().enumerate() {
        if options.fixed.iter().any(|f| f == name) {
            held[i] = Some(prior[i]);
        }
    }
    let mut contact_options = options.contact;
    if options.fixed.iter().any(|f| f == DELAY) {
        contact_options.max_delay_s = 0.0;
    }
    contact::Setup {
        options: contact_options,
        smoothing_m_per_s: model.environment.params.friction_smoothing_m_per_s,
        held,
    }
}

/// The log's joint rates per joint then sample: its own, or its angles low-passed at
/// `cutoff_hz` without lag and differentiated.
pub fn joint_rates(log: &MeasuredLog, cutoff_hz: f64) -> Vec<Vec<f64>> {
    match &log.qd {
        Some(qd) => qd.clone(),
        None => (log.q.iter())
            .map(|q| signal::derivative(&log.time_s, &signal::zero_phase_lowpass(&log.time_s, q, cutoff_hz)))
            .collect(),
    }
}

/// The prior's values in [`contact::UNKNOWNS`]' order (the offset's and the tilts' priors are 0).
fn priors(model: &SimModel) -> [f64; contact::P] {
    let params = model.scenario_params();
    let contact = &model.environment.params;
    let bias = model.sensor.bias_n.unwrap_or([0.0; 3]);
    [
        params.stiffness.stiffness_at(0.0, 0.0),
        0.0,
        contact.damping_n_s_per_m,
        contact.friction_coefficient,
        bias[0],
        bias[1],
        bias[2],
        0.0,
        0.0,
    ]
}

#[cfg(test)]
pub(crate) mod tests {
    // Test code: a failed unwrap is a test failure with its location.
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    /// A 3-s log of the shipped table scenario (its trace as CSV, read back as a log), with
    /// the model it came from and its trace.
    pub(crate) fn log_of_a_run() -> (std::sync::Arc<SimModel>, MeasuredLog, crate::trace::Trace) {
        let text = include_str!("../../../assets/scenarios/puma-flat-surface.toml")
            .replace("duration_s = 30.0", "duration_s = 3.0");
        log_of(crate::scenario::load_str(&text, "puma-flat-surface.toml", std::path::Path::new(".")).unwrap())
    }

    /// `loaded`'s run, its trace written as CSV and read back as a log: the model, the log, the
    /// trace.
    pub(crate) fn log_of(
        loaded: crate::scenario::LoadedScenario,
    ) -> (std::sync::Arc<SimModel>, MeasuredLog, crate::trace::Trace) {
        let mut sim = crate::sim::Simulation::new(loaded).unwrap();
        sim.run().unwrap();
        let trace = &sim.data.trace;
        let mut csv = trace.csv_header();
        csv.push('\n');
        for k in 0..trace.rows.len() {
            csv.push_str(&trace.csv_row(k));
            csv.push('\n');
        }
        let joints: Vec<String> = sim.model.plant.model.joints.iter().map(|j| j.name.clone()).collect();
        let log = crate::measured::csv::read(csv.as_bytes(), "run.csv", &joints, &Default::default()).unwrap();
        let trace = sim.data.trace.clone();
        (sim.model, log, trace)
    }

    #[test]
    fn a_stop_keeps_the_contact_stage_once_it_has_one_and_nothing_before() {
        let (model, log, _) = log_of_a_run();
        assert!(log.tau.is_some());
        let options = FitOptions::default();
        let whole = fit(&model, &log, &options).unwrap();
        let mut seen = Vec::new();
        let stopped = fit_with(&model, &log, &options, &mut |phase| {
            seen.push(phase);
            phase != FitPhase::Joints
        })
        .unwrap();
        // The refinement asks before each of its steps.
        seen.dedup();
        assert_eq!(
            seen,
            [
                FitPhase::Rates,
                FitPhase::Kinematics,
                FitPhase::Contact,
                FitPhase::Refinement,
                FitPhase::Joints
            ]
        );
        assert!(
            stopped.stage.contains("interrupted before the joints' friction"),
            "{}",
            stopped.stage
        );
        assert!(
            whole
                .parameters
                .iter()
                .any(|p| p.name.starts_with("plant.joint_friction"))
        );
        assert!(
            !stopped
                .parameters
                .iter()
                .any(|p| p.name.starts_with("plant.joint_friction"))
        );
        // The contact stage's numbers are the whole fit's.
        assert_eq!(stopped.parameter(STIFFNESS), whole.parameter(STIFFNESS));
        assert_eq!(stopped.parameter(OFFSET), whole.parameter(OFFSET));
        for at in [FitPhase::Rates, FitPhase::Kinematics, FitPhase::Contact] {
            let e = fit_with(&model, &log, &options, &mut |phase| phase != at).unwrap_err();
            assert_eq!(
                e.to_string(),
                format!("run.csv: interrupted before {}: nothing was fitted", at.text())
            );
        }
    }

    #[test]
    fn a_stop_before_the_refinement_keeps_the_first_stage_and_during_it_its_best_so_far() {
        let (model, log, _) = log_of_a_run();
        let options = FitOptions::default();
        let whole = fit(&model, &log, &options).unwrap();
        // Before the refinement: the equation-error numbers; during it: its best so far.
        let first = fit_with(&model, &log, &options, &mut |phase| phase != FitPhase::Refinement).unwrap();
        let equation_error = fit(
            &model,
            &log,
            &FitOptions {
                equation_error_only: true,
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(
            first.stage.contains("before the output-error refinement"),
            "{}",
            first.stage
        );
        assert!(equation_error.stage.starts_with("equation error"));
        assert!(whole.stage.starts_with("output error"), "{}", whole.stage);
        assert_eq!(first.parameter(STIFFNESS), equation_error.parameter(STIFFNESS));
        let mut steps = 0;
        let during = fit_with(&model, &log, &options, &mut |phase| {
            steps += usize::from(phase == FitPhase::Refinement);
            phase != FitPhase::Refinement || steps < 3
        })
        .unwrap();
        assert!(
            during.stage.contains("interrupted during the refinement"),
            "{}",
            during.stage
        );
        let k = |r: &FitReport| r.parameter(STIFFNESS).unwrap().value;
        println!(
            "stiffness: equation error {}, one step {}, whole {}",
            k(&equation_error),
            k(&during),
            k(&whole)
        );
        assert!(k(&during) != k(&equation_error) && k(&during) != k(&whole));
    }

    #[test]
    fn a_prior_with_a_stiffness_schedule_says_one_constant_stiffness_is_fitted() {
        let text = include_str!("../../../assets/scenarios/paper-crack-integral.toml");
        let loaded = crate::scenario::load_str(text, "crack.toml", std::path::Path::new(".")).unwrap();
        let (model, log, _) = log_of(loaded);
        let report = fit(&model, &log, &FitOptions::default()).unwrap();
        assert!(
            report
                .log_notes
                .iter()
                .any(|n| n.contains("piecewise_time") && n.contains("not fitted")),
            "{:?}",
            report.log_notes
        );
        let (model, log, _) = log_of_a_run();
        assert!(fit(&model, &log, &FitOptions::default()).unwrap().log_notes.is_empty());
    }
}
