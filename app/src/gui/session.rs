//! The GUI's simulation session, free of any UI type: the scenario and its tuned parameters,
//! the main run, an optional comparison run (a second controller in lockstep) and an optional
//! branch (the main run's state copied at a moment, carrying on with the gains it had), their
//! visual histories, and the queue of pending actions that the simulation applies at a control
//! step boundary (as MuJoCo `simulate` does). It advances within a per-frame wall-time budget,
//! so the window never waits for the physics.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use std::sync::Arc;

use anyhow::Context;
use sim_core::control::{ForceLaw, PAPER_GAMMA_PER_SAMPLE};
use sim_core::scenario::{LoadedScenario, with_overrides};
use sim_core::scene::SceneFrame;
use sim_core::sim::{Params, SimModel, Simulation};
use sim_core::tuning::{Applied, Tunable};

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
    /// Start (or stop) a comparison run, from t = 0 (with a reset).
    Compare(Option<Law>),
    /// Copy the main run now into the branch overlay (which keeps the current gains).
    Branch,
    /// Drop the branch overlay.
    ClearBranch,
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
    /// What the last frame achieved, simulated seconds per wall second.
    pub achieved_speed: f64,
    /// Messages for the user (rejected values, restarts), newest last.
    pub messages: Vec<String>,
    /// Counts rebuilds of the main run (resets, loads): the scene is re-read when it changes.
    pub generation: u64,
    /// Counts [`SimModel`] builds (a scenario load or a new control rate; never a slider move).
    pub model_builds: u64,
    pending: Vec<Action>,
}

/// The model of `base` at the tuned control rate.
fn build_model(base: &LoadedScenario, overrides: &BTreeMap<Tunable, f64>) -> anyhow::Result<SimModel> {
    let loaded = match overrides.get(&Tunable::ControlRate) {
        Some(rate) => with_overrides(base, &[(Tunable::ControlRate.path().to_string(), *rate)])?,
        None => base.clone(),
    };
    SimModel::new(loaded).with_context(|| format!("building {}", base.source_name))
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
        let model = Arc::new(build_model(&base, &BTreeMap::new())?);
        let params = model.scenario_params();
        let law = Law::of(&params);
        let main = Run::new(Simulation::with_params(model.clone(), params));
        Ok(Self {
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
            achieved_speed: 0.0,
            messages: Vec::new(),
            generation: 0,
            model_builds: 1,
            pending: Vec::new(),
        })
    }

    /// Applies parameters given by name at t = 0 (`forcelab gui --set`): a run parameter
    /// becomes a tuned value (as a slider move would make it), anything else (the control
    /// rate, a scenario field) is written into the scenario, which is loaded anew.
    pub fn set_overrides(&mut self, overrides: &[(String, f64)]) -> anyhow::Result<()> {
        let (live, model_level) = sim_core::tuning::split_overrides(overrides);
        if !model_level.is_empty() {
            let loaded = with_overrides(&self.base, &model_level)?;
            self.load(loaded)?;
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
            Arc::new(build_model(&self.base, &self.overrides)?)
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
        Ok(())
    }

    /// Starts again from t = 0 with the current scenario, parameters and comparison.
    fn reset(&mut self) -> anyhow::Result<()> {
        let compare = self.compare.as_ref().map(|(k, _)| *k);
        self.restart(self.law, compare)
    }

    /// Replaces the scenario: a new model, no tuned values.
    fn load(&mut self, loaded: LoadedScenario) -> anyhow::Result<()> {
        let model = Arc::new(build_model(&loaded, &BTreeMap::new())?);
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
        Ok(())
    }

    /// Applies the queued actions (this is a step boundary).
    pub fn apply_pending(&mut self) {
        let actions = std::mem::take(&mut self.pending);
        for action in actions {
            if let Err(e) = self.apply(action) {
                self.note(format!("{e:#}"));
            }
        }
    }

    fn apply(&mut self, action: Action) -> anyhow::Result<()> {
        match action {
            Action::Set(t, v) => {
                let applied = self.main.sim.set(t, v)?;
                self.overrides.insert(t, v);
                if let Some((_, run)) = self.compare.as_mut()
                    && t.applies_to(&run.sim.params)
                    && t != Tunable::Gamma
                {
                    run.sim.set(t, v)?;
                }
                if applied == Applied::NeedsRestart {
                    self.note(format!("{} changed: restarted from t = 0", t.path()));
                    self.reset()?;
                }
            }
            Action::SetLaw(law) => {
                let compare = self.compare.as_ref().map(|(k, _)| *k);
                self.restart(law, compare)?;
            }
            Action::Reset => self.reset()?,
            Action::Step => {
                self.step_all();
            }
            Action::Load(loaded) => self.load(*loaded)?,
            Action::Compare(kind) => self.restart(self.law, kind)?,
            Action::Branch => {
                self.branch_time_s = self.main.sim.data.state.time_s;
                let mut copy = Run::new(self.main.sim.clone());
                copy.history = self.main.history.clone();
                copy.next_history_s = self.main.next_history_s;
                copy.error = self.main.error.clone();
                self.branch = Some(copy);
            }
            Action::ClearBranch => self.branch = None,
        }
        Ok(())
    }

    fn step_all(&mut self) {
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
        let start = Instant::now();
        let t0 = self.main.sim.data.state.time_s;
        let target = t0 + wall_dt_s.clamp(0.0, 0.1) * self.speed.clamp(0.1, 10.0);
        let half_step = 0.5 * self.main.sim.model.controller.dt_secs;
        while self.main.sim.data.state.time_s + half_step < target && !self.main.done() {
            self.step_all();
            // Check the clock every few steps: a step takes microseconds.
            if self.main.sim.control_steps_done().is_multiple_of(16) && start.elapsed() >= budget {
                break;
            }
        }
        self.achieved_speed = (self.main.sim.data.state.time_s - t0) / wall_dt_s.max(1e-6);
        if self.main.done() {
            self.playing = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::tuning::{Axis, Gain};

    fn session() -> Session {
        let loaded = crate::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap();
        Session::new(loaded).unwrap()
    }

    #[test]
    fn queued_gains_reach_the_controller_only_at_the_step_boundary() {
        let mut s = session();
        let b = Tunable::Gain(Axis::Force, Gain::B);
        s.queue(Action::Set(b, 250.0));
        assert_eq!(b.value(&s.main.sim), Some(440.0), "not applied before the boundary");
        assert_eq!(s.shown_value(b), Some(250.0), "the UI shows the queued value");
        s.advance(0.0, Duration::from_millis(5));
        assert_eq!(b.value(&s.main.sim), Some(250.0));
        assert!(s.pending().is_empty());
    }

    #[test]
    fn playing_advances_by_speed_and_budget_and_reset_replays_the_tuning() {
        let mut s = session();
        s.playing = true;
        s.speed = 2.0;
        s.advance(0.05, Duration::from_secs(5));
        assert!(
            (s.main.sim.data.state.time_s - 0.1).abs() < 1.5e-3,
            "{}",
            s.main.sim.data.state.time_s
        );
        assert!(s.main.history.len() >= 6);
        s.queue(Action::Set(Tunable::Gamma, 0.1));
        s.queue(Action::Reset);
        s.advance(0.0, Duration::from_millis(1));
        assert_eq!(s.main.sim.data.state.time_s, 0.0);
        assert_eq!(
            Tunable::Gamma.value(&s.main.sim),
            Some(0.1),
            "a reset keeps the tuned gamma"
        );
        // A tiny budget still makes progress but stops early.
        s.advance(0.1, Duration::ZERO);
        assert!(s.main.sim.data.state.time_s > 0.0 && s.main.sim.data.state.time_s < 0.1);
    }

    #[test]
    fn compare_runs_in_lockstep_and_branch_keeps_the_old_gains() {
        let mut s = session();
        s.queue(Action::Compare(Some(Law::Conventional)));
        s.playing = true;
        s.advance(0.1, Duration::from_secs(5));
        let (_, cmp) = s.compare.as_ref().unwrap();
        assert_eq!(cmp.sim.data.state.time_s, s.main.sim.data.state.time_s);
        assert!(matches!(
            cmp.sim.params.control.law,
            sim_core::control::ForceLaw::Conventional
        ));
        s.queue(Action::Branch);
        s.queue(Action::Set(Tunable::Gamma, 0.0));
        s.advance(0.1, Duration::from_secs(5));
        let branch = s.branch.as_ref().unwrap();
        assert_eq!(Tunable::Gamma.value(&branch.sim), Some(0.3));
        assert_eq!(Tunable::Gamma.value(&s.main.sim), Some(0.0));
        assert_eq!(branch.sim.data.state.time_s, s.main.sim.data.state.time_s);
    }

    /// Before Params, switching the force law loaded a re-serialised scenario and dropped
    /// every tuned value; a slider move rebuilt nothing only by luck of the code path.
    #[test]
    fn switching_the_law_keeps_every_tuned_value_and_sliders_never_rebuild_the_model() {
        let mut s = session();
        let b = Tunable::Gain(Axis::Force, Gain::B);
        let model = Arc::clone(&s.model);
        for (t, v) in [
            (b, 300.0),
            (Tunable::Gamma, 0.25),
            (Tunable::Stiffness, 6e4),
            (Tunable::Alpha, 1.5),
        ] {
            s.queue(Action::Set(t, v));
        }
        s.playing = true;
        s.advance(0.05, Duration::from_secs(5));
        assert_eq!(s.model_builds, 1, "slider moves build no model");
        assert!(
            Arc::ptr_eq(&model, &s.main.sim.model),
            "the run still uses the first model"
        );
        s.queue(Action::SetLaw(Law::Conventional));
        s.advance(0.0, Duration::ZERO);
        assert_eq!(s.law, Law::Conventional);
        assert_eq!(s.main.sim.params.control.law, sim_core::control::ForceLaw::Conventional);
        assert_eq!(b.value(&s.main.sim), Some(300.0));
        assert_eq!(Tunable::Stiffness.value(&s.main.sim), Some(6e4));
        assert_eq!(Tunable::Alpha.value(&s.main.sim), Some(1.5));
        assert_eq!(s.main.sim.time_s(), 0.0, "a law switch starts again");
        // Back to the integral: the tuned gamma returns, not the scenario's 0.3.
        s.queue(Action::SetLaw(Law::Integral));
        s.queue(Action::SetLaw(Law::NoIntegral));
        s.queue(Action::SetLaw(Law::Integral));
        s.advance(0.0, Duration::ZERO);
        assert_eq!(Tunable::Gamma.value(&s.main.sim), Some(0.25));
        assert_eq!(b.value(&s.main.sim), Some(300.0));
        assert_eq!(s.model_builds, 1, "law switches build no model");
        assert!(Arc::ptr_eq(&model, &s.main.sim.model));
        // The control rate is the model's: changing it builds one, and keeps the tuned values.
        s.queue(Action::Set(Tunable::ControlRate, 2000.0));
        s.advance(0.0, Duration::ZERO);
        assert_eq!(s.model_builds, 2);
        assert_eq!(s.main.sim.model.controller.dt_secs, 1.0 / 2000.0);
        assert_eq!(b.value(&s.main.sim), Some(300.0));
    }

    /// `gui --set` takes the names of `run --set`: a run parameter becomes a tuned value, a
    /// model field rebuilds the scenario; the trace equals `Simulation::with_overrides`'.
    #[test]
    fn set_overrides_give_the_trace_of_run_set() {
        let mut s = session();
        let set = vec![
            ("controller.gamma".to_string(), 0.2),
            ("controller.gains.force.b".to_string(), 350.0),
            ("task.path.start_time_s".to_string(), 0.5),
        ];
        s.set_overrides(&set).unwrap();
        assert_eq!(s.overrides.get(&Tunable::Gamma), Some(&0.2));
        assert_eq!(s.base.scenario.task.path.start_time_s, 0.5);
        let mut run = Simulation::with_overrides(
            &crate::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap(),
            &set,
        )
        .unwrap();
        s.playing = true;
        while s.main.sim.time_s() < 0.8 {
            s.advance(0.1, Duration::from_secs(5));
        }
        while run.time_s() < s.main.sim.time_s() {
            run.step().unwrap();
        }
        assert_eq!(run.data.trace, s.main.sim.data.trace);
        assert!(s.set_overrides(&[("controller.gamma".into(), -1.0)]).is_err());
    }

    #[test]
    fn a_rejected_value_is_a_message_not_a_crash() {
        let mut s = session();
        s.queue(Action::Set(Tunable::Stiffness, -5.0));
        s.advance(0.0, Duration::ZERO);
        assert!(
            s.messages.last().unwrap().contains("environment.stiffness"),
            "{:?}",
            s.messages
        );
    }

    #[test]
    fn divergence_stops_with_when_and_why() {
        let mut s = session();
        // gamma far beyond its bound makes the force loop unstable.
        s.queue(Action::Set(Tunable::Gamma, 2.0));
        s.queue(Action::Set(Tunable::Gain(Axis::Force, Gain::B), 10.0));
        s.playing = true;
        for _ in 0..200 {
            s.advance(0.1, Duration::from_secs(5));
        }
        assert!(!s.playing);
        let e = s.main.error.as_deref().unwrap_or("");
        assert!(e.contains("t ="), "{e}");
    }
}
