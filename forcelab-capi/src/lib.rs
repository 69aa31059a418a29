//! # forcelab-capi
//!
//! The C API of ForceLab's controller: the same [`RtController`] the simulator's trace comes
//! from (`forcelab-control`, built from a scenario by `sim_core::deploy`), behind an opaque
//! handle, for a C or C++ control loop (a ros2_control controller's `update()`, a libfranka
//! torque callback). The header is `include/forcelab_control.h`, generated from this file by
//! cbindgen (`tests/header.rs` fails when it is stale); docs/deploy.md says what goes where.
//!
//! Every function takes null pointers and wrong lengths without undefined behaviour of its
//! own: it returns a status ([`FlStatus`]) and, on a fault, leaves the safe output in the
//! torque buffer. Nothing here panics across the boundary (a panic would abort: each entry
//! point catches it and reports [`FlStatus::Internal`]). [`fl_controller_step`] allocates
//! nothing.

// The C boundary is raw pointers by nature: this crate is the workspace's one unsafe library.
#![allow(unsafe_code)]

use std::ffi::{CStr, c_char, c_int};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use sim_core::control::{FaultAction, RtController, RtOptions, RtStatus};

/// What a call did (the first six are the controller's own statuses).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlStatus {
    /// Done.
    Ok = 0,
    /// A buffer had the wrong length (q: the joint count; qd: the joint count or 0; wrench: 3
    /// or 6; tau: at least the joint count).
    WrongLength = 1,
    /// The time, an angle, a rate or the wrench was NaN or infinite.
    NotFinite = 2,
    /// The time step was not within the tolerance of the control period (or time went back).
    RateOff = 3,
    /// The task Jacobian was singular (the arm is at or near a singular pose).
    Singular = 4,
    /// The controller computed a non-finite torque; it holds the safe output until reset.
    Diverged = 5,
    /// A pointer that must not be null was null.
    NullPointer = 6,
    /// The scenario, the tuned TOML or the URDF could not be loaded (the error text says why).
    LoadFailed = 7,
    /// A bug in ForceLab (a panic was caught); the error text says where.
    Internal = 8,
}

impl From<RtStatus> for FlStatus {
    fn from(s: RtStatus) -> Self {
        match s {
            RtStatus::Ok => FlStatus::Ok,
            RtStatus::WrongLength => FlStatus::WrongLength,
            RtStatus::NotFinite => FlStatus::NotFinite,
            RtStatus::RateOff => FlStatus::RateOff,
            RtStatus::Singular => FlStatus::Singular,
            RtStatus::Diverged => FlStatus::Diverged,
        }
    }
}

/// What the controller outputs when a step cannot be computed.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlFaultAction {
    /// The last torque computed (before any step: the torque holding the arm at the start pose).
    HoldLast = 0,
    /// Zero torque.
    ZeroTorque = 1,
}

/// The controller behind the handle.
pub struct FlController {
    rt: RtController,
}

/// Writes `text` into the caller's buffer `err` of `err_len` bytes, NUL-terminated and cut to
/// fit (nothing when `err` is null or `err_len` is 0).
fn write_error(err: *mut c_char, err_len: usize, text: &str) {
    if err.is_null() || err_len == 0 {
        return;
    }
    let bytes = text.as_bytes();
    let n = bytes.len().min(err_len - 1);
    // SAFETY: the caller gives a buffer of err_len bytes; we write n + 1 <= err_len of them.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr().cast::<c_char>(), err, n);
        *err.add(n) = 0;
    }
}

/// A path argument: None for null, an error for text that is not UTF-8.
fn path_arg<'a>(p: *const c_char, what: &str) -> Result<Option<&'a Path>, String> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller passes a NUL-terminated string that outlives the call.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map(|s| Some(Path::new(s)))
        .map_err(|_| format!("{what}: the path is not UTF-8"))
}

/// A slice from a pointer and a length (empty for a null pointer with length 0).
///
/// # Safety
/// `ptr` points to `len` readable values (or is null with `len` 0).
unsafe fn slice<'a>(ptr: *const f64, len: usize) -> Option<&'a [f64]> {
    if len == 0 {
        return Some(&[]);
    }
    if ptr.is_null() {
        return None;
    }
    // SAFETY: as the function's contract says.
    Some(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// Builds the controller of the scenario or tuned TOML at `scenario_path` (a `forcelab tune`
/// output, a GUI "Save as scenario", or any scenario file), with its robot's URDF replaced by
/// `urdf_path` when that is not null, at rest at the scenario's start pose. `on_fault` picks the
/// safe output; `period_tolerance` is how far a time step may be from the control period, as a
/// fraction of it (0.5 is the default; <= 0 takes the default). Returns NULL on failure, with
/// the reason in `err` (a buffer of `err_len` bytes; may be NULL).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_new(
    scenario_path: *const c_char,
    urdf_path: *const c_char,
    on_fault: FlFaultAction,
    period_tolerance: f64,
    err: *mut c_char,
    err_len: usize,
) -> *mut FlController {
    let built = catch_unwind(|| -> Result<Box<FlController>, String> {
        let scenario = path_arg(scenario_path, "scenario_path")?.ok_or("scenario_path is NULL")?;
        let urdf = path_arg(urdf_path, "urdf_path")?;
        let defaults = RtOptions::default();
        let options = RtOptions {
            on_fault: match on_fault {
                FlFaultAction::HoldLast => FaultAction::HoldLast,
                FlFaultAction::ZeroTorque => FaultAction::ZeroTorque,
            },
            period_tolerance: if period_tolerance > 0.0 && period_tolerance.is_finite() {
                period_tolerance
            } else {
                defaults.period_tolerance
            },
        };
        let rt =
            sim_core::deploy::rt_controller_from_file(scenario, urdf, &[], options).map_err(|e| error_chain(&e))?;
        Ok(Box::new(FlController { rt }))
    });
    match built {
        Ok(Ok(c)) => Box::into_raw(c),
        Ok(Err(e)) => {
            write_error(err, err_len, &e);
            std::ptr::null_mut()
        }
        Err(_) => {
            write_error(
                err,
                err_len,
                "internal error while building the controller (a bug: please report it)",
            );
            std::ptr::null_mut()
        }
    }
}

/// An error and its sources, as one line.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// Frees a controller made by [`fl_controller_new`] (NULL is ignored).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_free(controller: *mut FlController) {
    if !controller.is_null() {
        // SAFETY: the pointer came from Box::into_raw in fl_controller_new and is freed once.
        drop(unsafe { Box::from_raw(controller) });
    }
}

/// The controller behind a handle, or None for NULL.
///
/// # Safety
/// `c` is NULL or a live handle from [`fl_controller_new`], not used by another thread now.
unsafe fn get<'a>(c: *const FlController) -> Option<&'a FlController> {
    // SAFETY: as the function's contract says.
    unsafe { c.as_ref() }
}

/// # Safety
/// As [`get`], for a mutable use.
unsafe fn get_mut<'a>(c: *mut FlController) -> Option<&'a mut FlController> {
    // SAFETY: as the function's contract says.
    unsafe { c.as_mut() }
}

/// The joint count (the length of q, qd and tau), 0 for NULL.
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_dof(controller: *const FlController) -> usize {
    // SAFETY: a handle from fl_controller_new or NULL (the header's contract).
    unsafe { get(controller) }.map_or(0, |c| c.rt.dof())
}

/// The control period the controller was tuned for, s (NaN for NULL): call
/// [`fl_controller_step`] at this rate.
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_period_s(controller: *const FlController) -> f64 {
    // SAFETY: as above.
    unsafe { get(controller) }.map_or(f64::NAN, |c| c.rt.dt_secs())
}

/// One control step at time `t_s` (any clock, seconds; the reference starts at the first step
/// after a reset) from the measured joint angles `q` (`nq` = the joint count; rad, or m for a
/// prismatic joint), optionally the rates `qd` (`nqd` = the joint count, or 0 and NULL: the
/// controller differentiates q), and the wrist sensor's `wrench` (`nwrench` = 3: force, or 6:
/// force then moment; ON the tool, sensor axes, N and N m). Writes the joint torques, N m, to
/// `tau` (`ntau` >= the joint count): the controller's, or the safe output when the status is
/// not FL_STATUS_OK. Allocates nothing, takes no lock, does no I/O.
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_step(
    controller: *mut FlController,
    t_s: f64,
    q: *const f64,
    nq: usize,
    qd: *const f64,
    nqd: usize,
    wrench: *const f64,
    nwrench: usize,
    tau: *mut f64,
    ntau: usize,
) -> FlStatus {
    let run = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a handle from fl_controller_new or NULL, used by this thread alone.
        let Some(c) = (unsafe { get_mut(controller) }) else {
            return FlStatus::NullPointer;
        };
        let n = c.rt.dof();
        if tau.is_null() {
            return FlStatus::NullPointer;
        }
        if ntau < n {
            return FlStatus::WrongLength;
        }
        // SAFETY: the caller gives buffers of the lengths it names.
        let (q, qd, wrench) = unsafe { (slice(q, nq), slice(qd, nqd), slice(wrench, nwrench)) };
        let status = match (q, qd, wrench) {
            (Some(q), Some(qd), Some(w)) => c.rt.step(t_s, q, qd, w).into(),
            _ => FlStatus::NullPointer,
        };
        // SAFETY: tau holds ntau >= n values (checked above).
        let out = unsafe { std::slice::from_raw_parts_mut(tau, n) };
        out.copy_from_slice(c.rt.torques());
        status
    }));
    run.unwrap_or(FlStatus::Internal)
}

/// Back to rest at the scenario's start pose, before a new run.
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_reset(controller: *mut FlController) -> FlStatus {
    // SAFETY: a handle from fl_controller_new or NULL.
    match unsafe { get_mut(controller) } {
        Some(c) => {
            c.rt.reset();
            FlStatus::Ok
        }
        None => FlStatus::NullPointer,
    }
}

/// Back to rest at the measured pose `q` (`nq` = the joint count).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_reset_at(controller: *mut FlController, q: *const f64, nq: usize) -> FlStatus {
    // SAFETY: a handle from fl_controller_new or NULL; q holds nq values.
    let (c, q) = unsafe { (get_mut(controller), slice(q, nq)) };
    match (c, q) {
        (Some(c), Some(q)) => c.rt.reset_at(q).into(),
        _ => FlStatus::NullPointer,
    }
}

/// The status of the last step.
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_status(controller: *const FlController) -> FlStatus {
    // SAFETY: a handle from fl_controller_new or NULL.
    unsafe { get(controller) }.map_or(FlStatus::NullPointer, |c| c.rt.status().into())
}

/// The integral of force error's term, N (NaN for NULL).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_integral_n(controller: *const FlController) -> f64 {
    // SAFETY: a handle from fl_controller_new or NULL.
    unsafe { get(controller) }.map_or(f64::NAN, |c| c.rt.integral_n())
}

/// 1 when the contact detector says the tool is in contact, 0 when not, -1 for NULL.
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_in_contact(controller: *const FlController) -> c_int {
    // SAFETY: a handle from fl_controller_new or NULL.
    unsafe { get(controller) }.map_or(-1, |c| c_int::from(c.rt.in_contact()))
}

/// The force along the force axis at the last good step, N (positive pushing; NaN for NULL).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_force_n(controller: *const FlController) -> f64 {
    // SAFETY: a handle from fl_controller_new or NULL.
    unsafe { get(controller) }.map_or(f64::NAN, |c| c.rt.last_step().force_n)
}

/// Copies the inner loop's estimate of the unknown dynamics (TDE's w_hat, N m per joint) to
/// `out` (`nout` >= the joint count).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_w_hat(controller: *const FlController, out: *mut f64, nout: usize) -> FlStatus {
    // SAFETY: a handle from fl_controller_new or NULL.
    let Some(c) = (unsafe { get(controller) }) else {
        return FlStatus::NullPointer;
    };
    let w = c.rt.w_hat();
    if out.is_null() {
        return FlStatus::NullPointer;
    }
    if nout < w.len() {
        return FlStatus::WrongLength;
    }
    // SAFETY: out holds nout >= w.len() values.
    unsafe { std::slice::from_raw_parts_mut(out, w.len()) }.copy_from_slice(w);
    FlStatus::Ok
}

/// Steps that gave the safe output since the controller was made (0 for NULL).
///
/// # Safety
/// Each pointer is NULL or valid for the length given with it (a C string NUL-terminated); a
/// controller handle comes from [`fl_controller_new`], is not yet freed, and is used by one
/// thread at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fl_controller_faults(controller: *const FlController) -> u64 {
    // SAFETY: a handle from fl_controller_new or NULL.
    unsafe { get(controller) }.map_or(0, |c| c.rt.faults())
}

/// A sentence saying what a status means (a static string: do not free it).
#[unsafe(no_mangle)]
pub extern "C" fn fl_status_message(status: FlStatus) -> *const c_char {
    let text: &'static CStr = match status {
        FlStatus::Ok => RtStatus::Ok.message_c(),
        FlStatus::WrongLength => RtStatus::WrongLength.message_c(),
        FlStatus::NotFinite => RtStatus::NotFinite.message_c(),
        FlStatus::RateOff => RtStatus::RateOff.message_c(),
        FlStatus::Singular => RtStatus::Singular.message_c(),
        FlStatus::Diverged => RtStatus::Diverged.message_c(),
        FlStatus::NullPointer => c"a pointer that must not be NULL was NULL",
        FlStatus::LoadFailed => c"the scenario, the tuned TOML or the URDF could not be loaded",
        FlStatus::Internal => c"internal error (a bug in ForceLab: please report it)",
    };
    text.as_ptr()
}
