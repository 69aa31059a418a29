//! The saved tuning session (`forcelab gui --session FILE`, Open / Save session): the file as
//! plain data ([`SessionFile`]), how a [`Session`] becomes one and is rebuilt from one (by
//! replaying its log), and Save as scenario.

use std::path::Path;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};
use sim_core::tuning::Tunable;

use super::session::{Action, Law, Session};
use super::session_log::{Change, ReplayEvent, Replayed, SessionLog};

/// A law by its label, for the session file.
fn law_named(name: &str) -> anyhow::Result<Law> {
    Law::CHOICES.into_iter().find(|l| l.label() == name).with_context(|| {
        let names: Vec<&str> = Law::CHOICES.iter().map(|l| l.label()).collect();
        format!("unknown controller {name:?} (expected one of: {})", names.join(", "))
    })
}

/// A named value of the session file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedValue {
    /// The parameter's name (`Tunable::path`).
    pub name: String,
    /// Its value.
    pub value: f64,
}

/// A saved tuning session (`forcelab gui --session FILE`, or Open session in the window): the
/// scenario's own text (so it reopens as it was even if the file changed), the controller and
/// the comparison, the tuned values the runs started with, the replay log, how far the runs
/// had got, every change made, and the UI's layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionFile {
    /// The file format's version (1).
    pub format: u32,
    /// Where the scenario was loaded from (for messages and Save as scenario).
    pub scenario_source: String,
    /// The folder its relative paths (meshes, URDFs) are resolved against.
    pub scenario_dir: String,
    /// The scenario's TOML.
    pub scenario_text: String,
    /// The main run's controller (`Law::label`).
    pub law: String,
    /// The comparison run's controller, if any.
    pub compare: Option<String>,
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// The main run's control steps when saved.
    pub steps: u64,
    /// The tuned values at t = 0.
    pub start: Vec<NamedValue>,
    /// What happened since.
    pub events: Vec<ReplayEvent>,
    /// Every change of the session (the changes list).
    pub changes: Vec<Change>,
    /// The window's layout (the plots panel's state), as the UI wrote it.
    pub layout: toml::Table,
}

impl Session {
    /// The session as a file (the layout is the UI's to fill in).
    pub fn to_file(&self) -> SessionFile {
        SessionFile {
            format: 1,
            scenario_source: self.base.source_name.clone(),
            scenario_dir: self.base.base_dir.display().to_string(),
            scenario_text: self.base.text.clone(),
            law: self.law.label().to_string(),
            compare: self.compare.as_ref().map(|(l, _)| l.label().to_string()),
            speed: self.speed,
            steps: self.main.sim.control_steps_done(),
            start: self
                .log
                .start_overrides
                .iter()
                .map(|(t, v)| NamedValue {
                    name: t.path().to_string(),
                    value: *v,
                })
                .collect(),
            events: self.log.replay.clone(),
            changes: self.log.changes.clone(),
            layout: toml::Table::new(),
        }
    }

    /// Rebuilds a saved session: the scenario, the controller and comparison, the tuned values
    /// at t = 0, then the replay log step by step up to where the runs were (paused).
    pub fn from_file(file: &SessionFile) -> anyhow::Result<Self> {
        if file.format != 1 {
            bail!(
                "format = {}: this forcelab reads session files of format 1",
                file.format
            );
        }
        let loaded = sim_core::scenario::load_str(
            &file.scenario_text,
            &file.scenario_source,
            Path::new(&file.scenario_dir),
        )
        .context("scenario_text")?;
        let mut s = Session::new(loaded)?;
        let tunable = |name: &str| Tunable::from_name(name).with_context(|| format!("unknown parameter {name:?}"));
        let mut pending = vec![Action::SetLaw(law_named(&file.law).context("law")?)];
        if let Some(c) = &file.compare {
            pending.push(Action::Compare(Some(law_named(c).context("compare")?)));
        }
        for nv in &file.start {
            pending.push(Action::Set(tunable(&nv.name).context("start")?, nv.value));
        }
        for a in pending {
            s.apply_now(a)?;
        }
        // The values above are where the runs start, not changes of this session.
        s.log = SessionLog::starting_from(s.overrides.clone());
        s.speed = file.speed;
        let mut events = file.events.iter().peekable();
        loop {
            while let Some(e) = events.next_if(|e| e.step <= s.main.sim.control_steps_done()) {
                let action = match &e.replayed {
                    Replayed::Set { name, value } => Action::Set(tunable(name).context("events")?, *value),
                    Replayed::Branch => Action::Branch,
                    Replayed::ClearBranch => Action::ClearBranch,
                };
                s.apply_now(action)
                    .with_context(|| format!("events: the action at step {}", e.step))?;
            }
            if s.main.sim.control_steps_done() >= file.steps || s.main.done() {
                break;
            }
            s.step_all();
        }
        s.log.changes.clone_from(&file.changes);
        Ok(s)
    }
}

/// The session file at `path`, read and checked.
pub fn read_session_file(path: &Path) -> anyhow::Result<SessionFile> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("{}: not a ForceLab session file", path.display()))
}

/// Writes `file` to `path` (whole, atomically).
pub fn write_session_file(path: &Path, file: &SessionFile) -> anyhow::Result<()> {
    let text = toml::to_string(file).with_context(|| format!("cannot write {}", path.display()))?;
    let head = "# A ForceLab tuning session: open it with `forcelab gui --session FILE` or Open session.\n";
    crate::export::write_atomic(path, format!("{head}{text}").as_bytes())
}

/// The scenario with the session's tuned values written into it, and a comment block at the
/// top saying what changed against the original (Save as scenario).
pub fn tuned_scenario_text(s: &Session) -> anyhow::Result<String> {
    let original = Session::new(s.base.clone())?;
    let mut named = Vec::new();
    let mut lines = Vec::new();
    for (t, v) in &s.overrides {
        let before = t.value(&original.main.sim);
        if before == Some(*v) {
            continue;
        }
        named.push((t.path().to_string(), *v));
        lines.push(match before {
            Some(b) => format!("#   {}: {b} -> {v}", t.path()),
            None => format!("#   {}: (not set) -> {v}", t.path()),
        });
    }
    let tuned = sim_core::scenario::with_overrides(&s.base, &named)
        .with_context(|| format!("cannot write the tuned values into {}", s.base.source_name))?;
    let head = if lines.is_empty() {
        format!("# Saved from the ForceLab GUI: {} unchanged.\n", s.base.source_name)
    } else {
        format!(
            "# Saved from the ForceLab GUI: {} with {} tuned value(s):\n{}\n",
            s.base.source_name,
            lines.len(),
            lines.join("\n")
        )
    };
    Ok(format!("{head}{}", tuned.text))
}
