//! The controller on a robot: [`RtController`] wraps the one implementation ([`Controller`],
//! the code the simulator steps) in the interface a real-time loop needs.
//!
//! - [`RtController::step`] takes the time, the measured joint angles (and optionally rates) and
//!   the wrist sensor's wrench, and leaves the joint torques in [`RtController::torques`]. It
//!   allocates nothing, takes no lock and does no I/O; its work per call is bounded: forward
//!   kinematics, one Jacobian and its `J^-1` (an `n x n` LU solve, or damped least squares for a
//!   redundant arm: `O(n^3)` for `n <= 32` joints), the inner loop (TDE: `O(n)`; with the nominal
//!   model, one RNEA: `O(n)`), and on a surface path a binary search over its samples.
//! - Bad input never panics: a wrong slice length, a non-finite value or a time step far off the
//!   control period gives the safe output ([`FaultAction`]: hold the last good torque, or zero
//!   torque) and a [`RtStatus`] saying what was wrong; the controller's memory is left as it was,
//!   so the next good sample goes on from there.
//! - Its state can be read for logging ([`RtController::integral_n`], [`RtController::in_contact`],
//!   [`RtController::last_step`] with the TDE estimate) and reset ([`RtController::reset`]).
//!
//! Units and frames: SI, radians; joint vectors in the model's `q` order; the wrench is the
//! force (and moment) ON the tool in the sensor's axes (`ToolMount::body_from_sensor`), N (N m;
//! the law reads the force only). Time is in seconds on any clock: the reference (the path, a
//! force profile) starts at the first step after a reset.

use glam::DVec3;

use crate::linalg::{JointArray, MAX_DOF};
use crate::{ControlParams, ControlStep, Controller, ControllerState, PathPlan};

/// What the controller outputs when a step cannot be computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
pub enum FaultAction {
    /// The last torque computed (before any good step: the torque that holds the arm against
    /// gravity at the start pose).
    #[default]
    HoldLast = 0,
    /// Zero torque (the drives' own brakes or gravity compensation take over).
    ZeroTorque = 1,
}

/// What [`RtController::step`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
pub enum RtStatus {
    /// A torque was computed.
    #[default]
    Ok = 0,
    /// A slice had the wrong length (q: the joint count; qd: the joint count or empty; wrench:
    /// 3 or 6).
    WrongLength = 1,
    /// The time, an angle, a rate or the wrench was NaN or infinite.
    NotFinite = 2,
    /// The time step was not within the tolerance of the control period (or time went back).
    RateOff = 3,
    /// The task Jacobian was singular: the arm is at or near a singular pose.
    Singular = 4,
    /// The controller computed a non-finite torque; it holds the safe output until reset.
    Diverged = 5,
}

impl RtStatus {
    /// A sentence for logs and the C and Python errors.
    pub fn message(self) -> &'static str {
        // Each text is a C string literal without inner NULs: its UTF-8 is valid by construction.
        self.message_c().to_str().unwrap_or("")
    }

    /// [`Self::message`] as a NUL-terminated string (the C API hands it out as is).
    pub fn message_c(self) -> &'static std::ffi::CStr {
        match self {
            RtStatus::Ok => c"ok",
            RtStatus::WrongLength => {
                c"a buffer had the wrong length (q: the joint count; qd: the joint count or empty; wrench: 3 or 6; the C API's tau: at least the joint count)"
            }
            RtStatus::NotFinite => c"the time, a joint angle, a rate or the wrench was NaN or infinite",
            RtStatus::RateOff => c"the time step was not within the tolerance of the control period",
            RtStatus::Singular => c"the task Jacobian is singular (the arm is at or near a singular pose)",
            RtStatus::Diverged => c"the controller computed a non-finite torque; reset it before going on",
        }
    }

    /// A short name for logs and scripts: `ok`, `wrong_length`, `not_finite`, `rate_off`,
    /// `singular`, `diverged`.
    pub fn name(self) -> &'static str {
        match self {
            RtStatus::Ok => "ok",
            RtStatus::WrongLength => "wrong_length",
            RtStatus::NotFinite => "not_finite",
            RtStatus::RateOff => "rate_off",
            RtStatus::Singular => "singular",
            RtStatus::Diverged => "diverged",
        }
    }
}

/// How the controller treats faults and timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RtOptions {
    /// The output on a fault.
    pub on_fault: FaultAction,
    /// How far a time step may be from the control period, as a fraction of it (0.5: half a
    /// period either way). The controller differentiates the joint angles over the configured
    /// period, so a loop running at another rate would see wrong rates.
    pub period_tolerance: f64,
}

impl Default for RtOptions {
    fn default() -> Self {
        Self {
            on_fault: FaultAction::HoldLast,
            period_tolerance: 0.5,
        }
    }
}

/// The controller of a scenario, ready for a robot's control loop.
#[derive(Clone, Debug)]
pub struct RtController {
    controller: Controller,
    params: ControlParams,
    state: ControllerState,
    q0: JointArray,
    path: PathPlan,
    options: RtOptions,
    /// Two steps in place: `steps[good]` is the last good one (its torques are the output and
    /// the held torque), the other is where the next step is written, so that a step is never
    /// moved (a step is 0.7 kB; a copy of it costs as much as a tenth of the step's work).
    steps: [ControlStep; 2],
    good: usize,
    /// The output is zero torque (a fault with [`FaultAction::ZeroTorque`]).
    zero_output: bool,
    start_time_s: Option<f64>,
    last_time_s: f64,
    status: RtStatus,
    diverged: bool,
    faults: u64,
}

impl RtController {
    /// The controller at rest at `q0` (the start pose the scenario's path was planned from).
    pub fn new(controller: Controller, params: ControlParams, q0: &[f64], path: PathPlan, options: RtOptions) -> Self {
        let n = controller.nominal.dof().min(MAX_DOF);
        let mut q = [0.0; MAX_DOF];
        let m = q0.len().min(n);
        q[..m].copy_from_slice(&q0[..m]);
        let state = controller.initial_state(&q[..n], path);
        let steps = [Self::rest_step(&state), ControlStep::default()];
        Self {
            controller,
            params,
            state,
            q0: q,
            path,
            options,
            steps,
            good: 0,
            zero_output: false,
            start_time_s: None,
            last_time_s: 0.0,
            status: RtStatus::Ok,
            diverged: false,
            faults: 0,
        }
    }

    /// The step "before the first": at rest, holding the start pose against gravity (what a
    /// fault before any good step holds).
    fn rest_step(state: &ControllerState) -> ControlStep {
        ControlStep {
            tau: state.previous_torque(),
            ..ControlStep::default()
        }
    }

    /// Joint count.
    pub fn dof(&self) -> usize {
        self.controller.nominal.dof()
    }

    /// The control period, s.
    pub fn dt_secs(&self) -> f64 {
        self.controller.dt_secs
    }

    /// The start pose the scenario's path was planned from (where [`Self::reset`] returns to),
    /// rad (m for a prismatic joint).
    pub fn start_q(&self) -> &[f64] {
        &self.q0[..self.dof()]
    }

    /// The constant part (nominal model, tool, task frame).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The gains and references in use.
    pub fn params(&self) -> &ControlParams {
        &self.params
    }

    /// Back to rest at the start pose, before a new run (allocates nothing).
    pub fn reset(&mut self) {
        let q0 = self.q0;
        let n = self.dof();
        // The start pose has the joint count: this cannot be refused.
        let _ = self.reset_at(&q0[..n]);
    }

    /// Back to rest at the measured pose `q` (the reference is the scenario's all the same).
    /// Returns [`RtStatus::WrongLength`] or [`RtStatus::NotFinite`] for a bad `q`, and then
    /// leaves the controller as it was.
    pub fn reset_at(&mut self, q: &[f64]) -> RtStatus {
        let n = self.dof();
        if q.len() != n {
            return RtStatus::WrongLength;
        }
        if !q.iter().all(|v| v.is_finite()) {
            return RtStatus::NotFinite;
        }
        self.controller.restart(&mut self.state, q, self.path);
        self.steps = [Self::rest_step(&self.state), ControlStep::default()];
        self.good = 0;
        self.zero_output = false;
        self.start_time_s = None;
        self.status = RtStatus::Ok;
        self.diverged = false;
        RtStatus::Ok
    }

    /// One control step at `t_s` from the measured joint angles `q`, rates `qd` (the joint
    /// count, or empty: the controller differentiates `q` as the paper's does, and checks a
    /// given `qd` only for finiteness) and the sensor's `wrench` (force, or force then
    /// moment, on the tool in sensor axes). The torques are then in [`Self::torques`]: the
    /// controller's, or the safe output when the status is not [`RtStatus::Ok`].
    pub fn step(&mut self, t_s: f64, q: &[f64], qd: &[f64], wrench: &[f64]) -> RtStatus {
        let status = self.checked_step(t_s, q, qd, wrench);
        self.status = status;
        self.zero_output = status != RtStatus::Ok && self.options.on_fault == FaultAction::ZeroTorque;
        if status != RtStatus::Ok {
            self.faults += 1;
        }
        status
    }

    fn checked_step(&mut self, t_s: f64, q: &[f64], qd: &[f64], wrench: &[f64]) -> RtStatus {
        if self.diverged {
            return RtStatus::Diverged;
        }
        let n = self.dof();
        if q.len() != n || !(qd.is_empty() || qd.len() == n) || !(wrench.len() == 3 || wrench.len() == 6) {
            return RtStatus::WrongLength;
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(t_s.is_finite() && finite(q) && finite(qd) && finite(wrench)) {
            return RtStatus::NotFinite;
        }
        let t_rel = match self.start_time_s {
            None => 0.0,
            Some(t0) => {
                let dt = t_s - self.last_time_s;
                let period = self.controller.dt_secs;
                if !(dt > 0.0 && (dt - period).abs() <= self.options.period_tolerance * period) {
                    return RtStatus::RateOff;
                }
                t_s - t0
            }
        };
        let force = DVec3::new(wrench[0], wrench[1], wrench[2]);
        let next = 1 - self.good;
        let step = &mut self.steps[next];
        if self
            .controller
            .step_into(&self.params, &mut self.state, t_rel, q, force, step)
            .is_err()
        {
            return RtStatus::Singular;
        }
        if !step.tau[..n].iter().all(|x| x.is_finite()) {
            self.diverged = true;
            return RtStatus::Diverged;
        }
        if self.start_time_s.is_none() {
            self.start_time_s = Some(t_s);
        }
        self.last_time_s = t_s;
        self.good = next;
        RtStatus::Ok
    }

    /// The torques of the last step (or the safe output after a fault), N m per joint.
    pub fn torques(&self) -> &[f64] {
        const ZERO: JointArray = [0.0; MAX_DOF];
        let n = self.dof();
        if self.zero_output {
            &ZERO[..n]
        } else {
            &self.steps[self.good].tau[..n]
        }
    }

    /// The status of the last step.
    pub fn status(&self) -> RtStatus {
        self.status
    }

    /// Steps that gave the safe output since the controller was made.
    pub fn faults(&self) -> u64 {
        self.faults
    }

    /// The last good step's diagnostics: the force along the force axis, the contact state,
    /// the desired task position, the integral term, the inner loop's estimate `w_hat`, the
    /// task frame. Before the first good step: a rest step, zero but for the torque that holds
    /// the start pose against gravity.
    pub fn last_step(&self) -> &ControlStep {
        &self.steps[self.good]
    }

    /// The integral's term, N.
    pub fn integral_n(&self) -> f64 {
        self.state.integral_n()
    }

    /// Whether the contact detector says the tool is in contact.
    pub fn in_contact(&self) -> bool {
        self.state.in_contact()
    }

    /// The inner loop's estimate of the unknown dynamics after the last good step, N m.
    pub fn w_hat(&self) -> &[f64] {
        &self.steps[self.good].w_hat[..self.dof()]
    }

    /// Sets the desired force, N (> 0: pushing), from the next step on; a non-finite or
    /// non-positive force is refused ([`RtStatus::NotFinite`]) and changes nothing.
    pub fn set_force_desired(&mut self, force_n: f64) -> RtStatus {
        if !(force_n.is_finite() && force_n > 0.0) {
            return RtStatus::NotFinite;
        }
        self.params.force_desired_n = force_n;
        RtStatus::Ok
    }
}
