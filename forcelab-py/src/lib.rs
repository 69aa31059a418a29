//! # forcelab-py
//!
//! The native half of the Python package `forcelab` (the other half, `python/forcelab/`, is
//! plain Python over it; docs/python.md): ForceLab's scenarios, runs, sweeps, tuning and
//! stability analysis, the real-time controller a Python loop steps, and the simulator's plant
//! for a loop that puts that controller around it. Every call goes to the same sim-core and
//! forcelab-control code the CLI runs; nothing is computed here.
//!
//! Long calls (a run, a sweep, a tuning, the stability analysis) release the GIL and run on a
//! worker thread while the calling thread waits for it and checks Python's signals every
//! 20 ms: Ctrl-C stops the work at the next step (or sweep point, or tuning iteration) and
//! raises `KeyboardInterrupt`. `Controller.step` reads numpy arrays in place (no copy) and
//! writes the torques into a new array, or into `out`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sim_core::control::{FaultAction, RtController, RtOptions, RtStatus};
use sim_core::scenario::LoadedScenario;
use sim_core::sim::Simulation;
use sim_core::sweep::{METRICS, SweepAxis, SweepPlan, grid_size, run_point};
use sim_core::tuning::split_overrides;

create_exception!(
    _forcelab,
    ForceLabError,
    PyException,
    "A scenario, a parameter or a file that ForceLab refuses; the message names the file, the field and what was expected."
);
create_exception!(
    _forcelab,
    SimulationError,
    ForceLabError,
    "A run that stopped: the message says when, where and why (divergence, runaway force, a singular pose)."
);

fn refused(e: impl std::fmt::Display) -> PyErr {
    ForceLabError::new_err(e.to_string())
}

/// Runs `work` on a worker thread with the GIL released; the calling thread waits and checks
/// Python's signals every 20 ms. On a signal (Ctrl-C) `stop` is raised for the work to see, and
/// the signal's exception is returned once the work has stopped.
fn interruptible<T: Send>(py: Python<'_>, work: impl FnOnce(&AtomicBool) -> T + Send) -> PyResult<T> {
    let stop = AtomicBool::new(false);
    let (result, signal) = py.detach(|| {
        std::thread::scope(|scope| {
            let (done_tx, done_rx) = mpsc::channel::<()>();
            let stop = &stop;
            let worker = scope.spawn(move || {
                let out = work(stop);
                // The receiver lives until the join below: a failed send cannot happen.
                let _ = done_tx.send(());
                out
            });
            let mut signal = None;
            while let Err(mpsc::RecvTimeoutError::Timeout) = done_rx.recv_timeout(Duration::from_millis(20)) {
                if signal.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    stop.store(true, Ordering::SeqCst);
                    signal = Some(e);
                }
            }
            (worker.join(), signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    result.map_err(|_| PyRuntimeError::new_err("a ForceLab worker thread panicked (a bug: please report it)"))
}

fn interrupted() -> PyErr {
    PyKeyboardInterrupt::new_err("stopped by a signal")
}

/// A scenario (a TOML file, a tuned TOML, or `builtin:NAME`) with parameters set by name.
#[pyclass(module = "forcelab._forcelab")]
#[derive(Clone)]
struct Scenario {
    loaded: LoadedScenario,
    overrides: Vec<(String, f64)>,
}

impl Scenario {
    /// The scenario with its model fields set, and its run parameters (what a plan or a
    /// tuning sets on every run).
    fn split(&self) -> PyResult<(LoadedScenario, Vec<(String, f64)>)> {
        let (live, model_level) = split_overrides(&self.overrides);
        let loaded = if model_level.is_empty() {
            self.loaded.clone()
        } else {
            sim_core::scenario::with_overrides(&self.loaded, &model_level).map_err(refused)?
        };
        Ok((loaded, live))
    }

    fn simulation(&self) -> PyResult<Simulation> {
        sim_core::tuning::run_with_overrides(&self.loaded, &self.overrides).map_err(refused)
    }
}

#[pymethods]
impl Scenario {
    /// Loads a scenario file (or a tuned TOML) or a shipped scenario by `builtin:NAME`.
    #[staticmethod]
    fn load(source: std::path::PathBuf) -> PyResult<Self> {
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
struct NativeTrace {
    trace: sim_core::trace::Trace,
    names: Vec<String>,
    metrics_json: String,
    error: Option<String>,
    scenario: String,
}

impl NativeTrace {
    /// The run's trace and metrics: moved out of `sim` (a finished run) or copied (a plant
    /// that goes on).
    fn from_sim(sim: &mut Simulation, take: bool, error: Option<String>) -> PyResult<Self> {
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
fn run(py: Python<'_>, scenario: &Scenario) -> PyResult<NativeTrace> {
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

/// Runs every point of the grid (`axes`: name -> values), in parallel over `jobs` threads
/// (all cores by default); returns the rows by column.
#[pyfunction]
#[pyo3(signature = (scenario, axes, jobs=None))]
fn sweep<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    axes: Vec<(String, Vec<f64>)>,
    jobs: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    use rayon::prelude::*;
    let axes: Vec<SweepAxis> = axes
        .into_iter()
        .map(|(name, values)| SweepAxis { name, values })
        .collect();
    if axes.is_empty() || axes.iter().any(|a| a.values.is_empty()) {
        return Err(PyValueError::new_err(
            "sweep: give at least one axis, each with at least one value",
        ));
    }
    let (base, fixed) = scenario.split()?;
    let plan = SweepPlan::new(&base, &fixed, &axes).map_err(refused)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(refused)?;
    let total = grid_size(&axes);
    let rows = interruptible(py, |stop| {
        pool.install(|| {
            (0..total)
                .into_par_iter()
                .map(|k| (!stop.load(Ordering::Relaxed)).then(|| run_point(&plan, &axes, k)))
                .collect::<Option<Vec<_>>>()
        })
    })?
    .ok_or_else(interrupted)?;
    let out = PyDict::new(py);
    out.set_item(
        "index",
        PyArray1::from_vec(py, rows.iter().map(|r| r.index as u64).collect()),
    )?;
    for (k, axis) in axes.iter().enumerate() {
        out.set_item(
            &axis.name,
            PyArray1::from_vec(py, rows.iter().map(|r| r.params[k]).collect()),
        )?;
    }
    out.set_item("status", PyList::new(py, rows.iter().map(|r| r.status))?)?;
    for (k, metric) in METRICS.iter().enumerate() {
        let values: Vec<f64> = rows.iter().map(|r| r.metrics[k].unwrap_or(f64::NAN)).collect();
        out.set_item(*metric, PyArray1::from_vec(py, values))?;
    }
    out.set_item("message", PyList::new(py, rows.iter().map(|r| r.message.as_str()))?)?;
    Ok(out)
}

/// The stability analysis (`forcelab stability --json`), as JSON text.
#[pyfunction]
fn stability(py: Python<'_>, scenario: &Scenario) -> PyResult<String> {
    let (model, params) = sim_core::tuning::build_run(&scenario.loaded, &scenario.overrides).map_err(refused)?;
    let summary = interruptible(py, |_| sim_core::sim::stability_summary(&model, &params))?;
    serde_json::to_string(&summary).map_err(refused)
}

/// The tuner (`forcelab tune`): `vary` as NAME=LOW:HIGH[:log] texts, the rest as the CLI's
/// options. Returns the search as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, vary, objective, require, margin, stiffness_range, robust, robust_samples, aggregate, method, max_points, particles, seed, jobs))]
fn tune(
    py: Python<'_>,
    scenario: &Scenario,
    vary: Vec<String>,
    objective: &str,
    require: Vec<String>,
    margin: Option<f64>,
    stiffness_range: Option<(f64, f64)>,
    robust: Vec<(String, f64, f64)>,
    robust_samples: usize,
    aggregate: &str,
    method: &str,
    max_points: usize,
    particles: usize,
    seed: u64,
    jobs: Option<usize>,
) -> PyResult<String> {
    use forcelab_tune::{Aggregate, Objective, Problem, Requirement, TuneSpec, Vary, search};
    let (base, fixed) = scenario.split()?;
    let spec = TuneSpec {
        vary: vary
            .iter()
            .map(|v| Vary::parse(v))
            .collect::<anyhow::Result<_>>()
            .map_err(refused)?,
        objective: Objective::parse(objective).map_err(refused)?,
        require: require
            .iter()
            .map(|r| Requirement::parse(r))
            .collect::<anyhow::Result<_>>()
            .map_err(refused)?,
        margin,
        stiffness_range,
        robust,
        robust_samples: robust_samples.max(1),
        aggregate: Aggregate::parse(aggregate).map_err(refused)?,
        fixed,
    };
    let method = search::Method::parse(method).map_err(refused)?;
    if max_points < 2 {
        return Err(PyValueError::new_err(format!("max_points {max_points}: at least 2")));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(refused)?;
    let budget = search::Budget {
        max_points,
        particles,
        seed,
    };
    let (report, stopped) = interruptible(py, |stop| {
        pool.install(|| -> anyhow::Result<(serde_json::Value, bool)> {
            let problem = Problem::new(&base, spec)?;
            let own = problem.own_values(&base)?;
            let own_eval = problem.evaluate(&own);
            let outcome = search::run(&problem, method, budget, stop, |_, _| {})?;
            let evaluation = |e: &forcelab_tune::Evaluation| {
                let values: serde_json::Map<String, serde_json::Value> = problem
                    .spec
                    .vary
                    .iter()
                    .zip(&e.values)
                    .map(|(v, x)| (v.name.clone(), (*x).into()))
                    .collect();
                serde_json::json!({
                    "values": values,
                    "objective": e.objective,
                    "acceptable": e.acceptable(),
                    "within_margin": e.within_margin,
                    "feasible": e.feasible,
                    "note": e.note,
                })
            };
            let best = outcome.best.map(|i| evaluation(&outcome.records[i].2));
            let records: Vec<serde_json::Value> = outcome
                .records
                .iter()
                .map(|(it, k, e)| {
                    let mut v = evaluation(e);
                    v["iteration"] = (*it).into();
                    v["index"] = (*k).into();
                    v
                })
                .collect();
            Ok((
                serde_json::json!({
                    "best": best,
                    "own": evaluation(&own_eval),
                    "points": outcome.records.len(),
                    "runs": outcome.records.len() * problem.runs_per_point(),
                    "iterations": outcome.iterations,
                    "records": records,
                }),
                outcome.stopped,
            ))
        })
    })?
    .map_err(|e| refused(format!("{e:#}")))?;
    if stopped {
        return Err(interrupted());
    }
    Ok(report.to_string())
}

/// Floats from a numpy array (read in place) or any sequence of numbers.
#[derive(FromPyObject)]
enum Floats<'py> {
    Array(PyReadonlyArray1<'py, f64>),
    List(Vec<f64>),
}

impl Floats<'_> {
    fn with<R>(&self, f: impl FnOnce(&[f64]) -> R) -> PyResult<R> {
        match self {
            Floats::Array(a) => match a.as_slice() {
                Ok(s) => Ok(f(s)),
                // A strided view: one copy.
                Err(_) => Ok(f(&a.as_array().to_vec())),
            },
            Floats::List(v) => Ok(f(v)),
        }
    }
}

/// The scenario's controller for a robot's (or a simulator's) control loop: forcelab-control's
/// `RtController`, the code the simulator's runs come from.
#[pyclass(module = "forcelab._forcelab")]
struct Controller {
    rt: RtController,
}

#[pymethods]
impl Controller {
    /// From a Scenario, or a scenario / tuned TOML path (or `builtin:NAME`), optionally with
    /// the robot's own URDF; `on_fault` is "hold" (the last torque) or "zero".
    #[new]
    #[pyo3(signature = (source, urdf=None, on_fault="hold", period_tolerance=0.5))]
    fn new(
        source: &Bound<'_, PyAny>,
        urdf: Option<std::path::PathBuf>,
        on_fault: &str,
        period_tolerance: f64,
    ) -> PyResult<Self> {
        let on_fault = match on_fault {
            "hold" => FaultAction::HoldLast,
            "zero" => FaultAction::ZeroTorque,
            other => {
                return Err(PyValueError::new_err(format!(
                    "on_fault {other:?}: expected \"hold\" (the last torque) or \"zero\""
                )));
            }
        };
        if !(period_tolerance.is_finite() && period_tolerance > 0.0 && period_tolerance < 1.0) {
            return Err(PyValueError::new_err(format!(
                "period_tolerance {period_tolerance}: expected a fraction of the period in (0, 1)"
            )));
        }
        let options = RtOptions {
            on_fault,
            period_tolerance,
        };
        let mut scenario = match source.cast::<Scenario>() {
            Ok(s) => s.borrow().clone(),
            Err(_) => Scenario::load(source.extract()?)?,
        };
        if let Some(urdf) = urdf {
            let absolute = std::env::current_dir().map(|d| d.join(&urdf)).unwrap_or(urdf);
            scenario.loaded.scenario.robot.urdf = absolute.display().to_string();
        }
        let rt = sim_core::deploy::rt_controller(&scenario.loaded, &scenario.overrides, options).map_err(refused)?;
        Ok(Self { rt })
    }

    /// One control step at time `t` (s) from the measured joint angles `q` (rad, m for a
    /// prismatic joint), rates `qd` (rad/s; None: the controller differentiates q) and the
    /// sensor's wrench (force, or force then moment, on the tool, N and N m). Returns the joint
    /// torques (N m); on a fault the safe output, with `status` saying why. With `out` (a
    /// float64 array of the joint count) the torques are written there and it is returned.
    #[pyo3(signature = (t, q, qd, wrench, out=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: Floats<'py>,
        qd: Option<Floats<'py>>,
        wrench: Floats<'py>,
        out: Option<Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let rt = &mut self.rt;
        q.with(|q| {
            wrench.with(|w| match &qd {
                Some(qd) => qd.with(|qd| rt.step(t, q, qd, w)),
                None => Ok(rt.step(t, q, &[], w)),
            })
        })???;
        match out {
            Some(out) => {
                {
                    let mut view: PyReadwriteArray1<'py, f64> = out.try_readwrite()?;
                    let slice = view
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("out: expected a contiguous float64 array"))?;
                    let tau = self.rt.torques();
                    if slice.len() != tau.len() {
                        return Err(PyValueError::new_err(format!(
                            "out: expected {} elements (the joint count), got {}",
                            tau.len(),
                            slice.len()
                        )));
                    }
                    slice.copy_from_slice(tau);
                }
                Ok(out)
            }
            None => Ok(PyArray1::from_slice(py, self.rt.torques())),
        }
    }

    /// Back to rest at the start pose (or at the measured pose `q`), before a new run.
    #[pyo3(signature = (q=None))]
    fn reset(&mut self, q: Option<Floats<'_>>) -> PyResult<()> {
        match q {
            None => {
                self.rt.reset();
                Ok(())
            }
            Some(q) => match q.with(|q| self.rt.reset_at(q))? {
                RtStatus::Ok => Ok(()),
                s => Err(PyValueError::new_err(format!("reset: {}", s.message()))),
            },
        }
    }

    /// Sets the desired force, N (> 0), from the next step on.
    fn set_force_desired(&mut self, force_n: f64) -> PyResult<()> {
        match self.rt.set_force_desired(force_n) {
            RtStatus::Ok => Ok(()),
            s => Err(PyValueError::new_err(format!(
                "set_force_desired({force_n}): {}",
                s.message()
            ))),
        }
    }

    /// The last step's status: "ok", "wrong_length", "not_finite", "rate_off", "singular" or
    /// "diverged".
    #[getter]
    fn status(&self) -> &'static str {
        self.rt.status().name()
    }

    /// What the last status means.
    #[getter]
    fn status_message(&self) -> &'static str {
        self.rt.status().message()
    }

    /// Steps that gave the safe output since the controller was made.
    #[getter]
    fn faults(&self) -> u64 {
        self.rt.faults()
    }

    /// Joint count.
    #[getter]
    fn dof(&self) -> usize {
        self.rt.dof()
    }

    /// The control period, s.
    #[getter]
    fn dt_secs(&self) -> f64 {
        self.rt.dt_secs()
    }

    /// The start pose the path was planned from, rad.
    #[getter]
    fn start_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.rt.start_q())
    }

    /// The torques of the last step (or the safe output), N m.
    #[getter]
    fn torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.rt.torques())
    }

    /// The integral of force error's term, N.
    #[getter]
    fn integral_n(&self) -> f64 {
        self.rt.integral_n()
    }

    /// Whether the contact detector says the tool is in contact.
    #[getter]
    fn in_contact(&self) -> bool {
        self.rt.in_contact()
    }

    /// The inner loop's estimate of the unknown dynamics (TDE), N m.
    #[getter]
    fn w_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.rt.w_hat())
    }

    /// The force along the force axis the last step read, N (positive pushing).
    #[getter]
    fn force_n(&self) -> f64 {
        self.rt.last_step().force_n
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(dof={}, dt_secs={}, status={:?})",
            self.rt.dof(),
            self.rt.dt_secs(),
            self.rt.status().name()
        )
    }
}

/// What [`Plant::sense`] returns: (t in s, q in rad, the sensor's force in N).
type Sensed<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The simulator's plant (arm, drives, contact, sensor) without its controller, for a loop that
/// puts a Controller around it: `sense()`, then `actuate(controller)` once per control period.
#[pyclass(module = "forcelab._forcelab")]
struct Plant {
    sim: Simulation,
    sensed: Option<sim_core::sim::Sensed>,
}

#[pymethods]
impl Plant {
    #[new]
    fn new(scenario: &Scenario) -> PyResult<Self> {
        Ok(Self {
            sim: scenario.simulation()?,
            sensed: None,
        })
    }

    /// True once the scenario's duration is simulated.
    #[getter]
    fn finished(&self) -> bool {
        self.sim.finished()
    }

    /// What the controller reads this period: (t in s, q in rad, the sensor's force in N).
    fn sense<'py>(&mut self, py: Python<'py>) -> PyResult<Sensed<'py>> {
        if self.sim.finished() {
            return Err(SimulationError::new_err("sense: the run is finished"));
        }
        let sensed = self.sim.sense();
        let n = self.sim.model.dof();
        let out = (
            sensed.time_s,
            PyArray1::from_slice(py, &sensed.q_measured[..n]),
            PyArray1::from_slice(py, &sensed.force_sensor_n.to_array()),
        );
        self.sensed = Some(sensed);
        Ok(out)
    }

    /// The controller's last step (its torques and diagnostics) through the drives and the
    /// physics substeps, and one trace row.
    fn actuate(&mut self, controller: &Controller) -> PyResult<()> {
        let sensed = self
            .sensed
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("actuate: call sense() first, once per control period"))?;
        self.sim
            .actuate(sensed, *controller.rt.last_step())
            .map_err(|e| SimulationError::new_err(e.to_string()))
    }

    /// The trace so far (as `run` returns it).
    fn trace(&mut self) -> PyResult<NativeTrace> {
        NativeTrace::from_sim(&mut self.sim, false, None)
    }
}

/// The native module; `forcelab/__init__.py` wraps it.
#[pymodule]
fn _forcelab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Controller>()?;
    m.add_class::<Plant>()?;
    m.add_class::<NativeTrace>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add("ForceLabError", m.py().get_type::<ForceLabError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
