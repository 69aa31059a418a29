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
//! data and shares the model. Named parameters (`--set`, the sweep's grid, the GUI's sliders)
//! reach a run through the name table above this tier (`crate::tuning::build_run`), never from
//! here.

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
    likely_cause, path_poses, stability_summary, stability_summary_cached,
};
pub use data::SimData;
pub use model::{RUNAWAY_FORCE_FACTOR, RUNAWAY_FORCE_FLOOR_N, SimModel};
pub use params::Params;
pub use step::{Sensed, step};

use crate::metrics::{Metrics, compute};
use crate::scenario::{LoadedScenario, ScenarioError};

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

    /// The first half of a control period for a controller outside the simulator (a
    /// `forcelab_control::RtController`, the Python or C controller): what it reads now. Call
    /// once per period, then [`Self::actuate`] with its output (the sensor's noise stream moves
    /// on at each call).
    pub fn sense(&mut self) -> Sensed {
        step::sense(&self.model, &self.params, &mut self.data, step::Encoders::AsModelled)
    }

    /// The second half of a control period: `control` (its torque and diagnostics) through the
    /// drives and the physics substeps, one trace row, the divergence checks. With the
    /// simulator's own controller's output this is exactly [`Self::step`].
    pub fn actuate(&mut self, sensed: Sensed, control: crate::control::ControlStep) -> Result<(), SimError> {
        step::actuate(&self.model, &self.params, &mut self.data, sensed, control).map_err(|mut e| {
            if e.likely_cause.is_empty() {
                e.likely_cause = likely_cause(&self.model, &self.params);
            }
            e
        })
    }

    /// Runs to the end (or to the first error; the trace keeps what was simulated).
    pub fn run(&mut self) -> Result<(), SimError> {
        while !self.finished() {
            self.step()?;
        }
        Ok(())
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

    /// The standing end's oscillation of `metrics` (this run's) when it does not ring down
    /// ([`crate::metrics::StandingOscillation::sustained`], above the floor that this run's f_d
    /// and sensor noise give).
    pub fn sustained_oscillation(&self, metrics: &Metrics) -> Option<crate::metrics::StandingOscillation> {
        let floor = crate::metrics::oscillation_floor_n(metrics.force_desired_n, self.params.sensor_noise_std_n);
        metrics.standing_oscillation.filter(|o| o.sustained(floor))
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
