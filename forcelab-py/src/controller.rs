//! `Controller` (forcelab-control's `RtController` for a Python loop) and `Plant` (the
//! simulator's plant for a loop around it).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadwriteArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use sim_core::control::{FaultAction, RtController, RtOptions, RtStatus};
use sim_core::sim::Simulation;

use crate::scenario::{NativeTrace, Scenario};
use crate::{SimulationError, refused};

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
pub(crate) struct Controller {
    pub(crate) rt: RtController,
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
pub(crate) struct Plant {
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
