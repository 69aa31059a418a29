//! The force/position controllers of the paper (NOTES.md sections 1-3), stepped at the control
//! rate with a zero-order hold on the torque:
//!
//! - outer loop ([`outer`]): the impedance laws in task space — the conventional impedance
//!   (eq. 2, fixed K) and the proposed one (force-direction stiffness set to zero at contact,
//!   optional per-sample integral of force error, eq. 10) — giving a desired task acceleration V
//!   (eqs. 21, 22);
//! - inner loop ([`inner`]): joint torques from V, either by time-delay estimation (eqs. 20-25,
//!   no robot model) or by computed torque with the nominal model.
//!
//! Task frame: axis 0 is the force direction (pointing INTO the surface, so the contact force
//! `f_e = k_e (x - x_e)` is positive when pushing), axis 1 the lateral direction, axis 2 the path
//! direction. Positions are those of the tool ball's centre.

pub mod inner;
pub mod outer;

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::dynamics::{Workspace, forward_kinematics, frame_jacobian, frame_jdot_qdot, gravity_torque};
use crate::linalg::{JointArray, JointMatrix, MAX_DOF};
use crate::model::Model;

pub use inner::InnerLoop;
pub use outer::{AxisGains, ContactDetector, ContactDetectorParams, ForceLaw};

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

/// What the controller is asked to do.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskReference {
    /// Columns: force axis (into the surface), lateral axis, path axis; world frame.
    pub world_from_task: DMat3,
    /// The controller's estimate of where the ball centre meets the wall, along the force axis, m.
    pub wall_estimate_m: f64,
    /// Desired force, N (> 0: pushing).
    pub force_desired_n: f64,
    /// Lateral coordinate held throughout, m.
    pub lateral_m: f64,
    /// Path coordinate at the start, m.
    pub path_start_m: f64,
    /// When the motion along the path starts, s.
    pub path_start_time_s: f64,
    /// Speed along the path, m/s.
    pub path_speed_m_per_s: f64,
    /// Length of the motion, m.
    pub path_length_m: f64,
    /// Orientation to hold (6-DOF arms), world_from_tool.
    pub orientation_world: DMat3,
}

impl TaskReference {
    /// Desired path coordinate, velocity and acceleration at `t_s` (constant speed).
    pub fn path_at(&self, t_s: f64) -> (f64, f64, f64) {
        let duration = if self.path_speed_m_per_s > 0.0 {
            self.path_length_m / self.path_speed_m_per_s
        } else {
            0.0
        };
        let s = (t_s - self.path_start_time_s).clamp(0.0, duration);
        let moving = t_s >= self.path_start_time_s && t_s < self.path_start_time_s + duration;
        (
            self.path_start_m + self.path_speed_m_per_s * s,
            if moving { self.path_speed_m_per_s } else { 0.0 },
            0.0,
        )
    }

    /// True while the reference moves along the path.
    pub fn moving_at(&self, t_s: f64) -> bool {
        self.path_at(t_s).1 != 0.0
    }
}

/// Everything that defines a controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// The force law.
    pub law: ForceLaw,
    /// The inner loop.
    pub inner_loop: InnerLoop,
    /// Gains of the force, lateral and path axes.
    pub gains: TaskGains,
    /// Control rate, Hz.
    pub control_rate_hz: f64,
    /// Contact detection.
    #[serde(default)]
    pub contact: ContactDetectorParams,
}

/// Impedance gains per task axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskGains {
    /// Force direction (its k is the free-space stiffness; the proposed law sets it to 0 at contact).
    pub force: AxisGains,
    /// Lateral direction.
    pub lateral: AxisGains,
    /// Path direction.
    pub path: AxisGains,
    /// Rotation (6-DOF arms only; the same gains about every axis).
    #[serde(default)]
    pub rotation: Option<AxisGains>,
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
    /// Ball centre, world frame, m (nominal kinematics).
    pub tip_world: DVec3,
    /// Ball centre in task coordinates (force, lateral, path), m.
    pub tip_task: DVec3,
    /// Desired task position (wall estimate, lateral, path), m.
    pub desired_task: DVec3,
    /// The integral state gamma * S (N) entering the force law.
    pub integral_term_n: f64,
    /// The inner loop's estimate of the unknown dynamics w (TDE), or the nominal model's h.
    pub w_hat: JointArray,
    /// Commanded joint acceleration, rad/s^2.
    pub qdd_command: JointArray,
}

/// A running controller: configuration, nominal model and the history it needs.
#[derive(Clone, Debug)]
pub struct Controller {
    config: ControllerConfig,
    nominal: Model,
    ws: Workspace,
    tool: ToolMount,
    reference: TaskReference,
    detector: ContactDetector,
    integral_sum_n: f64,
    dt_secs: f64,
    q_prev: JointArray,
    q_prev2: JointArray,
    tau_prev: JointArray,
    steps: u64,
}

impl Controller {
    /// A controller for `nominal` (the model it believes), starting at rest at `q0`.
    pub fn new(
        config: ControllerConfig,
        nominal: Model,
        tool: ToolMount,
        reference: TaskReference,
        q0: &[f64],
    ) -> Self {
        let mut ws = Workspace::new(&nominal);
        // Bumpless start: the first "previous torque" holds the nominal arm against gravity.
        let tau_prev = gravity_torque(&nominal, &mut ws, q0);
        let mut q = [0.0; MAX_DOF];
        q[..q0.len()].copy_from_slice(q0);
        let detector = ContactDetector::new(config.contact.clone());
        let dt_secs = 1.0 / config.control_rate_hz;
        Self {
            config,
            nominal,
            ws,
            tool,
            reference,
            detector,
            integral_sum_n: 0.0,
            dt_secs,
            q_prev: q,
            q_prev2: q,
            tau_prev,
            steps: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The task.
    pub fn reference(&self) -> &TaskReference {
        &self.reference
    }

    /// The reference, to change it between steps (the GUI's f_d and path speed).
    pub(crate) fn reference_mut(&mut self) -> &mut TaskReference {
        &mut self.reference
    }

    /// Control period, s.
    pub fn dt_secs(&self) -> f64 {
        self.dt_secs
    }

    /// Replaces the gains and law parameters (applied from the next step; the state is kept).
    pub fn set_config(&mut self, config: ControllerConfig) {
        self.detector.set_params(config.contact.clone());
        self.config = config;
    }

    /// World position and velocity of the ball centre and the sensor axes, from measured q
    /// and an estimated qd (nominal kinematics equal the true ones: payload and friction do
    /// not move frames).
    fn kinematics(&mut self, q: &[f64], qd: &[f64]) -> (DVec3, DVec3, DMat3, crate::dynamics::FrameJacobian) {
        forward_kinematics(&self.nominal, &mut self.ws, q);
        let x = self.ws.world_from_body[self.tool.body];
        let tip = x.transform_point(self.tool.ball_centre_in_body);
        let jac = frame_jacobian(&self.nominal, &self.ws, self.tool.body, self.tool.ball_centre_in_body);
        let (v, _) = jac.velocity(qd, self.nominal.dof());
        (tip, v, x.rotation * self.tool.body_from_sensor, jac)
    }

    /// One control step at `time_s` from measured joint angles and the sensor's force reading
    /// (force on the tool, sensor axes).
    pub fn step(&mut self, time_s: f64, q: &[f64], force_sensor: DVec3) -> Result<ControlStep, ControlError> {
        let n = self.nominal.dof();
        let dt = self.dt_secs;
        // Joint rates and the previous sample's acceleration by differences, as a real
        // controller would have them (backward differences; zero until there is history).
        let mut qd = [0.0; MAX_DOF];
        let mut qdd_prev = [0.0; MAX_DOF];
        for i in 0..n {
            if self.steps >= 1 {
                qd[i] = (q[i] - self.q_prev[i]) / dt;
            }
            if self.steps >= 2 {
                qdd_prev[i] = (q[i] - 2.0 * self.q_prev[i] + self.q_prev2[i]) / (dt * dt);
            }
        }
        let (tip, tip_vel, world_from_sensor, jac) = self.kinematics(q, &qd);
        let t = self.reference.world_from_task;
        let x = t.mul_transpose_vec3(tip);
        let xd = t.mul_transpose_vec3(tip_vel);
        let force_world = world_from_sensor * force_sensor;
        // The force the environment exerts on the tool points out of the surface, against the
        // force axis: pushing gives a positive f_e.
        let f_e = -t.x_axis.dot(force_world);
        let in_contact = self.detector.update(f_e, dt);

        // Outer loop: desired task acceleration.
        let g = &self.config.gains;
        let r = &self.reference;
        let (path_d, path_v, path_a) = r.path_at(time_s);
        let v_force = self.config.law.force_acceleration(
            &g.force,
            in_contact,
            r.force_desired_n,
            f_e,
            r.wall_estimate_m - x.x,
            -xd.x,
            &mut self.integral_sum_n,
        );
        let v_lateral = outer::position_acceleration(&g.lateral, r.lateral_m, 0.0, 0.0, x.y, xd.y);
        let v_path = outer::position_acceleration(&g.path, path_d, path_v, path_a, x.z, xd.z);
        let v_world = t * DVec3::new(v_force, v_lateral, v_path);

        // Joint acceleration command qdd = J^-1 (V - Jdot qdot).
        let (jdot_lin, jdot_ang) = frame_jdot_qdot(
            &self.nominal,
            &mut self.ws,
            q,
            &qd,
            self.tool.body,
            self.tool.ball_centre_in_body,
        );
        let mut rhs = [0.0; MAX_DOF];
        let mut jm = JointMatrix::zeros(n);
        let a_lin = v_world - jdot_lin;
        if n == 3 {
            for c in 0..3 {
                for row in 0..3 {
                    jm.set(row, c, jac.linear[c][row]);
                }
            }
            rhs[..3].copy_from_slice(&a_lin.to_array());
        } else {
            // Six joints: hold the orientation with a rotational impedance.
            let rot_gains = g.rotation.unwrap_or(AxisGains { m: 1.0, b: 0.0, k: 0.0 });
            let r_now = self.ws.world_from_body[self.tool.body].rotation * self.tool.body_from_sensor;
            let err = DQuat::from_mat3(&(r.orientation_world * r_now.transpose())).normalize();
            let err = if err.w < 0.0 { -err } else { err };
            let e_rot = err.to_scaled_axis();
            let (_, omega) = jac.velocity(&qd, n);
            let a_ang = (e_rot * rot_gains.k - omega * rot_gains.b) / rot_gains.m - jdot_ang;
            for c in 0..n {
                for row in 0..3 {
                    jm.set(row, c, jac.linear[c][row]);
                    jm.set(row + 3, c, jac.angular[c][row]);
                }
            }
            rhs[..3].copy_from_slice(&a_lin.to_array());
            rhs[3..6].copy_from_slice(&a_ang.to_array());
        }
        if jm.solve_in_place(&mut rhs[..n]).is_none() {
            return Err(ControlError::SingularJacobian { time_s });
        }
        let qdd_cmd = rhs;

        // Inner loop: torques.
        let (tau, w_hat) = match self.config.inner_loop {
            InnerLoop::Tde { alpha } => inner::tde(alpha, &qdd_cmd, &self.tau_prev, &qdd_prev, n),
            InnerLoop::ComputedTorque => {
                let f_on_tool = force_world;
                inner::computed_torque(&self.nominal, &mut self.ws, q, &qd, &qdd_cmd, &jac, f_on_tool)
            }
        };
        self.q_prev2 = self.q_prev;
        self.q_prev[..n].copy_from_slice(&q[..n]);
        self.tau_prev = tau;
        self.steps += 1;
        Ok(ControlStep {
            tau,
            force_n: f_e,
            in_contact,
            tip_world: tip,
            tip_task: x,
            desired_task: DVec3::new(r.wall_estimate_m, r.lateral_m, path_d),
            integral_term_n: self.config.law.integral_term(self.integral_sum_n),
            w_hat,
            qdd_command: qdd_cmd,
        })
    }
}
