//! `Scenario` (a scenario with parameters set by name), `run` and the trace it hands over.

use std::sync::atomic::Ordering;

use numpy::PyArray1;
use pyo3::prelude::*;
use sim_core::scenario::LoadedScenario;
use sim_core::sim::Simulation;
use sim_core::tuning::split_overrides;

use crate::{interrupted, interruptible, refused};

/// A scenario (a TOML file, a tuned TOML, or `builtin:NAME`) with parameters set by name.
#[pyclass(module = "forcelab._forcelab")]
#[derive(Clone)]
pub(crate) struct Scenario {
    pub(crate) loaded: LoadedScenario,
    pub(crate) overrides: Vec<(String, f64)>,
}

impl Scenario {
    /// The scenario with its model fields set, and its run parameters (what a plan or a
    /// tuning sets on every run).
    pub(crate) fn split(&self) -> PyResult<(LoadedScenario, Vec<(String, f64)>)> {
        let (live, model_level) = split_overrides(&self.overrides);
        let loaded = if model_level.is_empty() {
            self.loaded.clone()
        } else {
            sim_core::scenario::with_overrides(&self.loaded, &model_level).map_err(refused)?
        };
        Ok((loaded, live))
    }

    pub(crate) fn simulation(&self) -> PyResult<Simulation> {
        sim_core::tuning::run_with_overrides(&self.loaded, &self.overrides).map_err(refused)
    }
}

#[pymethods]
impl Scenario {
    /// Loads a scenario file (or a tuned TOML) or a shipped scenario by `builtin:NAME`.
    #[staticmethod]
    pub(crate) fn load(source: std::path::PathBuf) -> PyResult<Self> {
        let text = source.to_string_lossy();
        let loaded = if text.starts_with("builtin:") {
            sim_core::scenario::builtin::load_source(&text)
        } else {
            sim_core::scenario::load_file(&source)
        }
        .map_err(refused)?;
        Ok(Self {
            loaded,
            overrides: Vec::new(),
        })
    }

    /// The names of the shipped scenarios (`builtin:NAME`).
    #[staticmethod]
    fn builtins() -> Vec<&'static str> {
        sim_core::scenario::builtin::BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// Sets a parameter by its `--set` name (a tunable's name or alias, or a dotted scenario
    /// path); checked at once, so a wrong name or value is refused here, by name.
    fn set(&mut self, name: &str, value: f64) -> PyResult<()> {
        let mut overrides: Vec<(String, f64)> = self.overrides.iter().filter(|(n, _)| n != name).cloned().collect();
        overrides.push((name.to_string(), value));
        sim_core::tuning::build_run(&self.loaded, &overrides).map_err(refused)?;
        self.overrides = overrides;
        Ok(())
    }

    /// A copy with its own parameters.
    fn copy(&self) -> Self {
        self.clone()
    }

    /// The parameters set with `set`, in order.
    #[getter]
    fn overrides(&self) -> Vec<(String, f64)> {
        self.overrides.clone()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.loaded.scenario.name.clone()
    }

    /// Where it was loaded from (a path, or `builtin:NAME`).
    #[getter]
    fn source(&self) -> String {
        self.loaded.source_name.clone()
    }

    /// The scenario's own TOML text.
    #[getter]
    fn text(&self) -> String {
        self.loaded.text.clone()
    }

    /// Simulated time, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.loaded.scenario.duration_s
    }

    /// The moving joints' names, in the order of q (the URDF's, locked joints left out).
    #[getter]
    fn joint_names(&self) -> PyResult<Vec<String>> {
        let (model, _) = sim_core::tuning::build_run(&self.loaded, &self.overrides).map_err(refused)?;
        Ok(model
            .plant
            .model
            .joints
            .iter()
            .take(model.dof())
            .map(|j| j.name.clone())
            .collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, overrides={:?})",
            self.loaded.source_name, self.overrides
        )
    }
}

/// A run's record as the simulator keeps it (rows of fields); each column becomes a numpy
/// array when it is asked for, so that a run costs what the CLI's does and a script pays only
/// for the columns it reads.
#[pyclass(module = "forcelab._forcelab", frozen)]
pub(crate) struct NativeTrace {
    trace: sim_core::trace::Trace,
    names: Vec<String>,
    metrics_json: String,
    error: Option<String>,
    scenario: String,
}

impl NativeTrace {
    /// The run's trace and metrics: moved out of `sim` (a finished run) or copied (a plant
    /// that goes on).
    pub(crate) fn from_sim(sim: &mut Simulation, take: bool, error: Option<String>) -> PyResult<Self> {
        let metrics_json = serde_json::to_string(&sim.metrics()).map_err(refused)?;
        let trace = if take {
            std::mem::take(&mut sim.data.trace)
        } else {
            sim.data.trace.clone()
        };
        Ok(Self {
            names: trace.column_names(),
            metrics_json,
            trace,
            error,
            scenario: sim.model.loaded.scenario.name.clone(),
        })
    }
}

#[pymethods]
impl NativeTrace {
    /// The column names, in the CSV's order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// One column as a new float64 array.
    fn column<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let index = self.names.iter().position(|n| n == name).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no trace column {name:?}; the columns are: {}",
                self.names.join(", ")
            ))
        })?;
        Ok(PyArray1::from_vec(py, self.trace.column(index)))
    }

    /// Rows.
    fn __len__(&self) -> usize {
        self.trace.rows.len()
    }

    /// Moving joints.
    #[getter]
    fn dof(&self) -> usize {
        self.trace.dof
    }

    /// The run's metrics, as JSON text.
    #[getter]
    fn metrics_json(&self) -> String {
        self.metrics_json.clone()
    }

    /// Why the run stopped early (None when it ran to the end).
    #[getter]
    fn error(&self) -> Option<String> {
        self.error.clone()
    }

    /// The scenario's name.
    #[getter]
    fn scenario(&self) -> String {
        self.scenario.clone()
    }
}

/// Runs the scenario to its end (or to the first error, which the trace then carries).
#[pyfunction]
pub(crate) fn run(py: Python<'_>, scenario: &Scenario) -> PyResult<NativeTrace> {
    let mut sim = scenario.simulation()?;
    let (error, was_stopped) = interruptible(py, |stop| {
        while !sim.finished() {
            if stop.load(Ordering::Relaxed) {
                return (None, true);
            }
            if let Err(e) = sim.step() {
                return (Some(e.to_string()), false);
            }
        }
        (None, false)
    })?;
    if was_stopped {
        return Err(interrupted());
    }
    NativeTrace::from_sim(&mut sim, true, error)
}
