//! # forcelab-control
//!
//! The force/position controllers of the paper (docs/paper-notes.md, sections 1-3), stepped at
//! the control rate with a zero-order hold on the torque. This crate is the ONE implementation:
//! sim-core's simulation steps it, and the same code runs on a robot (from Rust, Python or C).
//! It depends only on `forcelab-model` (the nominal model and its dynamics):
//!
//! - outer loop ([`outer`]): the impedance laws in task space — the conventional impedance
//!   (eq. 2, fixed K) and the proposed one (force-direction stiffness set to zero at contact,
//!   optional per-sample integral of force error, eq. 10) — giving a desired task acceleration V
//!   (eqs. 21, 22);
//! - inner loop ([`inner`]): joint torques from V, either by time-delay estimation (eqs. 20-25,
//!   no robot model) or by computed torque with the nominal model.
//!
//! Model vs data: a [`Controller`] is constant during a run (the nominal model it believes, the
//! tool, the task frame, the sample time, the task space); what a user tunes is
//! [`ControlParams`], handed in at every step; what the controller remembers between steps
//! (differences of joint angles, the previous torque, the integral, the contact detector, where
//! the path was anchored) is [`ControllerState`].
//!
//! Task frame: axis 0 is the force direction (pointing INTO the surface, so the contact force
//! `f_e = k_e (x - x_e)` is positive when pushing), axis 1 the lateral direction, axis 2 the path
//! direction. Positions are those of the tool ball's centre.

pub mod inner;
pub mod outer;
pub mod params;
pub mod realtime;
pub use forcelab_model;
pub mod reference;
pub mod surface_path;
pub mod targets;
pub mod task_space;

use glam::{DMat3, DVec3};

// The model tier's modules under the names the controller's files use (`crate::dynamics`, ...).
#[cfg(test)]
use forcelab_model::rng;
use forcelab_model::{dynamics, linalg, model};

use crate::dynamics::{
    DynamicsWorkspace, FrameJacobian, forward_kinematics, frame_jacobian_into, frame_jdot_qdot, gravity_torque,
};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::RobotModel;
use crate::targets::{OrientationTarget, PathTarget, desired_task};

pub use inner::{AlphaRule, InnerLoop, InnerLoopSpec, alpha_rule};
pub use outer::{AxisGains, ContactDetector, ContactDetectorParams, ForceLaw};
pub use params::{ControlParams, ControllerConfig, TaskGains};
pub use realtime::{FaultAction, RtController, RtOptions, RtStatus};
pub use reference::{ForceProfile, PathPlan};
pub use surface_path::{PathPoint, PathSample, SurfacePath};
pub use task_space::{
    DlsSolution, POSTURE_DAMPING_PER_S, POSTURE_STIFFNESS_PER_S2, TaskSpace, UnsupportedTaskSpace, orientation_error,
};

/// Where the tool is on the arm: the ball centre and the wrist sensor's axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolMount {
    /// The body carrying the tool.
    pub body: usize,
    /// Ball centre in the body frame, m.
    pub ball_centre_in_body: DVec3,
    /// `body_from_sensor` rotation (the sensor sits in the flange).
    pub body_from_sensor: DMat3,
}

/// The paper's integral gain, gamma = 0.3, read per sample (docs/integral-gain.md says why);
/// what the GUI's "proposed + integral" uses when neither the user nor the scenario gives one.
pub const PAPER_GAMMA_PER_SAMPLE: f64 = 0.3;

/// The task's constant geometry: the frame, the wall estimate, the lateral line and the
/// orientation to hold.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskFrame {
    /// Columns: force axis (into the surface), lateral axis, path axis; world frame.
    pub world_from_task: DMat3,
    /// The controller's estimate of where the ball centre meets the wall, along the force axis, m.
    pub wall_estimate_m: f64,
    /// Lateral coordinate held throughout, m.
    pub lateral_m: f64,
    /// Orientation to hold (six-joint arms), world_from_sensor.
    pub orientation_world: DMat3,
}

/// A failure inside the controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The task Jacobian cannot be inverted.
    #[error("the task Jacobian is singular at t = {time_s:.4} s (the arm is at or near a singular pose)")]
    SingularJacobian {
        /// When.
        time_s: f64,
    },
}

/// Diagnostics of one control step, for traces and plots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlStep {
    /// Joint torque command, N m.
    pub tau: JointArray,
    /// Measured normal force (along the force axis, positive pushing), N.
    pub force_n: f64,
    /// In contact according to the detector.
    pub in_contact: bool,
    /// Desired task position (wall estimate, lateral, path), m.
    pub desired_task: DVec3,
    /// The integral state gamma * S (N) entering the force law.
    pub integral_term_n: f64,
    /// The inner loop's estimate of the unknown dynamics w (TDE), or the nominal model's h.
    pub w_hat: JointArray,
    /// The task Jacobian's manipulability `sqrt(det(J J^T))` at this step, m^3.
    pub manipulability: f64,
    /// The task frame this step used (columns: force axis, lateral, path; it moves along a
    /// surface path).
    pub world_from_task: DMat3,
    /// On a surface path: the reference's arc length (m) and ball centre (world, m).
    pub on_path: Option<(f64, DVec3)>,
    /// The desired force this step tracked (with any offset along the path), N.
    pub force_desired_n: f64,
}

/// The constant part of a controller: the model it believes, where the tool is, the task and
/// the sample time.
#[derive(Clone, Debug)]
pub struct Controller {
    /// The nominal model.
    pub nominal: RobotModel,
    /// The tool on the arm.
    pub tool: ToolMount,
    /// The task's geometry.
    pub frame: TaskFrame,
    /// A path on the surface (its frame moves along it); None: the straight path of `frame`.
    pub surface_path: Option<std::sync::Arc<SurfacePath>>,
    /// The task space (from the joint count).
    pub task_space: TaskSpace,
    /// Control period lambda, s.
    pub dt_secs: f64,
    /// The joint-rate filter's coefficient `1 - exp(-2 pi f_c lambda)` (None: raw differences):
    /// a first-order low-pass on the backward-difference rates and the second-difference
    /// accelerations, as a controller reading quantised encoders needs.
    pub rate_filter: Option<f64>,
}

/// What a controller remembers between steps.
#[derive(Clone, Debug)]
pub struct ControllerState {
    ws: DynamicsWorkspace,
    detector: ContactDetector,
    /// The integral's term `I_k = I_{k-1} + gamma eps_k`, N (frozen in free space).
    integral_n: f64,
    q_prev: JointArray,
    q_prev2: JointArray,
    tau_prev: JointArray,
    /// The joint-rate filter's outputs: rates, the previous sample's accelerations, and the
    /// rates of the previous step (used only with a filter).
    qd_filtered: JointArray,
    qdd_filtered: JointArray,
    qd_last: JointArray,
    /// Whether the joint-rate filter runs (its outputs are then part of the continuous state).
    filtering: bool,
    steps: u64,
    /// Where the path motion is anchored (moves when the path speed changes).
    pub path: PathPlan,
    /// The task Jacobian's scratch (solved in place every control step).
    task_jacobian: crate::linalg::JointMatrix,
    /// The posture a redundant arm's null space holds: the initial joint angles.
    posture_q: JointArray,
    /// The manipulability `sqrt(det(J J^T))` of the last control step's task Jacobian, m^3
    /// (NaN before the first step).
    pub manipulability: f64,
}

impl ControllerState {
    /// After a step at the angles `q` that commanded `tau` (the first `n` joints): the
    /// history moves on by one sample.
    fn advance(&mut self, q: &[f64], tau: &[f64]) {
        let n = q.len();
        self.q_prev2[..n].copy_from_slice(&self.q_prev[..n]);
        self.q_prev[..n].copy_from_slice(q);
        self.tau_prev[..n].copy_from_slice(tau);
        self.steps += 1;
    }

    /// The continuous part of the memory, for linearising the whole loop
    /// (sim-core's small-signal analysis): the previous two joint angles, the previous torque and
    /// the integral's term (`3 n + 1` values for `n` joints), and with a joint-rate filter its
    /// three outputs (`6 n + 1` values).
    pub fn push_linear_state(&self, n: usize, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.q_prev[..n]);
        out.extend_from_slice(&self.q_prev2[..n]);
        out.extend_from_slice(&self.tau_prev[..n]);
        out.push(self.integral_n);
        if self.filtering {
            out.extend_from_slice(&self.qd_filtered[..n]);
            out.extend_from_slice(&self.qdd_filtered[..n]);
            out.extend_from_slice(&self.qd_last[..n]);
        }
    }

    /// Sets what [`Self::push_linear_state`] reads from `x`; returns the values used.
    pub fn set_linear_state(&mut self, n: usize, x: &[f64]) -> usize {
        self.q_prev[..n].copy_from_slice(&x[..n]);
        self.q_prev2[..n].copy_from_slice(&x[n..2 * n]);
        self.tau_prev[..n].copy_from_slice(&x[2 * n..3 * n]);
        self.integral_n = x[3 * n];
        if !self.filtering {
            return 3 * n + 1;
        }
        self.qd_filtered[..n].copy_from_slice(&x[3 * n + 1..4 * n + 1]);
        self.qdd_filtered[..n].copy_from_slice(&x[4 * n + 1..5 * n + 1]);
        self.qd_last[..n].copy_from_slice(&x[5 * n + 1..6 * n + 1]);
        6 * n + 1
    }

    /// The previous torque (at the start: what TDE starts from).
    pub fn previous_torque(&self) -> JointArray {
        self.tau_prev
    }

    /// The integral's term `I_k`, N (what the proposed law adds; 0 in free space at the start).
    pub fn integral_n(&self) -> f64 {
        self.integral_n
    }

    /// Whether the contact detector says the tool is in contact.
    pub fn in_contact(&self) -> bool {
        self.detector.in_contact()
    }

    /// Control steps taken since the start.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

impl Controller {
    /// Where the motion along the path comes to rest (a surface path's vertices; none for the
    /// straight path).
    pub fn stops(&self) -> &[f64] {
        self.surface_path.as_deref().map_or(&[], |p| p.stops_m.as_slice())
    }

    /// The controller's memory at rest at `q0`, before its first step.
    pub fn initial_state(&self, q0: &[f64], path: PathPlan) -> ControllerState {
        let mut st = ControllerState {
            ws: DynamicsWorkspace::new(&self.nominal),
            detector: ContactDetector::default(),
            integral_n: 0.0,
            q_prev: [0.0; MAX_DOF],
            q_prev2: [0.0; MAX_DOF],
            tau_prev: [0.0; MAX_DOF],
            qd_filtered: [0.0; MAX_DOF],
            qdd_filtered: [0.0; MAX_DOF],
            qd_last: [0.0; MAX_DOF],
            filtering: self.rate_filter.is_some(),
            steps: 0,
            path,
            task_jacobian: crate::linalg::JointMatrix::zeros(self.task_space.dim()),
            posture_q: [0.0; MAX_DOF],
            manipulability: f64::NAN,
        };
        self.restart(&mut st, q0, path);
        st
    }

    /// Puts `st` back at rest at `q0`, as [`Self::initial_state`] makes it, without allocating
    /// (its workspace is reused): what a robot's controller does before a new run.
    pub fn restart(&self, st: &mut ControllerState, q0: &[f64], path: PathPlan) {
        // Bumpless start: the first "previous torque" holds the nominal arm against gravity
        // (docs/paper-notes.md: the paper does not say what TDE starts from).
        let tau_prev = gravity_torque(&self.nominal, &mut st.ws, q0);
        let mut q = [0.0; MAX_DOF];
        let n = q0.len().min(MAX_DOF);
        q[..n].copy_from_slice(&q0[..n]);
        st.detector = ContactDetector::default();
        st.integral_n = 0.0;
        st.q_prev = q;
        st.q_prev2 = q;
        st.tau_prev = tau_prev;
        st.qd_filtered = [0.0; MAX_DOF];
        st.qdd_filtered = [0.0; MAX_DOF];
        st.qd_last = [0.0; MAX_DOF];
        st.filtering = self.rate_filter.is_some();
        st.steps = 0;
        st.path = path;
        st.posture_q = q;
        st.manipulability = f64::NAN;
    }

    /// Joint rates, the previous sample's rates and the previous sample's acceleration from
    /// measured angles by differences, as a real controller has them (backward differences;
    /// zero until there is history), into `(qd, qd_prev, qdd_prev)` (zero on entry).
    fn joint_rates(
        &self,
        st: &mut ControllerState,
        q: &[f64],
        (qd, qd_prev, qdd_prev): (&mut JointArray, &mut JointArray, &mut JointArray),
    ) {
        let dt = self.dt_secs;
        for i in 0..self.nominal.dof() {
            if st.steps >= 1 {
                qd[i] = (q[i] - st.q_prev[i]) / dt;
            }
            if st.steps >= 2 {
                qd_prev[i] = (st.q_prev[i] - st.q_prev2[i]) / dt;
                qdd_prev[i] = (q[i] - 2.0 * st.q_prev[i] + st.q_prev2[i]) / (dt * dt);
            }
        }
        if let Some(a) = self.rate_filter {
            let n = self.nominal.dof();
            st.qd_last[..n].copy_from_slice(&st.qd_filtered[..n]);
            for i in 0..n {
                st.qd_filtered[i] += a * (qd[i] - st.qd_filtered[i]);
                st.qdd_filtered[i] += a * (qdd_prev[i] - st.qdd_filtered[i]);
            }
            qd[..n].copy_from_slice(&st.qd_filtered[..n]);
            qd_prev[..n].copy_from_slice(&st.qd_last[..n]);
            qdd_prev[..n].copy_from_slice(&st.qdd_filtered[..n]);
        }
    }

    /// The joint acceleration command `qdd = J^-1 (V - Jdot qdot)` for the desired linear task
    /// acceleration `v_world`, into `qdd` (zero on entry); with [`TaskSpace::Pose6`] the
    /// orientation is held by a rotational impedance. None at a singular pose.
    fn joint_acceleration(
        &self,
        params: &ControlParams,
        st: &mut ControllerState,
        q: &[f64],
        qd: &JointArray,
        v_world: DVec3,
        omega: DVec3,
        target: &OrientationTarget,
        jac: &FrameJacobian,
        qdd: &mut JointArray,
    ) -> Option<()> {
        // After the step's forward kinematics at this q.
        let (jdot_lin, jdot_ang) = frame_jdot_qdot(
            &self.nominal,
            &mut st.ws,
            qd,
            self.tool.body,
            self.tool.ball_centre_in_body,
        );
        let rhs = qdd;
        rhs[..3].copy_from_slice(&(v_world - jdot_lin).to_array());
        if self.task_space == TaskSpace::Pose6 {
            let rot_gains = params.gains.rotation.unwrap_or(AxisGains { m: 1.0, b: 0.0, k: 0.0 });
            // The tool's pose from the step's forward kinematics.
            let r_now = st.ws.world_from_body[self.tool.body].rotation * self.tool.body_from_sensor;
            let e_rot = orientation_error(&target.orientation, &r_now);
            let a_ang = if self.surface_path.is_some() {
                (e_rot * rot_gains.k + (target.omega - omega) * rot_gains.b) / rot_gains.m + target.alpha - jdot_ang
            } else {
                (e_rot * rot_gains.k - omega * rot_gains.b) / rot_gains.m - jdot_ang
            };
            rhs[3..6].copy_from_slice(&a_ang.to_array());
        }
        let n = self.nominal.dof();
        if n == self.task_space.dim() {
            // The task has at most 6 rows: what the damped least squares need if LU fails.
            let mut task_rhs = [0.0; 6];
            task_rhs.copy_from_slice(&rhs[..6]);
            self.task_space.task_jacobian_into(jac, &mut st.task_jacobian);
            if let Some((_, abs_det)) = st.task_jacobian.lu_solve_with_det(&mut rhs[..n]) {
                st.manipulability = abs_det;
                return Some(());
            }
            // Singular: the damped least squares give a bounded answer.
            let solution = self.task_space.dls_solve(jac, n, &task_rhs, None)?;
            st.manipulability = solution.manipulability;
            *rhs = solution.joints;
            return Some(());
        }
        // Redundant: the task by damped least squares, the posture in the null space.
        let mut posture = [0.0; MAX_DOF];
        for i in 0..n {
            posture[i] = POSTURE_STIFFNESS_PER_S2 * (st.posture_q[i] - q[i]) - POSTURE_DAMPING_PER_S * qd[i];
        }
        let solution = self.task_space.dls_solve(jac, n, &rhs[..], Some(&posture))?;
        st.manipulability = solution.manipulability;
        *rhs = solution.joints;
        Some(())
    }

    /// The inner loop: joint torques for the commanded joint accelerations `qdd_cmd`, by TDE,
    /// the nominal model plus TDE, or computed torque, into `out`'s torques and its estimate of
    /// the unknown dynamics. `rates` are (qd, the previous sample's qd, its qdd).
    #[allow(clippy::too_many_arguments)] // the step's state, spelled out
    fn inner_loop(
        &self,
        params: &ControlParams,
        st: &mut ControllerState,
        q: &[f64],
        rates: (&JointArray, &JointArray, &JointArray),
        qdd_cmd: &JointArray,
        jac: &FrameJacobian,
        force_world: DVec3,
        out: &mut ControlStep,
    ) {
        let n = self.nominal.dof();
        let (qd, qd_prev, qdd_prev) = rates;
        let outputs = (&mut out.tau, &mut out.w_hat);
        match params.inner_loop {
            InnerLoop::Tde { alpha } => inner::tde(alpha, qdd_cmd, &st.tau_prev, qdd_prev, n, outputs),
            InnerLoop::NominalTde => {
                let q_prev = st.q_prev;
                inner::nominal_tde(
                    &self.nominal,
                    &mut st.ws,
                    q,
                    qd,
                    qdd_cmd,
                    (&q_prev, qd_prev, qdd_prev),
                    &st.tau_prev,
                    outputs,
                )
            }
            InnerLoop::ComputedTorque => {
                inner::computed_torque(&self.nominal, &mut st.ws, (q, qd, qdd_cmd), jac, force_world, outputs)
            }
        }
    }

    /// The tool at the measured `q` and the estimated `qd` (nominal kinematics equal the true
    /// ones: payload and friction do not move frames): the ball centre, its velocity and the
    /// angular velocity, the sensor's axes, all world; the Jacobian written into `jac`. Runs
    /// the step's forward kinematics.
    fn tool_motion(
        &self,
        ws: &mut DynamicsWorkspace,
        q: &[f64],
        qd: &JointArray,
        jac: &mut FrameJacobian,
    ) -> (DVec3, DVec3, DVec3, DMat3) {
        let tool = &self.tool;
        forward_kinematics(&self.nominal, ws, q);
        let body_pose = ws.world_from_body[tool.body];
        frame_jacobian_into(&self.nominal, ws, tool.body, tool.ball_centre_in_body, jac);
        let (tip_vel, omega) = jac.velocity(qd, self.nominal.dof());
        let tip = body_pose.transform_point(tool.ball_centre_in_body);
        (tip, tip_vel, omega, body_pose.rotation * tool.body_from_sensor)
    }

    /// One control step at `time_s` from measured joint angles and the sensor's force reading
    /// (force on the tool, sensor axes).
    pub fn step(
        &self,
        params: &ControlParams,
        st: &mut ControllerState,
        time_s: f64,
        q: &[f64],
        force_sensor: DVec3,
    ) -> Result<ControlStep, ControlError> {
        let mut out = ControlStep::default();
        self.step_into(params, st, time_s, q, force_sensor, &mut out)?;
        Ok(out)
    }

    /// [`Self::step`] written into `out` (the real-time loop keeps its steps in place rather
    /// than moving them: a step is 0.7 kB). On an error `out` is left as it was. `out` must be
    /// a step of this controller (or a default one): only the first `dof` joints are written.
    pub fn step_into(
        &self,
        params: &ControlParams,
        st: &mut ControllerState,
        time_s: f64,
        q: &[f64],
        force_sensor: DVec3,
        out: &mut ControlStep,
    ) -> Result<(), ControlError> {
        let n = self.nominal.dof();
        let dt = self.dt_secs;
        let (mut qd, mut qd_prev, mut qdd_prev) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
        self.joint_rates(st, q, (&mut qd, &mut qd_prev, &mut qdd_prev));
        let mut jac = FrameJacobian::zeros();
        let (tip, tip_vel, omega, world_from_sensor) = self.tool_motion(&mut st.ws, q, &qd, &mut jac);
        let frame = &self.frame;
        let g = &params.gains;
        let stops = self.stops();
        let (path_d, path_v, path_a) = st.path.motion(params.path_speed_m_per_s, time_s, stops);
        // The reference: the fixed frame and straight path, or the surface path's point.
        let reference = self.surface_path.as_deref().map(|p| (p, p.point_at(path_d)));
        let t = reference.map_or(frame.world_from_task, |(_, r)| r.world_from_task);
        let x = t.mul_transpose_vec3(tip);
        let xd = t.mul_transpose_vec3(tip_vel);
        let force_world = world_from_sensor * force_sensor;
        // The force the environment exerts on the tool points out of the surface, against the
        // force axis: pushing gives a positive f_e.
        let f_e = -t.x_axis.dot(force_world);
        let in_contact = st.detector.update(&params.contact, f_e, dt);

        // Outer loop: desired task acceleration.
        let (wall_m, lateral_m, path_m, path_offset_n) = desired_task(frame, &t, reference, path_d);
        let force_desired_n = params.force_desired_at(time_s) + path_offset_n;
        let v_force = params.law.force_acceleration(
            &g.force,
            in_contact,
            force_desired_n,
            f_e,
            wall_m - x.x,
            -xd.x,
            &mut st.integral_n,
        );
        let v_world = PathTarget {
            lateral_m,
            path_m,
            path_v,
            path_a,
            tangent_rate_per_m: reference.map(|(_, r)| r.tangent_rate_per_m),
        }
        .world_acceleration(g, &t, v_force, x, xd);
        let target = OrientationTarget::of(frame, reference.map(|(_, r)| r), path_v, path_a);

        let mut qdd_cmd = [0.0; MAX_DOF];
        self.joint_acceleration(params, st, q, &qd, v_world, omega, &target, &jac, &mut qdd_cmd)
            .ok_or(ControlError::SingularJacobian { time_s })?;

        // Inner loop: torques.
        self.inner_loop(
            params,
            st,
            q,
            (&qd, &qd_prev, &qdd_prev),
            &qdd_cmd,
            &jac,
            force_world,
            out,
        );
        st.advance(&q[..n], &out.tau[..n]);
        out.force_n = f_e;
        out.in_contact = in_contact;
        out.desired_task = DVec3::new(wall_m, lateral_m, path_d);
        out.integral_term_n = params.law.integral_term(st.integral_n);
        out.manipulability = st.manipulability;
        out.world_from_task = t;
        out.on_path = reference.map(|(_, r)| (path_d, r.centre));
        out.force_desired_n = force_desired_n;
        Ok(())
    }
}
