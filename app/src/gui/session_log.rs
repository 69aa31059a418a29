//! What a tuning session did, kept so that it can be undone, listed, saved and reopened: every
//! parameter change with the simulated time it took effect (the changes list and the plots'
//! markers), the undo and redo stacks, and the replay log of the current runs (the values they
//! started with and each change, branch and clear at its control step). Runs are deterministic
//! and actions apply at step boundaries, so replaying the log rebuilds the runs bit for bit:
//! that is how a saved session reopens to the same state.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sim_core::tuning::Tunable;

/// How a change came about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChangeKind {
    /// A slider, a typed value, a tuning result.
    Set,
    /// Undone (Ctrl+Z).
    Undo,
    /// Redone (Ctrl+Shift+Z, Ctrl+Y).
    Redo,
}

/// One parameter change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Change {
    /// The runs it happened in ([`Session::generation`]): markers show on these runs only.
    pub generation: u64,
    /// Simulated time it took effect, s.
    pub time_s: f64,
    /// The parameter's name (`Tunable::path`).
    pub name: String,
    /// The value before (None: the parameter did not apply before).
    pub from: Option<f64>,
    /// The value after.
    pub to: f64,
    /// What made it.
    pub kind: ChangeKind,
}

/// An action of the replay log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "kebab-case")]
pub enum Replayed {
    /// `Action::Set` by the parameter's name.
    Set {
        /// The parameter's name (`Tunable::path`).
        name: String,
        /// Its new value.
        value: f64,
    },
    /// `Action::Branch`.
    Branch,
    /// `Action::ClearBranch`.
    ClearBranch,
}

/// A replayed action at the control step (of the main run) where it was applied.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplayEvent {
    /// The main run's control steps done when it was applied.
    pub step: u64,
    /// What was applied.
    #[serde(flatten)]
    pub replayed: Replayed,
}

/// The log of a session.
#[derive(Clone, Debug, Default)]
pub struct SessionLog {
    /// Every change, oldest first (across resets and loads).
    pub changes: Vec<Change>,
    /// (parameter, value before, value after) of changes that can be undone, newest last.
    undo: Vec<(Tunable, f64, f64)>,
    /// Undone changes that can be redone, newest last.
    redo: Vec<(Tunable, f64, f64)>,
    /// The tuned values the current runs started with at t = 0.
    pub start_overrides: BTreeMap<Tunable, f64>,
    /// What happened to the current runs since t = 0.
    pub replay: Vec<ReplayEvent>,
}

impl SessionLog {
    /// A log of runs that start from `start_overrides`, with nothing done yet.
    pub fn starting_from(start_overrides: BTreeMap<Tunable, f64>) -> Self {
        Self {
            start_overrides,
            ..Self::default()
        }
    }

    /// Whether there is something to undo / redo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// See [`Self::can_undo`].
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The change to undo (parameter, value to restore).
    pub(super) fn take_undo(&mut self) -> Option<(Tunable, f64, f64)> {
        let u = self.undo.pop()?;
        self.redo.push(u);
        Some(u)
    }

    /// The change to redo (parameter, value to set again).
    pub(super) fn take_redo(&mut self) -> Option<(Tunable, f64, f64)> {
        let r = self.redo.pop()?;
        self.undo.push(r);
        Some(r)
    }

    /// Records an applied change (`kind` Set clears the redo stack, as editors do).
    pub(super) fn record(&mut self, s: Recorded) {
        if s.kind == ChangeKind::Set {
            if let Some(from) = s.from
                && from != s.to
            {
                self.undo.push((s.tunable, from, s.to));
            }
            self.redo.clear();
        }
        self.changes.push(Change {
            generation: s.generation,
            time_s: s.time_s,
            name: s.tunable.path().to_string(),
            from: s.from,
            to: s.to,
            kind: s.kind,
        });
        if self.changes.len() > 10_000 {
            self.changes.remove(0);
        }
    }
}

/// What [`SessionLog::record`] records.
pub(super) struct Recorded {
    pub generation: u64,
    pub time_s: f64,
    pub tunable: Tunable,
    pub from: Option<f64>,
    pub to: f64,
    pub kind: ChangeKind,
}
