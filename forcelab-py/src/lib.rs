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

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;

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

pub(crate) fn refused(e: impl std::fmt::Display) -> PyErr {
    ForceLabError::new_err(e.to_string())
}

/// Runs `work` on a worker thread with the GIL released; the calling thread waits and checks
/// Python's signals every 20 ms. On a signal (Ctrl-C) `stop` is raised for the work to see, and
/// the signal's exception is returned once the work has stopped.
pub(crate) fn interruptible<T: Send>(py: Python<'_>, work: impl FnOnce(&AtomicBool) -> T + Send) -> PyResult<T> {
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

pub(crate) fn interrupted() -> PyErr {
    PyKeyboardInterrupt::new_err("stopped by a signal")
}

mod analyses;
mod controller;
mod scenario;

/// The native module; `forcelab/__init__.py` wraps it.
#[pymodule]
fn _forcelab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<controller::Controller>()?;
    m.add_class::<controller::Plant>()?;
    m.add_class::<scenario::NativeTrace>()?;
    m.add_function(wrap_pyfunction!(scenario::run, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::stability, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::tune, m)?)?;
    m.add_function(wrap_pyfunction!(analyses::fit, m)?)?;
    m.add("ForceLabError", m.py().get_type::<ForceLabError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
