//! The simulation, in three parts with one owner each (MuJoCo's mjModel / mjData, Pinocchio's
//! Model / Data):
//!
//! - [`SimModel`] (`model.rs`): what never changes during a run, built once from a scenario
//!   (robot models, true plant, surface, tool, task geometry, rates), shared behind an `Arc`;
//! - [`Params`] (`params.rs`): what a user tunes (gains, gamma, alpha, f_d, k_e, sensor noise,
//!   path speed), plain typed data, changed only between steps;
//! - [`SimData`] (`data.rs`): what the run mutates (plant state, controller memory, sensor
//!   state, trace).
//!
//! [`step`] (`step.rs`) takes `(&SimModel, &Params, &mut SimData)`; the stability analysis
//! (`analysis.rs`) takes `(&SimModel, &Params)`. [`Simulation`] bundles the three for callers
//! that run one scenario; cloning it (a branch, a comparison) copies the parameters and the
//! data and shares the model.

mod analysis;
mod data;
pub mod hardware;
mod model;
mod params;
pub mod small_signal;
mod step;

use std::sync::Arc;

pub use analysis::{
    ANALYSIS_POSES, BOUNCING_WINDOW_MAX_S, BouncingBound, PathAnalysis, PathSample, StabilitySummary, StiffnessCase,
    likely_cause, path_poses, stability_summary,
};
pub use data::SimData;
pub use model::{RUNAWAY_FORCE_FACTOR, RUNAWAY_FORCE_FLOOR_N, SimModel};
pub use params::Params;
pub use step::step;

use crate::metrics::{Metrics, compute};
use crate::scenario::{LoadedScenario, ScenarioError};
use crate::tuning::{Applied, Resolved, Tunable, TuningError, resolve, split_overrides};

/// The run stopped because the simulation diverged or the controller failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the run stopped at t = {time_s:.4} s: {what}. Likely cause: {likely_cause}")]
pub struct SimError {
    /// When.
    pub time_s: f64,
    /// What happened.
    pub what: String,
    /// The most likely reason, from the stability analysis.
    pub likely_cause: String,
}

/// Sets each named parameter in `params` (names that [`resolve`] sends to the model are an
/// error here: they need a rebuilt model); errors name `file` and the parameter.
pub fn apply_overrides(params: &mut Params, overrides: &[(String, f64)], file: &str) -> Result<(), ScenarioError> {
    for (name, value) in overrides {
        let invalid = |message: String| ScenarioError::Parameter {
            file: file.to_string(),
            field: name.clone(),
            message,
        };
        let Resolved::Param(tunable) = resolve(name) else {
            return Err(invalid(
                "is part of the model, not a run parameter: rebuild the scenario with it".into(),
            ));
        };
        tunable.set(params, *value).map_err(|e| match e {
            TuningError::Invalid { message, .. } => invalid(message),
            other => invalid(other.to_string()),
        })?;
    }
    Ok(())
}

/// One run: the shared model, its parameters and its data.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The constant part (shared between clones).
    pub model: Arc<SimModel>,
    /// The parameters in effect.
    pub params: Params,
    /// The run's state and trace.
    pub data: SimData,
}

impl Simulation {
    /// Builds the scenario's model and a run at t = 0 with the scenario's parameters; every
    /// error names the scenario field.
    pub fn new(loaded: LoadedScenario) -> Result<Self, ScenarioError> {
        Ok(Self::from_model(Arc::new(SimModel::new(loaded)?)))
    }

    /// A run at t = 0 with parameters given by name (`forcelab run --set`, `sweep --grid`,
    /// `gui --set`): each tunable's name or alias sets its [`Params`] field; any other name
    /// (the control rate, a scenario path) rebuilds the model with the changed scenario.
    pub fn with_overrides(loaded: &LoadedScenario, overrides: &[(String, f64)]) -> Result<Self, ScenarioError> {
        let (live, model_level) = split_overrides(overrides);
        let model = if model_level.is_empty() {
            SimModel::new(loaded.clone())?
        } else {
            SimModel::new(crate::scenario::with_overrides(loaded, &model_level)?)?
        };
        let model = Arc::new(model);
        let mut params = model.scenario_params();
        apply_overrides(&mut params, &live, &loaded.source_name)?;
        Ok(Self::with_params(model, params))
    }

    /// A run at t = 0 on a model built before, with the scenario's parameters.
    pub fn from_model(model: Arc<SimModel>) -> Self {
        let params = model.scenario_params();
        Self::with_params(model, params)
    }

    /// A run at t = 0 on `model` with `params`.
    pub fn with_params(model: Arc<SimModel>, params: Params) -> Self {
        let data = SimData::new(&model);
        Self { model, params, data }
    }

    /// The scenario it was built from.
    pub fn loaded(&self) -> &LoadedScenario {
        &self.model.loaded
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.data.state.time_s
    }

    /// Control steps in the whole run.
    pub fn control_steps_total(&self) -> u64 {
        self.model.control_steps_total
    }

    /// Control steps done.
    pub fn control_steps_done(&self) -> u64 {
        self.data.control_steps_done
    }

    /// True once the scenario's duration is simulated.
    pub fn finished(&self) -> bool {
        self.data.control_steps_done >= self.model.control_steps_total
    }

    /// One control period: sense, control, then the physics substeps with the torque held.
    pub fn step(&mut self) -> Result<(), SimError> {
        step(&self.model, &self.params, &mut self.data)
    }

    /// Runs to the end (or to the first error; the trace keeps what was simulated).
    pub fn run(&mut self) -> Result<(), SimError> {
        while !self.finished() {
            self.step()?;
        }
        Ok(())
    }

    /// Sets a parameter between steps. A new path speed re-anchors the path where the
    /// reference is now, so that it does not jump; the control rate is part of the model, so
    /// it returns [`Applied::NeedsRestart`] and changes nothing here.
    pub fn set(&mut self, tunable: Tunable, value: f64) -> Result<Applied, TuningError> {
        let old_speed = self.params.control.path_speed_m_per_s;
        let applied = tunable.set(&mut self.params, value)?;
        if tunable == Tunable::PathSpeed {
            self.data
                .controller
                .path
                .reanchor(old_speed, self.data.state.time_s, self.model.controller.stops());
        }
        Ok(applied)
    }

    /// Metrics of the trace so far.
    pub fn metrics(&self) -> Metrics {
        let path = self.data.controller.path;
        let speed = self.params.control.path_speed_m_per_s;
        let stops = self.model.controller.stops();
        compute(&self.data.trace, &self.model.loaded.scenario.metrics, |t| {
            path.moving_at(speed, t, stops)
        })
    }

    /// The stability analysis ([`stability_summary`]): the small-signal bound of the whole
    /// loop, the bouncing boundary, and the force-axis model along the path. Simulates (tens of
    /// milliseconds to a second), so it is computed on request.
    pub fn stability(&self) -> StabilitySummary {
        stability_summary(&self.model, &self.params)
    }

    /// The most likely reason for a divergence, from the stability analysis.
    pub fn likely_cause(&self) -> String {
        likely_cause(&self.model, &self.params)
    }
}
