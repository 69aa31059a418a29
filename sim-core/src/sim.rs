//! The simulation: a scenario turned into a true plant, an environment, a sensor and a
//! controller, advanced one control period at a time (the torque held over the physics
//! substeps: a zero-order hold), recording a trace row per control step.

use glam::{DMat3, DVec3};
use serde::Serialize;

use crate::contact::{ContactResult, Environment, ForceSensor, Surface, check_reachable};
use crate::control::{ControlError, ControlStep, Controller, ForceLaw, InnerLoop, TaskReference, ToolMount};
use crate::dynamics::{ExternalForce, Workspace, crba, forward_kinematics, frame_jacobian, point_velocity};
use crate::linalg::{JointArray, MAX_DOF};
use crate::metrics::{Metrics, compute};
use crate::model::{Model, ModelOptions};
use crate::plant::{Integrator, JointFriction, Plant, PlantState};
use crate::scenario::{LoadedScenario, ScenarioError};
use crate::spatial::RigidInertia;
use crate::stability::{ForceLoop, InnerModel, tde_alpha_bound};
use crate::trace::{Trace, TraceRow};

/// The run stopped because the simulation diverged or the controller failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the run stopped at t = {time_s:.4} s: {what}. Likely cause: {likely_cause}")]
pub struct SimError {
    /// When.
    pub time_s: f64,
    /// What happened.
    pub what: String,
    /// The most likely reason, from the stability analysis.
    pub likely_cause: String,
}

/// Stability facts computed when the simulation is built.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StabilitySummary {
    /// Control period lambda, s.
    pub dt_secs: f64,
    /// Force-axis target inertia and damping.
    pub m: f64,
    /// Force-axis damping.
    pub b: f64,
    /// The per-sample integral gain (0 when none).
    pub gamma: f64,
    /// Continuous-time bound on gamma, `lambda b / m`.
    pub gamma_bound_continuous: f64,
    /// Per environment stiffness of the schedule: (k_e, discrete bound on gamma, discrete
    /// spectral radius at the scenario's gamma).
    pub per_stiffness: Vec<StiffnessCase>,
    /// TDE alpha (None with computed torque).
    pub alpha: Option<f64>,
    /// 2 lambda_min of the true inertia where the path starts on the surface.
    pub alpha_bound_at_start: f64,
    /// Effective inertia along the force axis there, `1 / (u^T J D^-1 J^T u)`, kg.
    pub effective_inertia_kg: f64,
    /// TDE's alpha seen along the force axis, `alpha |J^-1 u|^2`, kg (None with computed torque).
    pub alpha_task_kg: Option<f64>,
    /// The inner-loop model used for the discrete bounds.
    pub inner_model: InnerModel,
    /// Joint speeds of the path motion at the analysed pose, rad/s (for the friction
    /// linearisation).
    pub joint_path_speed_rad_per_s: Vec<f64>,
    /// Where along the path this (worst) pose lies, m from the start.
    pub path_position_m: f64,
    /// The analysis at every sampled pose along the path.
    pub along_path: Vec<PathSample>,
}

/// The force loop at one pose along the path.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathSample {
    /// Distance along the path, m.
    pub path_position_m: f64,
    /// Smallest discrete gamma bound over the stiffness schedule (None: unstable without it).
    pub gamma_bound_discrete: Option<f64>,
    /// 2 lambda_min of the true inertia, kg m^2.
    pub alpha_bound: f64,
    /// Linearised joint friction along the force axis, N s/m.
    pub friction_damping_n_s_per_m: f64,
}

/// The discrete force loop at one environment stiffness.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StiffnessCase {
    /// k_e, N/m.
    pub stiffness_n_per_m: f64,
    /// Discrete bound on gamma (None: unstable even without the integral).
    pub gamma_bound_discrete: Option<f64>,
    /// Spectral radius of the discrete loop at the scenario's gamma.
    pub spectral_radius: f64,
    /// Continuous characteristic polynomial m s^3 + b s^2 + k_e s + k_e gamma / lambda.
    pub continuous_polynomial: [f64; 4],
    /// Its roots, 1/s.
    pub continuous_poles: Vec<crate::stability::Complex>,
}

/// A running simulation. Cloning it snapshots the whole state (the GUI branches runs so).
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The scenario it was built from.
    pub loaded: LoadedScenario,
    /// The model the controller believes.
    pub nominal: Model,
    /// The true plant.
    pub plant: Plant,
    /// Surface and contact law.
    pub environment: Environment,
    sensor: ForceSensor,
    /// The controller.
    pub controller: Controller,
    /// The true state.
    pub state: PlantState,
    ws: Workspace,
    ws_tool: Workspace,
    /// Where the tool is.
    pub tool: ToolMount,
    physics_dt_secs: f64,
    substeps: u32,
    integrator: Integrator,
    runaway_force_n: f64,
    control_steps_done: u64,
    control_steps_total: u64,
    /// Everything recorded so far (kept when a run stops early).
    pub trace: Trace,
    last_reaction: ContactResult,
    last_control: ControlStep,
}

fn model_error(loaded: &LoadedScenario, field: &str, e: impl std::fmt::Display) -> ScenarioError {
    loaded.invalid(field, e.to_string())
}

impl Simulation {
    /// Builds everything the scenario describes; every error names the scenario field.
    pub fn new(loaded: LoadedScenario) -> Result<Self, ScenarioError> {
        let s = &loaded.scenario;
        let desc = if s.robot.urdf == "builtin:puma560" {
            crate::urdf::load_urdf_str(crate::puma560::URDF_TEXT, "builtin:puma560")
        } else {
            crate::urdf::load_urdf_file(&loaded.base_dir.join(&s.robot.urdf))
        }
        .map_err(|e| model_error(&loaded, "robot.urdf", e))?;
        let options = ModelOptions {
            locked_joints: s.robot.locked_joints.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            rotor_inertia: s.robot.rotor_inertia,
            ..ModelOptions::default()
        };
        let nominal =
            Model::from_description(&desc, &options).map_err(|e| model_error(&loaded, "robot.locked_joints", e))?;
        let n = nominal.dof();
        let mut true_model = nominal.clone();
        if let Some(p) = &s.plant.payload {
            let inertia = RigidInertia {
                mass_kg: p.mass_kg,
                com: DVec3::from_array(p.com_m),
                inertia_about_com: DMat3::from_diagonal(DVec3::from_array(p.inertia_kg_m2)),
            };
            true_model = true_model
                .with_payload(&p.link, &inertia)
                .map_err(|e| model_error(&loaded, "plant.payload.link", e))?;
        }
        let mut plant = Plant::frictionless(true_model);
        if let Some(f) = &s.plant.friction {
            plant = plant.with_uniform_friction(JointFriction::symmetric(f.coulomb_n_m, f.viscous_n_m_s_per_rad));
        }
        if s.plant.drive_friction {
            plant = plant.with_drive_friction();
        }
        if let Some(w) = s.plant.friction_smoothing_rad_per_s {
            plant.friction_smoothing_rad_per_s = w;
        }

        let Some(link) = nominal.link(&s.robot.tool_link) else {
            return Err(loaded.invalid(
                "robot.tool_link",
                format!("no link '{}' in the robot", s.robot.tool_link),
            ));
        };
        let Some(body) = link.body else {
            return Err(loaded.invalid(
                "robot.tool_link",
                format!("link '{}' is fixed to the base", s.robot.tool_link),
            ));
        };
        let tool = ToolMount {
            body,
            ball_centre_in_body: link
                .body_from_link
                .transform_point(DVec3::from_array(s.robot.tool_offset_m)),
            body_from_sensor: link.body_from_link.rotation,
        };

        if s.robot.initial_q_rad.len() != n {
            return Err(loaded.invalid(
                "robot.initial_q_rad",
                format!(
                    "{} angles given, the model has {n} moving joints ({})",
                    s.robot.initial_q_rad.len(),
                    nominal
                        .joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let mut ws = Workspace::new(&nominal);
        let q0 = match s.robot.initial_tip_m {
            Some(tip) => {
                forward_kinematics(&nominal, &mut ws, &s.robot.initial_q_rad);
                let orientation = ws.world_from_body[body].rotation;
                crate::ik::solve(
                    &nominal,
                    body,
                    tool.ball_centre_in_body,
                    DVec3::from_array(tip),
                    Some(orientation),
                    &s.robot.initial_q_rad,
                )
                .map_err(|e| loaded.invalid("robot.initial_tip_m", e))?
            }
            None => {
                let mut q = [0.0; MAX_DOF];
                q[..n].copy_from_slice(&s.robot.initial_q_rad);
                q
            }
        };
        for (i, j) in nominal.joints.iter().enumerate() {
            if q0[i] < j.lower_rad || q0[i] > j.upper_rad {
                return Err(loaded.invalid(
                    "robot.initial_q_rad",
                    format!(
                        "joint '{}' starts at {:.4} rad, outside its limits [{:.4}, {:.4}]",
                        j.name, q0[i], j.lower_rad, j.upper_rad
                    ),
                ));
            }
        }

        let env_err = |e: crate::contact::EnvironmentError| {
            loaded.invalid(&e.field, format!("{} is not valid: expected {}", e.value, e.expected))
        };
        let surface = Surface::new(
            s.environment.surface.clone(),
            s.environment.placement.clone(),
            s.robot.tool_radius_m,
            "environment",
        )
        .map_err(env_err)?;
        let reach = nominal
            .joints
            .iter()
            .skip(1)
            .map(|j| j.parent_from_joint.translation.length())
            .sum::<f64>()
            + tool.ball_centre_in_body.length();
        check_reachable(
            &surface,
            nominal.joints[0].parent_from_joint.translation,
            reach,
            "environment.placement",
        )
        .map_err(env_err)?;
        let environment = Environment::new(
            surface,
            s.environment.contact.clone(),
            s.robot.tool_radius_m,
            "environment.contact",
        )
        .map_err(env_err)?;
        let sensor = ForceSensor::new(s.sensor.clone(), s.seed, "sensor").map_err(env_err)?;

        // The task frame from the surface the controller is told about (its nominal plane).
        let u = -environment.surface.nominal_normal_world();
        let path = environment.surface.path_direction_world();
        let lateral = path.cross(u);
        let world_from_task = DMat3::from_cols(u, lateral, path);
        forward_kinematics(&nominal, &mut ws, &q0);
        let tip0 = ws.world_from_body[body].transform_point(tool.ball_centre_in_body);
        let surface_origin = DVec3::from_array(s.environment.placement.origin_m);
        let reference = TaskReference {
            world_from_task,
            wall_estimate_m: u.dot(surface_origin) - s.robot.tool_radius_m + s.task.wall_estimate_offset_m,
            force_desired_n: s.task.force_desired_n,
            lateral_m: lateral.dot(tip0),
            path_start_m: path.dot(tip0),
            path_start_time_s: s.task.path.start_time_s,
            path_speed_m_per_s: s.task.path.speed_m_per_s,
            path_length_m: s.task.path.length_m,
            orientation_world: ws.world_from_body[body].rotation * tool.body_from_sensor,
        };
        let controller = Controller::new(s.controller.clone(), nominal.clone(), tool, reference, &q0[..n]);

        let control_dt = 1.0 / s.controller.control_rate_hz;
        let substeps = (s.simulation.physics_rate_hz / s.controller.control_rate_hz).round() as u32;
        let physics_dt_secs = control_dt / f64::from(substeps);
        plant
            .check_step(&mut ws, &q0, physics_dt_secs)
            .map_err(|e| loaded.invalid("simulation.physics_rate_hz", e))?;
        let control_steps_total = (s.duration_s * s.controller.control_rate_hz).round() as u64;
        let runaway_force_n = s
            .simulation
            .runaway_force_n
            .unwrap_or((100.0 * s.task.force_desired_n).max(2000.0));
        let ws_tool = Workspace::new(&plant.model);
        let ws_plant = Workspace::new(&plant.model);
        Ok(Self {
            nominal,
            sensor,
            controller,
            state: PlantState::at_rest(&q0[..n]),
            ws: ws_plant,
            ws_tool,
            tool,
            physics_dt_secs,
            substeps,
            integrator: s.simulation.integrator,
            runaway_force_n,
            control_steps_done: 0,
            control_steps_total,
            trace: Trace {
                rows: Vec::with_capacity(control_steps_total as usize + 1),
                dof: n,
            },
            last_reaction: ContactResult::default(),
            last_control: ControlStep::default(),
            environment,
            plant,
            loaded,
        })
    }

    /// Physics steps per control step.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Control steps in the whole run.
    pub fn control_steps_total(&self) -> u64 {
        self.control_steps_total
    }

    /// Control steps done.
    pub fn control_steps_done(&self) -> u64 {
        self.control_steps_done
    }

    /// True once the scenario's duration is simulated.
    pub fn finished(&self) -> bool {
        self.control_steps_done >= self.control_steps_total
    }

    /// The latest controller output.
    pub fn last_control(&self) -> &ControlStep {
        &self.last_control
    }

    /// The latest contact reaction.
    pub fn last_reaction(&self) -> &ContactResult {
        &self.last_reaction
    }

    /// The force sensor's parameters.
    pub fn sensor_params(&self) -> &crate::contact::SensorParams {
        self.sensor.params()
    }

    /// Changes the sensor noise from the next sample on.
    pub fn set_sensor_noise(&mut self, noise_std_n: f64) {
        self.sensor.set_noise_std(noise_std_n);
    }

    /// Ball centre and its velocity for the true state.
    fn tool_state(model: &Model, ws: &mut Workspace, tool: &ToolMount, q: &[f64], qd: &[f64]) -> (DVec3, DVec3, DMat3) {
        forward_kinematics(model, ws, q);
        let x = ws.world_from_body[tool.body];
        let centre = x.transform_point(tool.ball_centre_in_body);
        (
            centre,
            point_velocity(model, ws, tool.body, centre, qd),
            x.rotation * tool.body_from_sensor,
        )
    }

    /// One control period: sense, control, then the physics substeps with the torque held.
    pub fn step(&mut self) -> Result<(), SimError> {
        let n = self.plant.model.dof();
        // Times come from step counts, never from sums of dt, so that events such as a stiffness
        // switch at 3 s fall on the same step whatever the physics rate.
        let rate = self.loaded.scenario.controller.control_rate_hz;
        let t = self.control_steps_done as f64 / rate;
        self.state.time_s = t;
        let control_dt = self.controller.dt_secs();
        let (centre, vel, world_from_sensor) = Self::tool_state(
            &self.plant.model,
            &mut self.ws_tool,
            &self.tool,
            &self.state.q,
            &self.state.qd,
        );
        let reaction = self.environment.reaction(t, centre, vel);
        let measured = self
            .sensor
            .sample(reaction.force_on_robot_world, &world_from_sensor, control_dt);
        let control = self
            .controller
            .step(t, &self.state.q[..n], measured)
            .map_err(|e| match e {
                ControlError::SingularJacobian { time_s } => SimError {
                    time_s,
                    what: e.to_string(),
                    likely_cause: "the path or the initial pose takes the arm through a singularity".into(),
                },
            })?;
        let qd_before = self.state.qd;
        let Self {
            plant,
            ws,
            tool,
            environment,
            state,

            physics_dt_secs,
            integrator,
            ..
        } = self;
        for k in 0..self.substeps {
            let t_sub = t + f64::from(k) / (rate * f64::from(self.substeps));
            let mut ext = |ws: &Workspace, _q: &[f64], qd: &[f64]| -> Option<ExternalForce> {
                let x = ws.world_from_body[tool.body];
                let c = x.transform_point(tool.ball_centre_in_body);
                let v = point_velocity(&plant.model, ws, tool.body, c, qd);
                let r = environment.reaction(t_sub, c, v);
                r.in_contact().then_some(ExternalForce {
                    body: tool.body,
                    point_in_body: tool.ball_centre_in_body,
                    force_world: r.force_on_robot_world,
                    moment_world: r.moment_about_centre_world,
                })
            };
            plant
                .step(ws, state, &control.tau, &mut ext, *physics_dt_secs, *integrator)
                .map_err(|e| SimError {
                    time_s: state.time_s,
                    what: format!("the plant's dynamics failed: {e}"),
                    likely_cause: "the state became non-finite; see the trace before this time".into(),
                })?;
        }
        // The true w = tau - Dbar qdd over the period: what TDE estimates one step late.
        let alpha = match self.controller.config().inner_loop {
            InnerLoop::Tde { alpha } => alpha,
            InnerLoop::ComputedTorque => 0.0,
        };
        let mut w_true = [0.0; MAX_DOF];
        for i in 0..n {
            w_true[i] = control.tau[i] - alpha * (self.state.qd[i] - qd_before[i]) / control_dt;
        }
        let r = self.controller.reference();
        let u = r.world_from_task.x_axis;
        let surface_point = self.environment.surface.surface_point_under(centre);
        let local_x = self.environment.surface.world_to_local(centre).x;
        let mut row = TraceRow {
            time_s: t,
            force_desired_n: r.force_desired_n,
            force_n: control.force_n,
            force_true_n: reaction.normal_force_n,
            in_contact: control.in_contact,
            touching: reaction.in_contact(),
            tip_m: centre.to_array(),
            tip_force_axis_m: u.dot(centre),
            wall_depth_m: u.dot(surface_point) - self.environment.tool_radius_m,
            wall_estimate_m: r.wall_estimate_m,
            path_desired_m: control.desired_task.z,
            path_m: r.world_from_task.z_axis.dot(centre),
            lateral_error_m: control.desired_task.y - r.world_from_task.y_axis.dot(centre),
            integral_n: control.integral_term_n,
            stiffness_n_per_m: self.environment.params.stiffness.stiffness_at(t, local_x),
            ..TraceRow::default()
        };
        row.tau_n_m[..n].copy_from_slice(&control.tau[..n]);
        row.w_hat_n_m[..n].copy_from_slice(&control.w_hat[..n]);
        row.w_true_n_m[..n].copy_from_slice(&w_true[..n]);
        row.q_rad[..n].copy_from_slice(&self.state.q[..n]);
        self.trace.rows.push(row);
        self.last_control = control;
        self.last_reaction = reaction;
        self.control_steps_done += 1;
        self.state.time_s = self.control_steps_done as f64 / rate;
        self.check_divergence()
    }

    fn check_divergence(&self) -> Result<(), SimError> {
        let n = self.plant.model.dof();
        let t = self.state.time_s;
        if let Some(i) = (0..n).find(|&i| !self.state.q[i].is_finite() || !self.state.qd[i].is_finite()) {
            return Err(SimError {
                time_s: t,
                what: format!("joint '{}' state became non-finite", self.plant.model.joints[i].name),
                likely_cause: self.likely_cause(),
            });
        }
        let f = self.last_reaction.normal_force_n;
        if f > self.runaway_force_n {
            return Err(SimError {
                time_s: t,
                what: format!(
                    "runaway contact force {f:.1} N (limit {:.0} N) at the tip {:?}",
                    self.runaway_force_n,
                    self.trace.rows.last().map(|r| r.tip_m)
                ),
                likely_cause: self.likely_cause(),
            });
        }
        for (i, j) in self.plant.model.joints.iter().enumerate() {
            let q = self.state.q[i];
            if q < j.lower_rad || q > j.upper_rad {
                return Err(SimError {
                    time_s: t,
                    what: format!(
                        "joint '{}' reached {q:.4} rad, beyond its limits [{:.4}, {:.4}]",
                        j.name, j.lower_rad, j.upper_rad
                    ),
                    likely_cause: self.likely_cause(),
                });
            }
        }
        Ok(())
    }

    /// The most likely reason for a divergence, from the stability summary.
    pub fn likely_cause(&self) -> String {
        let st = &self.stability();
        if let ForceLaw::Proposed { gamma } = self.controller.config().law {
            for case in &st.per_stiffness {
                match case.gamma_bound_discrete {
                    None => {
                        return format!(
                            "the force loop with this inner loop is unstable at k_e = {} N/m even without the integral (docs/integral-gain.md)",
                            case.stiffness_n_per_m
                        );
                    }
                    Some(bound) if gamma > 0.0 && gamma >= bound => {
                        return format!(
                            "gamma = {gamma} is above the force loop's stability bound {bound:.4} at k_e = {} N/m (docs/integral-gain.md)",
                            case.stiffness_n_per_m
                        );
                    }
                    Some(_) => {}
                }
            }
        }
        if let Some(alpha) = st.alpha
            && alpha >= st.alpha_bound_at_start
        {
            return format!(
                "the TDE constant alpha = {alpha} is above 2 lambda_min(D) = {:.4} kg m^2 of the true arm",
                st.alpha_bound_at_start
            );
        }
        "none of the analysed bounds is violated; check the gains against the environment stiffness and the physics rate".into()
    }

    /// Runs to the end (or to the first error; the trace keeps what was simulated).
    pub fn run(&mut self) -> Result<(), SimError> {
        while !self.finished() {
            self.step()?;
        }
        Ok(())
    }

    /// Metrics of the trace so far.
    pub fn metrics(&self) -> Metrics {
        let r = self.controller.reference().clone();
        compute(&self.trace, &self.loaded.scenario.metrics, |t| r.moving_at(t))
    }

    /// Poses along the desired path with the ball centre touching the true surface, by IK from
    /// the start pose: (distance along the path m, joint angles). Stops early if IK fails.
    pub fn path_poses(&self, samples: usize) -> Vec<(f64, JointArray)> {
        let r = self.controller.reference();
        let model = &self.plant.model;
        let n = model.dof();
        let mut ws = Workspace::new(model);
        let mut q = self.state.q;
        let mut out = Vec::new();
        forward_kinematics(model, &mut ws, &q);
        let orientation = ws.world_from_body[self.tool.body].rotation;
        let count = samples.max(2);
        for k in 0..count {
            let s = r.path_length_m * k as f64 / (count - 1) as f64;
            let nominal = r.world_from_task * DVec3::new(0.0, r.lateral_m, r.path_start_m + s);
            let on_surface = self
                .environment
                .surface
                .surface_point_under(nominal + r.world_from_task.x_axis * 10.0);
            let target = on_surface - r.world_from_task.x_axis * self.environment.tool_radius_m;
            match crate::ik::solve(
                model,
                self.tool.body,
                self.tool.ball_centre_in_body,
                target,
                Some(orientation),
                &q[..n],
            ) {
                Ok(sol) => {
                    q = sol;
                    out.push((s, q));
                }
                Err(_) => break,
            }
        }
        out
    }

    /// 2 lambda_min of the true inertia along the desired path: (path position m, kg m^2).
    pub fn alpha_bound_along_path(&self, samples: usize) -> Vec<(f64, f64)> {
        let mut ws = Workspace::new(&self.plant.model);
        let n = self.plant.model.dof();
        self.path_poses(samples)
            .into_iter()
            .map(|(s, q)| (s, tde_alpha_bound(&crba(&self.plant.model, &mut ws, &q[..n]))))
            .collect()
    }

    /// The stability analysis along the path (11 poses): the summary at the pose with the
    /// smallest gamma bound, with every pose's figures in `along_path`. Costs milliseconds,
    /// so it is computed on request, not when the simulation is built.
    pub fn stability(&self) -> StabilitySummary {
        let u = self.controller.reference().world_from_task.x_axis;
        let mut poses = self.path_poses(11);
        if poses.is_empty() {
            poses.push((0.0, self.state.q));
        }
        let worst_bound = |st: &StabilitySummary| {
            st.per_stiffness
                .iter()
                .map(|c| c.gamma_bound_discrete.unwrap_or(0.0))
                .fold(f64::INFINITY, f64::min)
        };
        let mut along = Vec::new();
        let mut worst: Option<StabilitySummary> = None;
        for (s, q) in poses {
            let mut st = stability_summary(&self.loaded, &self.plant, &self.tool, &q, u);
            st.path_position_m = s;
            let friction = match st.inner_model {
                InnerModel::Tde { damping_n_s_per_m, .. } => damping_n_s_per_m,
                InnerModel::Ideal => 0.0,
            };
            let min_bound = st
                .per_stiffness
                .iter()
                .filter_map(|c| c.gamma_bound_discrete)
                .reduce(f64::min);
            along.push(PathSample {
                path_position_m: s,
                gamma_bound_discrete: if st.per_stiffness.iter().any(|c| c.gamma_bound_discrete.is_none()) {
                    None
                } else {
                    min_bound
                },
                alpha_bound: st.alpha_bound_at_start,
                friction_damping_n_s_per_m: friction,
            });
            if worst.as_ref().is_none_or(|w| worst_bound(&st) < worst_bound(w)) {
                worst = Some(st);
            }
        }
        let mut out =
            worst.unwrap_or_else(|| stability_summary(&self.loaded, &self.plant, &self.tool, &self.state.q, u));
        out.alpha_bound_at_start = along.iter().map(|p| p.alpha_bound).fold(f64::INFINITY, f64::min);
        out.along_path = along;
        out
    }
}

/// The path direction in the world (the surface's local x).
fn world_from_task_path(loaded: &LoadedScenario, u: DVec3) -> DVec3 {
    let d = DVec3::from_array(loaded.scenario.environment.placement.path_direction);
    (d - u * d.dot(u)).normalize_or_zero()
}

fn stability_summary(
    loaded: &LoadedScenario,
    plant: &Plant,
    tool: &ToolMount,
    q0: &JointArray,
    u: DVec3,
) -> StabilitySummary {
    let true_model = &plant.model;
    let friction = &plant.friction;
    let friction_smoothing = plant.friction_smoothing_rad_per_s;
    let s = &loaded.scenario;
    let n = true_model.dof();
    let mut ws = Workspace::new(true_model);
    let d = crba(true_model, &mut ws, &q0[..n]);
    let alpha_bound = tde_alpha_bound(&d);
    // Along the force axis u: the arm's effective inertia 1 / (u^T J D^-1 J^T u), and TDE's
    // alpha seen in task space, alpha |J^-1 u|^2 (the task force of tau = alpha J^-1 a).
    forward_kinematics(true_model, &mut ws, &q0[..n]);
    let jac = frame_jacobian(true_model, &ws, tool.body, tool.ball_centre_in_body);
    let mut jm = crate::linalg::JointMatrix::zeros(n);
    for c in 0..n {
        for r in 0..3 {
            jm.set(r, c, jac.linear[c][r]);
            if n == 6 {
                jm.set(r + 3, c, jac.angular[c][r]);
            }
        }
    }
    let mut jt_u = [0.0; MAX_DOF];
    for i in 0..n {
        jt_u[i] = jac.linear[i].dot(u);
    }
    let mut l = d;
    let d_eff = if l.cholesky_in_place().is_ok() {
        let mut y = jt_u;
        l.cholesky_solve_in_place(&mut y[..n]);
        1.0 / (0..n).map(|i| jt_u[i] * y[i]).sum::<f64>()
    } else {
        f64::NAN
    };
    let mut jinv_u = [0.0; MAX_DOF];
    jinv_u[..3].copy_from_slice(&u.to_array());
    let jinv_norm2 = if (n == 3 || n == 6) && jm.solve_in_place(&mut jinv_u[..n]).is_some() {
        jinv_u[..n].iter().map(|v| v * v).sum::<f64>()
    } else {
        f64::NAN
    };
    let (alpha, alpha_task) = match s.controller.inner_loop {
        InnerLoop::Tde { alpha } => (Some(alpha), Some(alpha * jinv_norm2)),
        InnerLoop::ComputedTorque => (None, None),
    };
    // Friction linearised about the path motion: joints whose path speed lies inside the
    // Coulomb ramp feel its slope as viscous damping.
    let path_dir = world_from_task_path(loaded, u);
    let mut qd_path = [0.0; MAX_DOF];
    qd_path[..3].copy_from_slice(&(path_dir * s.task.path.speed_m_per_s).to_array());
    let joint_speed_known = (n == 3 || n == 6) && jm.solve_in_place(&mut qd_path[..n]).is_some();
    let damping: f64 = (0..n)
        .map(|j| {
            let f = &friction[j];
            let inside = joint_speed_known && qd_path[j].abs() < friction_smoothing;
            let slope = f.viscous_n_m_s_per_rad
                + if inside {
                    f.coulomb_pos_n_m.max(f.coulomb_neg_n_m) / friction_smoothing
                } else {
                    0.0
                };
            slope * jinv_u[j] * jinv_u[j]
        })
        .sum();
    let inner = match alpha_task {
        Some(at) if at.is_finite() && d_eff.is_finite() => InnerModel::Tde {
            effective_inertia_kg: d_eff,
            alpha_task_kg: at,
            damping_n_s_per_m: damping,
        },
        _ => InnerModel::Ideal,
    };
    let gamma = match s.controller.law {
        ForceLaw::Proposed { gamma } => gamma,
        ForceLaw::Conventional => 0.0,
    };
    let g = &s.controller.gains.force;
    let dt = 1.0 / s.controller.control_rate_hz;
    let stiffnesses: Vec<f64> = match &s.environment.contact.stiffness {
        crate::contact::StiffnessSchedule::Constant { stiffness_n_per_m } => vec![*stiffness_n_per_m],
        crate::contact::StiffnessSchedule::PiecewiseTime { segments } => segments.iter().map(|s| s.1).collect(),
        crate::contact::StiffnessSchedule::Regions {
            default_n_per_m,
            regions,
        } => std::iter::once(*default_n_per_m)
            .chain(regions.iter().map(|r| r.stiffness_n_per_m))
            .collect(),
    };
    let per_stiffness = stiffnesses
        .into_iter()
        .map(|k_e| {
            let fl = ForceLoop {
                m: g.m,
                b: g.b,
                stiffness_n_per_m: k_e,
                gamma,
                dt_secs: dt,
                inner,
            };
            StiffnessCase {
                stiffness_n_per_m: k_e,
                gamma_bound_discrete: fl.discrete_gamma_bound(),
                spectral_radius: fl.spectral_radius(),
                continuous_polynomial: fl.continuous_polynomial(),
                continuous_poles: crate::stability::polynomial_roots(&fl.continuous_polynomial()),
            }
        })
        .collect();
    StabilitySummary {
        dt_secs: dt,
        m: g.m,
        b: g.b,
        gamma,
        gamma_bound_continuous: dt * g.b / g.m,
        per_stiffness,
        alpha,
        alpha_bound_at_start: alpha_bound,
        effective_inertia_kg: d_eff,
        alpha_task_kg: alpha_task,
        inner_model: inner,
        joint_path_speed_rad_per_s: qd_path[..n].to_vec(),
        path_position_m: 0.0,
        along_path: Vec::new(),
    }
}
