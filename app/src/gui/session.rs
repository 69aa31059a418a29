//! The GUI's simulation session, free of any UI type: the scenario and its tuned parameters,
//! the main run, an optional comparison run (a second controller in lockstep) and an optional
//! branch (the main run's state copied at a moment, carrying on with the gains it had), their
//! visual histories, and the queue of pending actions that the simulation applies at a control
//! step boundary (as MuJoCo `simulate` does). The window's physics thread advances it in
//! wall-clock time (`physics.rs`); without that thread (tests, prefill) [`Session::advance`]
//! steps it within a per-frame wall-time budget.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use std::sync::Arc;

use anyhow::Context;
use sim_core::control::{ForceLaw, PAPER_GAMMA_PER_SAMPLE};
use sim_core::scenario::{LoadedScenario, with_overrides};
use sim_core::scene::SceneFrame;
use sim_core::sim::{Params, SimModel, Simulation};
use sim_core::tuning::{Applied, Tunable};

use super::session_log::{ChangeKind, Recorded, ReplayEvent, Replayed, SessionLog};

/// Visual history rate (poses kept for the scrubber and the tip path), Hz.
pub const HISTORY_RATE_HZ: f64 = sim_core::scene::VISUAL_RATE_HZ;

/// One simulation with what the GUI keeps of it.
pub struct Run {
    /// The simulation (its trace holds every control step).
    pub sim: Simulation,
    /// Scene frames at [`HISTORY_RATE_HZ`].
    pub history: Vec<SceneFrame>,
    /// Why it stopped early (divergence, singular pose): when, where and why.
    pub error: Option<String>,
    next_history_s: f64,
}

impl Run {
    /// A run at t = 0.
    pub fn new(sim: Simulation) -> Self {
        let mut run = Self {
            sim,
            history: Vec::new(),
            error: None,
            next_history_s: 0.0,
        };
        run.record();
        run
    }

    fn record(&mut self) {
        if self.sim.data.state.time_s + 1e-9 >= self.next_history_s {
            self.history.push(self.sim.scene_frame());
            self.next_history_s += 1.0 / HISTORY_RATE_HZ;
        }
    }

    /// True when it can take no more steps (end of the scenario, or an error).
    pub fn done(&self) -> bool {
        self.error.is_some() || self.sim.finished()
    }

    /// One control step (nothing once done).
    pub fn step(&mut self) {
        if self.done() {
            return;
        }
        match self.sim.step() {
            Ok(()) => self.record(),
            Err(e) => {
                // The error says when, what, and the likely cause.
                self.error = Some(e.to_string());
            }
        }
    }

    /// The history frame nearest `time_s`.
    pub fn frame_at(&self, time_s: f64) -> Option<&SceneFrame> {
        let k = (time_s * HISTORY_RATE_HZ).round().max(0.0) as usize;
        self.history.get(k.min(self.history.len().saturating_sub(1)))
    }
}

/// A force law to run: the controller selector's choices, and the comparison run's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    /// The proposed law with the per-sample integral (the tuned gamma, else the scenario's,
    /// else the paper's [`PAPER_GAMMA_PER_SAMPLE`]).
    Integral,
    /// The conventional impedance controller (fixed K, no integral): the project's baseline.
    Conventional,
    /// The proposed law without the integral (gamma = 0), as in Fig. 2.
    NoIntegral,
}

impl Law {
    /// What a comparison run can be.
    pub const ALL: [Law; 2] = [Law::Conventional, Law::NoIntegral];
    /// The controller selector's choices.
    pub const CHOICES: [Law; 3] = [Law::Integral, Law::NoIntegral, Law::Conventional];

    /// The law of a parameter set.
    pub fn of(params: &Params) -> Self {
        match params.control.law {
            ForceLaw::Conventional => Law::Conventional,
            ForceLaw::Proposed { gamma } if gamma > 0.0 => Law::Integral,
            ForceLaw::Proposed { .. } => Law::NoIntegral,
        }
    }

    /// Label.
    pub fn label(self) -> &'static str {
        match self {
            Law::Integral => "proposed + integral",
            Law::Conventional => "conventional impedance",
            Law::NoIntegral => "proposed, no integral",
        }
    }

    /// The force law, with `gamma` for the integral.
    fn force_law(self, gamma: f64) -> ForceLaw {
        match self {
            Law::Integral => ForceLaw::Proposed { gamma },
            Law::Conventional => ForceLaw::Conventional,
            Law::NoIntegral => ForceLaw::Proposed { gamma: 0.0 },
        }
    }
}

/// A model built for a scenario being loaded (equal when it is the same model).
#[derive(Clone, Debug)]
pub struct BuiltModel(pub Arc<SimModel>);

impl PartialEq for BuiltModel {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// An action queued by the UI; applied at the next step boundary.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Set a parameter.
    Set(Tunable, f64),
    /// Switch the main run's force law (from t = 0, keeping every tuned value).
    SetLaw(Law),
    /// Start again from t = 0 with the current parameters.
    Reset,
    /// One control step (while paused).
    Step,
    /// Replace the scenario.
    Load(Box<LoadedScenario>),
    /// Replace the scenario by one whose model was built off the UI and physics threads.
    LoadBuilt(Box<LoadedScenario>, BuiltModel),
    /// Start (or stop) a comparison run, from t = 0 (with a reset).
    Compare(Option<Law>),
    /// Copy the main run now into the branch overlay (which keeps the current gains).
    Branch,
    /// Drop the branch overlay.
    ClearBranch,
    /// Undo the last parameter change.
    Undo,
    /// Redo the last undone change.
    Redo,
}

/// Everything the GUI simulates.
pub struct Session {
    /// The scenario as loaded.
    pub base: LoadedScenario,
    /// The model built from it (rebuilt only for a new scenario or control rate).
    pub model: Arc<SimModel>,
    /// The tuned parameters (kept across resets, law switches and comparisons).
    pub overrides: BTreeMap<Tunable, f64>,
    /// The main run's force law.
    pub law: Law,
    /// The main run.
    pub main: Run,
    /// The comparison run, in lockstep with the main one.
    pub compare: Option<(Law, Run)>,
    /// The branch overlay: the main run copied at `branch_time_s`, with the gains it had then.
    pub branch: Option<Run>,
    /// When the branch was taken, s.
    pub branch_time_s: f64,
    /// Playing (false: paused).
    pub playing: bool,
    /// Simulated seconds per wall second (0.1..10).
    pub speed: f64,
    /// As fast as possible (ignores `speed`).
    pub max_speed: bool,
    /// What the last frame achieved, simulated seconds per wall second.
    pub achieved_speed: f64,
    /// Messages for the user (rejected values, restarts), newest last.
    pub messages: Vec<String>,
    /// Counts rebuilds of the main run (resets, loads): the scene is re-read when it changes.
    pub generation: u64,
    /// Counts [`SimModel`] builds (a scenario load or a new control rate; never a slider move).
    pub model_builds: u64,
    /// The changes made, undo and redo, and the replay log of the current runs.
    pub log: SessionLog,
    /// A log of the user's robot drawn beside the runs.
    pub measured: Option<super::measured::MeasuredOverlay>,
    /// How the next log is read (its column map, the sensor's frame, a bag's topics).
    pub log_options: super::log_options::LogOptionsText,
    pending: Vec<Action>,
}

/// The model of `base` at the tuned control rate (through the one route from names to a run).
fn build_model(base: &LoadedScenario, overrides: &BTreeMap<Tunable, f64>) -> anyhow::Result<Arc<SimModel>> {
    let rate: Vec<(String, f64)> = overrides
        .get(&Tunable::ControlRate)
        .map(|rate| (Tunable::ControlRate.path().to_string(), *rate))
        .into_iter()
        .collect();
    let (model, _) =
        sim_core::tuning::build_model(base, &rate).with_context(|| format!("building {}", base.source_name))?;
    Ok(model)
}

/// The parameters of a run with `law`: the scenario's, the law, then every tuned value that
/// applies to it.
fn params_for(model: &SimModel, overrides: &BTreeMap<Tunable, f64>, law: Law) -> anyhow::Result<Params> {
    let mut params = model.scenario_params();
    let gamma = overrides
        .get(&Tunable::Gamma)
        .copied()
        .unwrap_or(match params.control.law {
            ForceLaw::Proposed { gamma } if gamma > 0.0 => gamma,
            _ => PAPER_GAMMA_PER_SAMPLE,
        });
    params.control.law = law.force_law(gamma);
    for (t, v) in overrides {
        if *t != Tunable::Gamma && t.applies_to(&params) {
            t.set(&mut params, *v)?;
        }
    }
    Ok(params)
}

impl Session {
    /// A paused session at t = 0.
    pub fn new(base: LoadedScenario) -> anyhow::Result<Self> {
        let model = build_model(&base, &BTreeMap::new())?;
        let params = model.scenario_params();
        let law = Law::of(&params);
        let main = Run::new(Simulation::with_params(model.clone(), params));
        let mut session = Self {
            base,
            model,
            overrides: BTreeMap::new(),
            law,
            main,
            compare: None,
            branch: None,
            branch_time_s: 0.0,
            playing: false,
            speed: 1.0,
            max_speed: false,
            achieved_speed: 0.0,
            messages: Vec::new(),
            generation: 0,
            model_builds: 1,
            log: SessionLog::default(),
            measured: None,
            log_options: Default::default(),
            pending: Vec::new(),
        };
        session.note_load_warnings();
        Ok(session)
    }

    /// What the URDF loader changed or left out (a repaired inertia, an ignored mimic), among
    /// the messages, as the CLI prints it.
    fn note_load_warnings(&mut self) {
        for w in self.model.plant.model.load_warnings.clone() {
            self.note(format!("warning: {w}"));
        }
    }

    /// Applies parameters given by name at t = 0 (`forcelab gui --set`): a run parameter
    /// becomes a tuned value (as a slider move would make it), anything else (the control
    /// rate, a scenario field) is written into the scenario, which is loaded anew.
    pub fn set_overrides(&mut self, overrides: &[(String, f64)]) -> anyhow::Result<()> {
        let (live, model_level) = sim_core::tuning::split_overrides(overrides);
        if !model_level.is_empty() {
            let loaded = with_overrides(&self.base, &model_level)?;
            self.load(loaded, None)?;
        }
        for (name, value) in live {
            if let Some(t) = Tunable::from_name(&name) {
                self.apply(Action::Set(t, value))
                    .with_context(|| format!("--set {name}={value}"))?;
            }
        }
        Ok(())
    }

    /// Queues an action for the next step boundary.
    pub fn queue(&mut self, action: Action) {
        self.pending.push(action);
    }

    /// Actions not yet applied.
    pub fn pending(&self) -> &[Action] {
        &self.pending
    }

    /// The value the UI should show for `t`: the queued one, else the one in effect.
    pub fn shown_value(&self, t: Tunable) -> Option<f64> {
        self.pending
            .iter()
            .rev()
            .find_map(|a| match a {
                Action::Set(p, v) if *p == t => Some(*v),
                _ => None,
            })
            .or_else(|| t.value(&self.main.sim))
    }

    fn note(&mut self, message: String) {
        self.messages.push(message);
        if self.messages.len() > 8 {
            self.messages.remove(0);
        }
    }

    /// Starts every run again at t = 0: the main one with `law` and the tuned values, the
    /// comparison (with its own law) with the same tuned values. The branch is dropped. The
    /// model is rebuilt only when the control rate differs from the model's. Nothing changes
    /// when a build fails.
    fn restart(&mut self, law: Law, compare: Option<Law>) -> anyhow::Result<()> {
        let rate = self.overrides.get(&Tunable::ControlRate).copied();
        let model = if rate.is_some_and(|r| r != self.model.control_rate_hz()) {
            self.model_builds += 1;
            build_model(&self.base, &self.overrides)?
        } else {
            self.model.clone()
        };
        let main = Run::new(Simulation::with_params(
            model.clone(),
            params_for(&model, &self.overrides, law)?,
        ));
        let compare = match compare {
            Some(kind) => Some((
                kind,
                Run::new(Simulation::with_params(
                    model.clone(),
                    params_for(&model, &self.overrides, kind)?,
                )),
            )),
            None => None,
        };
        self.model = model;
        self.law = law;
        self.main = main;
        self.compare = compare;
        self.branch = None;
        self.generation += 1;
        self.log.start_overrides = self.overrides.clone();
        self.log.replay.clear();
        Ok(())
    }

    /// Starts again from t = 0 with the current scenario, parameters and comparison.
    fn reset(&mut self) -> anyhow::Result<()> {
        let compare = self.compare.as_ref().map(|(k, _)| *k);
        self.restart(self.law, compare)
    }

    /// Replaces the scenario: a new model (`model`, or built here), no tuned values.
    fn load(&mut self, loaded: LoadedScenario, model: Option<Arc<SimModel>>) -> anyhow::Result<()> {
        let model = match model {
            Some(m) => m,
            None => build_model(&loaded, &BTreeMap::new())?,
        };
        self.model_builds += 1;
        let compare = self.compare.as_ref().map(|(k, _)| *k);
        let previous = (
            std::mem::replace(&mut self.base, loaded),
            std::mem::replace(&mut self.model, model),
            std::mem::take(&mut self.overrides),
        );
        let law = Law::of(&self.model.scenario_params());
        if let Err(e) = self.restart(law, compare) {
            (self.base, self.model, self.overrides) = previous;
            return Err(e);
        }
        self.note_load_warnings();
        Ok(())
    }

    /// Applies the queued actions (this is a step boundary); a log beside the runs is made
    /// again through a new model (a new scenario or control rate), or closed where it does not
    /// fit the new arm.
    pub fn apply_pending(&mut self) {
        let actions = std::mem::take(&mut self.pending);
        for action in actions {
            if let Err(e) = self.apply(action) {
                self.note(format!("{e:#}"));
            }
        }
        if let Some(m) = &self.measured
            && !m.is_for(&self.model)
        {
            match m.remade_for(Arc::clone(&self.model)) {
                Ok(remade) => self.measured = Some(remade),
                Err(e) => {
                    self.note(format!("the log is closed: {e}"));
                    self.measured = None;
                }
            }
        }
    }

    /// Applies one action now (this must be a step boundary): [`Self::apply_pending`] and the
    /// session file's replay.
    pub(super) fn apply_now(&mut self, action: Action) -> anyhow::Result<()> {
        self.apply(action)
    }

    fn replayed(&mut self, replayed: Replayed) {
        let step = self.main.sim.control_steps_done();
        self.log.replay.push(ReplayEvent { step, replayed });
    }

    /// Sets `t` to `v` and records the change as `kind`.
    fn set_recorded(&mut self, t: Tunable, v: f64, kind: ChangeKind) -> anyhow::Result<()> {
        let from = t.value(&self.main.sim);
        self.set_value(t, v)?;
        self.log.record(Recorded {
            generation: self.generation,
            time_s: self.main.sim.time_s(),
            tunable: t,
            from,
            to: v,
            kind,
        });
        Ok(())
    }

    fn apply(&mut self, action: Action) -> anyhow::Result<()> {
        match action {
            Action::Set(t, v) => self.set_recorded(t, v, ChangeKind::Set)?,
            Action::Undo => {
                if let Some((t, from, _)) = self.log.take_undo() {
                    self.set_recorded(t, from, ChangeKind::Undo)?;
                }
            }
            Action::Redo => {
                if let Some((t, _, to)) = self.log.take_redo() {
                    self.set_recorded(t, to, ChangeKind::Redo)?;
                }
            }
            other => self.apply_other(other)?,
        }
        Ok(())
    }

    /// Sets a parameter on the runs it applies to (a restart when it needs one).
    fn set_value(&mut self, t: Tunable, v: f64) -> anyhow::Result<()> {
        let applied = t.set_on(&mut self.main.sim, v)?;
        self.replayed(Replayed::Set {
            name: t.path().to_string(),
            value: v,
        });
        self.overrides.insert(t, v);
        if let Some((_, run)) = self.compare.as_mut()
            && t.applies_to(&run.sim.params)
            && t != Tunable::Gamma
        {
            t.set_on(&mut run.sim, v)?;
        }
        if applied == Applied::NeedsRestart {
            self.note(format!("{} changed: restarted from t = 0", t.path()));
            self.reset()?;
        }
        Ok(())
    }

    fn apply_other(&mut self, action: Action) -> anyhow::Result<()> {
        match action {
            // `apply` handles these before it calls here.
            Action::Set(..) | Action::Undo | Action::Redo => {}
            Action::SetLaw(law) => {
                let compare = self.compare.as_ref().map(|(k, _)| *k);
                self.restart(law, compare)?;
            }
            Action::Reset => self.reset()?,
            Action::Step => {
                self.step_all();
            }
            Action::Load(loaded) => self.load(*loaded, None)?,
            Action::LoadBuilt(loaded, model) => self.load(*loaded, Some(model.0))?,
            Action::Compare(kind) => self.restart(self.law, kind)?,
            Action::Branch => {
                self.replayed(Replayed::Branch);
                self.branch_time_s = self.main.sim.data.state.time_s;
                let mut copy = Run::new(self.main.sim.clone());
                copy.history = self.main.history.clone();
                copy.next_history_s = self.main.next_history_s;
                copy.error = self.main.error.clone();
                self.branch = Some(copy);
            }
            Action::ClearBranch => {
                self.replayed(Replayed::ClearBranch);
                self.branch = None;
            }
        }
        Ok(())
    }

    /// One control step of every run (the main one, the comparison, the branch).
    pub(super) fn step_all(&mut self) {
        self.main.step();
        if let Some((_, run)) = self.compare.as_mut() {
            run.step();
        }
        if let Some(run) = self.branch.as_mut() {
            run.step();
        }
    }

    /// Applies pending actions, then (while playing) simulates `wall_dt_s * speed` seconds, but
    /// for at most `budget` of wall time. Stops playing at the end or on an error.
    pub fn advance(&mut self, wall_dt_s: f64, budget: Duration) {
        self.apply_pending();
        if !self.playing {
            self.achieved_speed = 0.0;
            return;
        }
        let t0 = self.main.sim.data.state.time_s;
        let target = if self.max_speed {
            f64::INFINITY
        } else {
            t0 + wall_dt_s.clamp(0.0, 0.1) * self.speed.clamp(0.1, 10.0)
        };
        self.step_toward(target, budget);
        self.achieved_speed = (self.main.sim.data.state.time_s - t0) / wall_dt_s.max(1e-6);
    }

    /// Steps every run until the main one reaches `target_s` (to the nearest control step),
    /// ends, or `budget` of wall time is spent; stops playing at the end. Returns true when it
    /// stopped short of the target (more work is due).
    pub(super) fn step_toward(&mut self, target_s: f64, budget: Duration) -> bool {
        let start = Instant::now();
        let half_step = 0.5 * self.main.sim.model.controller.dt_secs;
        while self.main.sim.time_s() + half_step < target_s && !self.main.done() {
            self.step_all();
            // Check the clock every few steps: a step takes microseconds.
            if self.main.sim.control_steps_done().is_multiple_of(16) && start.elapsed() >= budget {
                break;
            }
        }
        if self.main.done() {
            self.playing = false;
        }
        self.main.sim.time_s() + half_step < target_s && !self.main.done()
    }
}

#[cfg(test)]
#[path = "session_tests.rs"]
pub(super) mod tests;
