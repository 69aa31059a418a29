//! A log of the user's robot beside the runs (the file field's "open" with a `.csv`, `.mcap` or `.rrd`
//! log, or the log dropped on the window): its measured force, tool position, joint torques
//! and angles in the plots in their own colour, and the measured arm as a ghost in the 3-D
//! view. The log's clock is moved onto the run's: by the contact onsets once the run has touched
//! (`sim_core::compare`, as `forcelab compare` aligns), else so that the log starts at t = 0;
//! the lag can also be set by hand in the Compare panel.

use std::path::Path;
use std::sync::Arc;

use sim_core::compare::{CompareOptions, log_trace};
use sim_core::dynamics::{DynamicsWorkspace, forward_kinematics};
use sim_core::measured::{LogOptions, MeasuredLog};
use sim_core::sim::SimModel;
use sim_core::spatial::Iso;
use sim_core::trace::Trace;

/// A log drawn beside the runs.
pub struct MeasuredOverlay {
    /// The file.
    pub source: String,
    /// The log as read.
    pub log: MeasuredLog,
    /// The log as a trace of the scenario, its times on the run's clock (the log's minus
    /// [`Self::lag_s`]).
    pub trace: Trace,
    /// The log's time minus this is the run's, s.
    pub lag_s: f64,
    /// Changes whenever the trace's times do (the plots' caches are keyed on it).
    pub revision: u64,
    /// The model the trace was made through (its arm and surface).
    model: Arc<SimModel>,
    /// The ghost's kinematics scratch pad, kept so that a frame allocates none.
    workspace: std::sync::Mutex<DynamicsWorkspace>,
}

impl MeasuredOverlay {
    /// Reads the log at `path` for `model`'s arm, as `options` say; it starts at the run's
    /// t = 0.
    pub fn open(path: &Path, model: Arc<SimModel>, options: &LogOptions) -> Result<Self, String> {
        let joints: Vec<String> = model.plant.model.joints.iter().map(|j| j.name.clone()).collect();
        let log = crate::record::as_log::read_log(path, &joints, options).map_err(|e| e.to_string())?;
        let trace = log_trace(&model, &log, &CompareOptions::default()).map_err(|e| format!("{}: {e}", log.source))?;
        let mut overlay = Self {
            source: log.source.clone(),
            lag_s: 0.0,
            revision: 0,
            log,
            trace,
            workspace: std::sync::Mutex::new(DynamicsWorkspace::new(&model.plant.model)),
            model,
        };
        overlay.set_lag(overlay.log.time_s[0]);
        Ok(overlay)
    }

    /// Whether it was made through `model` (a new scenario or control rate needs it made again).
    pub fn is_for(&self, model: &Arc<SimModel>) -> bool {
        Arc::ptr_eq(&self.model, model)
    }

    /// The same log made again through `model`.
    pub fn remade_for(&self, model: Arc<SimModel>) -> Result<Self, String> {
        let trace =
            log_trace(&model, &self.log, &CompareOptions::default()).map_err(|e| format!("{}: {e}", self.source))?;
        let mut overlay = Self {
            source: self.source.clone(),
            log: self.log.clone(),
            trace,
            lag_s: 0.0,
            revision: self.revision + 1,
            workspace: std::sync::Mutex::new(DynamicsWorkspace::new(&model.plant.model)),
            model,
        };
        overlay.set_lag(self.lag_s);
        Ok(overlay)
    }

    /// Moves the log's clock: the log's time minus `lag_s` is the run's.
    pub fn set_lag(&mut self, lag_s: f64) {
        self.lag_s = lag_s;
        for (row, t) in self.trace.rows.iter_mut().zip(&self.log.time_s) {
            row.time_s = t - lag_s;
        }
        self.revision += 1;
    }

    /// Aligns the log with `run` by the contact onsets and the force's cross-correlation
    /// (`forcelab compare`'s alignment); the lag found, or why there is none.
    pub fn align_with(&mut self, run: &Trace) -> Result<f64, String> {
        let options = CompareOptions::default();
        if !run.rows.iter().any(|r| r.force_n > options.contact_force_n) {
            return Err("the run has not touched the surface yet: play it past its contact first".into());
        }
        let comparison = sim_core::compare::compare(&self.model, &self.log, run, &options)?;
        if comparison.onset_log_s.is_none() {
            return Err(format!("{}: the log never presses on the surface", self.source));
        }
        self.set_lag(comparison.lag_s);
        Ok(comparison.lag_s)
    }

    /// The measured arm at the run's time `time_s` (the log's sample at or before it): each
    /// body's pose, None outside the log.
    pub fn world_from_body_at(&self, time_s: f64) -> Option<Vec<Iso>> {
        let rows = &self.trace.rows;
        if rows.is_empty() || time_s < rows[0].time_s || time_s > rows[rows.len() - 1].time_s {
            return None;
        }
        let k = rows.partition_point(|r| r.time_s <= time_s).saturating_sub(1);
        let arm = &self.model.plant.model;
        // A poisoned lock only means another frame panicked mid-update; the pad is rewritten whole.
        let mut ws = self.workspace.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        forward_kinematics(arm, &mut ws, self.trace.joints(k).q_rad);
        Some(ws.world_from_body.clone())
    }
}

/// Whether `path` names a log (a `.csv`, `.mcap` or ForceLab `.rrd` file) rather than a
/// scenario or a URDF.
pub fn is_log(path: &str) -> bool {
    Path::new(path)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| ["csv", "mcap", "rrd"].iter().any(|x| e.eq_ignore_ascii_case(x)))
}
