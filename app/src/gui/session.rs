//! The GUI's simulation session, free of any UI type: the scenario and its tuned parameters,
//! the main run, an optional comparison run (a second controller in lockstep) and an optional
//! branch (the main run's state copied at a moment, carrying on with the gains it had), their
//! visual histories, and the queue of pending actions that the simulation applies at a control
//! step boundary (as MuJoCo `simulate` does). It advances within a per-frame wall-time budget,
//! so the window never waits for the physics.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::Context;
use sim_core::scenario::{LoadedScenario, with_overrides};
use sim_core::scene::SceneFrame;
use sim_core::sim::Simulation;
use sim_core::tuning::{Applied, Tunable};

/// Visual history rate (poses kept for the scrubber and the tip path), Hz.
pub const HISTORY_RATE_HZ: f64 = 60.0;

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
        if self.sim.state.time_s + 1e-9 >= self.next_history_s {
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
    /// The proposed law with the per-sample integral (the scenario's gamma, else the paper's 0.3).
    Integral,
    /// The conventional impedance controller (fixed K, no integral): the paper's baseline.
    Conventional,
    /// The proposed law without the integral (gamma = 0), as in Fig. 2.
    NoIntegral,
}

impl Law {
    /// What a comparison run can be.
    pub const ALL: [Law; 2] = [Law::Conventional, Law::NoIntegral];
    /// The controller selector's choices.
    pub const CHOICES: [Law; 3] = [Law::Integral, Law::NoIntegral, Law::Conventional];

    /// The law a simulation runs.
    pub fn of(sim: &Simulation) -> Self {
        match sim.controller.config().law {
            sim_core::control::ForceLaw::Conventional => Law::Conventional,
            sim_core::control::ForceLaw::Proposed { gamma } if gamma > 0.0 => Law::Integral,
            sim_core::control::ForceLaw::Proposed { .. } => Law::NoIntegral,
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
}

/// An action queued by the UI; applied at the next step boundary.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Set a parameter.
    Set(Tunable, f64),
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
    /// The tuned parameters (applied on top of `base` at a reset).
    pub overrides: BTreeMap<Tunable, f64>,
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
    pending: Vec<Action>,
}

fn build(loaded: &LoadedScenario, overrides: &BTreeMap<Tunable, f64>) -> anyhow::Result<Simulation> {
    let list: Vec<(String, f64)> = overrides.iter().map(|(t, v)| (t.path().to_string(), *v)).collect();
    let tuned = with_overrides(loaded, &list)?;
    Simulation::new(tuned).with_context(|| format!("building {}", loaded.source_name))
}

/// The scenario text with the controller's force law replaced (the controller selector and the
/// comparison run).
pub fn with_law(loaded: &LoadedScenario, compare: Law) -> anyhow::Result<LoadedScenario> {
    let mut table: toml::Table = loaded
        .text
        .parse()
        .with_context(|| format!("parsing {}", loaded.source_name))?;
    let controller = table
        .get_mut("controller")
        .and_then(toml::Value::as_table_mut)
        .with_context(|| format!("{}: no [controller] table", loaded.source_name))?;
    let scenario_gamma = match &loaded.scenario.controller.law {
        sim_core::control::ForceLaw::Proposed { gamma } if *gamma > 0.0 => *gamma,
        _ => 0.3,
    };
    let mut law = toml::Table::new();
    match compare {
        Law::Integral => {
            law.insert("kind".into(), "proposed".into());
            law.insert("gamma".into(), scenario_gamma.into());
        }
        Law::Conventional => {
            law.insert("kind".into(), "conventional".into());
        }
        Law::NoIntegral => {
            law.insert("kind".into(), "proposed".into());
            law.insert("gamma".into(), 0.0.into());
        }
    }
    controller.insert("law".into(), toml::Value::Table(law));
    let text = toml::to_string(&table).context("writing the comparison scenario")?;
    let name = format!("{} ({})", loaded.source_name, compare.label());
    Ok(sim_core::scenario::load_str(&text, &name, std::path::Path::new("."))?)
}

impl Session {
    /// A paused session at t = 0.
    pub fn new(base: LoadedScenario) -> anyhow::Result<Self> {
        let main = Run::new(build(&base, &BTreeMap::new())?);
        Ok(Self {
            base,
            overrides: BTreeMap::new(),
            main,
            compare: None,
            branch: None,
            branch_time_s: 0.0,
            playing: false,
            speed: 1.0,
            achieved_speed: 0.0,
            messages: Vec::new(),
            generation: 0,
            pending: Vec::new(),
        })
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

    /// Rebuilds every run at t = 0: the main one from `base` with `overrides`, and the
    /// comparison (with `compare`) with the same overrides except the law's own. The branch is
    /// dropped. Nothing changes when a build fails.
    fn rebuild(
        &mut self,
        base: LoadedScenario,
        overrides: BTreeMap<Tunable, f64>,
        compare: Option<Law>,
    ) -> anyhow::Result<()> {
        let main = Run::new(build(&base, &overrides)?);
        let compare = match compare {
            Some(kind) => {
                let mut shared = overrides.clone();
                shared.remove(&Tunable::Gamma);
                Some((kind, Run::new(build(&with_law(&base, kind)?, &shared)?)))
            }
            None => None,
        };
        self.base = base;
        self.overrides = overrides;
        self.main = main;
        self.compare = compare;
        self.branch = None;
        self.generation += 1;
        Ok(())
    }

    /// Starts again from t = 0 with the current scenario, parameters and comparison.
    fn reset(&mut self) -> anyhow::Result<()> {
        let compare = self.compare.as_ref().map(|(k, _)| *k);
        self.rebuild(self.base.clone(), self.overrides.clone(), compare)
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
                let applied = t.apply(&mut self.main.sim, v)?;
                self.overrides.insert(t, v);
                if let Some((_, run)) = self.compare.as_mut()
                    && t.applies_to(&run.sim)
                    && t != Tunable::Gamma
                {
                    t.apply(&mut run.sim, v)?;
                }
                if applied == Applied::NeedsRestart {
                    self.note(format!("{} changed: restarted from t = 0", t.path()));
                    self.reset()?;
                }
            }
            Action::Reset => self.reset()?,
            Action::Step => {
                self.step_all();
            }
            Action::Load(loaded) => {
                let compare = self.compare.as_ref().map(|(k, _)| *k);
                self.rebuild(*loaded, BTreeMap::new(), compare)?;
            }
            Action::Compare(kind) => self.rebuild(self.base.clone(), self.overrides.clone(), kind)?,
            Action::Branch => {
                self.branch_time_s = self.main.sim.state.time_s;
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
        let t0 = self.main.sim.state.time_s;
        let target = t0 + wall_dt_s.clamp(0.0, 0.1) * self.speed.clamp(0.1, 10.0);
        let half_step = 0.5 * self.main.sim.controller.dt_secs();
        while self.main.sim.state.time_s + half_step < target && !self.main.done() {
            self.step_all();
            // Check the clock every few steps: a step takes microseconds.
            if self.main.sim.control_steps_done().is_multiple_of(16) && start.elapsed() >= budget {
                break;
            }
        }
        self.achieved_speed = (self.main.sim.state.time_s - t0) / wall_dt_s.max(1e-6);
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
            (s.main.sim.state.time_s - 0.1).abs() < 1.5e-3,
            "{}",
            s.main.sim.state.time_s
        );
        assert!(s.main.history.len() >= 6);
        s.queue(Action::Set(Tunable::Gamma, 0.1));
        s.queue(Action::Reset);
        s.advance(0.0, Duration::from_millis(1));
        assert_eq!(s.main.sim.state.time_s, 0.0);
        assert_eq!(
            Tunable::Gamma.value(&s.main.sim),
            Some(0.1),
            "a reset keeps the tuned gamma"
        );
        // A tiny budget still makes progress but stops early.
        s.advance(0.1, Duration::ZERO);
        assert!(s.main.sim.state.time_s > 0.0 && s.main.sim.state.time_s < 0.1);
    }

    #[test]
    fn compare_runs_in_lockstep_and_branch_keeps_the_old_gains() {
        let mut s = session();
        s.queue(Action::Compare(Some(Law::Conventional)));
        s.playing = true;
        s.advance(0.1, Duration::from_secs(5));
        let (_, cmp) = s.compare.as_ref().unwrap();
        assert_eq!(cmp.sim.state.time_s, s.main.sim.state.time_s);
        assert!(matches!(
            cmp.sim.controller.config().law,
            sim_core::control::ForceLaw::Conventional
        ));
        s.queue(Action::Branch);
        s.queue(Action::Set(Tunable::Gamma, 0.0));
        s.advance(0.1, Duration::from_secs(5));
        let branch = s.branch.as_ref().unwrap();
        assert_eq!(Tunable::Gamma.value(&branch.sim), Some(0.3));
        assert_eq!(Tunable::Gamma.value(&s.main.sim), Some(0.0));
        assert_eq!(branch.sim.state.time_s, s.main.sim.state.time_s);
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
