//! [`SimModel`]: everything about a run that never changes while it runs, built once from a
//! scenario: the controller's nominal model and the true plant, the surface and its placement,
//! the tool, the task geometry, the rates. Runs share it behind an `Arc`; cloning a run never
//! copies it.

use glam::{DMat3, DVec3};

use super::params::Params;
use crate::contact::{Environment, EnvironmentError, SensorParams, Surface, check_reachable};
use crate::control::{
    ControlParams, Controller, InnerLoop, PathPlan, SurfacePath, TaskFrame, TaskSpace, ToolAxis, ToolMount,
};
use crate::dynamics::{DynamicsWorkspace, forward_kinematics};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::{ModelOptions, RobotModel};
use crate::plant::{Integrator, JointFriction, Plant};
use crate::scenario::{LoadedScenario, ScenarioError};
use crate::spatial::RigidInertia;

/// Without `simulation.runaway_force_n`: a force this many times f_d (and at least
/// [`RUNAWAY_FORCE_FLOOR_N`]) stops a run as runaway.
pub const RUNAWAY_FORCE_FACTOR: f64 = 100.0;
/// The smallest default runaway force, N.
pub const RUNAWAY_FORCE_FLOOR_N: f64 = 2000.0;

/// The constant part of a simulation.
#[derive(Debug)]
pub struct SimModel {
    /// The scenario it was built from.
    pub loaded: LoadedScenario,
    /// The true plant (model with payload, friction, rotor inertia).
    pub plant: Plant,
    /// The controller: the nominal model it believes, the tool, the task frame, its rate.
    pub controller: Controller,
    /// Surface and contact law.
    pub environment: Environment,
    /// The force sensor's constant settings (its cut-off; the noise level is a parameter).
    pub sensor: SensorParams,
    /// Where the path motion starts, as the scenario gives it.
    pub path: PathPlan,
    /// Initial joint angles (after IK to the scenario's start point), rad.
    pub q0: JointArray,
    /// Physics steps per control step.
    pub substeps: u32,
    /// Physics step, s.
    pub physics_dt_secs: f64,
    /// The plant's integrator.
    pub integrator: Integrator,
    /// A normal force above this stops the run, N.
    pub runaway_force_n: f64,
    /// Control steps in the whole run.
    pub control_steps_total: u64,
    /// Encoders, computation delay and drive limits between the controller and the plant.
    pub hardware: super::hardware::Hardware,
    /// The scenario's inner loop with TDE's alpha resolved (given, or by
    /// [`crate::control::alpha_rule`] at the start pose when the scenario leaves it out).
    pub inner_loop: InnerLoop,
}

/// The elastic joints' damping ratio when the scenario leaves it out.
pub const DEFAULT_JOINT_DAMPING_RATIO: f64 = 0.05;

fn model_error(loaded: &LoadedScenario, field: &str, e: impl std::fmt::Display) -> ScenarioError {
    loaded.invalid(field, e.to_string())
}

impl SimModel {
    /// Builds everything the scenario describes; every error names the scenario field.
    pub fn new(loaded: LoadedScenario) -> Result<Self, ScenarioError> {
        let s = &loaded.scenario;
        let (nominal, plant) = build_robot(&loaded)?;
        let n = nominal.dof();
        let task_space = TaskSpace::for_arm(n).map_err(|e| model_error(&loaded, "robot.urdf", e))?;
        let tool = build_tool(&loaded, &nominal)?;
        check_joint_count(&loaded, &nominal)?;

        let env_err = |e: EnvironmentError| {
            loaded.invalid(&e.field, format!("{} is not valid: expected {}", e.value, e.expected))
        };
        let environment = build_environment(&loaded, &nominal, &tool).map_err(env_err)?;
        s.sensor.validate("sensor").map_err(env_err)?;
        let surface_path = match &s.task.surface_path {
            Some(spec) => Some(std::sync::Arc::new(
                build_surface_path(&loaded, spec, &nominal, &tool, &environment).map_err(env_err)?,
            )),
            None => None,
        };
        let q0 = initial_pose(&loaded, &nominal, &tool, surface_path.as_deref())?;

        let mut ws = DynamicsWorkspace::new(&nominal);
        forward_kinematics(&nominal, &mut ws, &q0);
        let tip0 = ws.world_from_body[tool.body].transform_point(tool.ball_centre_in_body);
        let orientation_world = ws.world_from_body[tool.body].rotation * tool.body_from_sensor;
        let (frame, path) = task_frame_and_path(s, &environment, surface_path.as_deref(), tip0, orientation_world);
        let inner_loop = resolve_inner_loop(&loaded, &nominal, task_space, &q0, &tool, &frame)?;
        let dt_secs = 1.0 / s.controller.control_rate_hz;
        let substeps = (s.simulation.physics_rate_hz / s.controller.control_rate_hz).round() as u32;
        let physics_dt_secs = dt_secs / f64::from(substeps);
        plant
            .check_step(&mut DynamicsWorkspace::new(&plant.model), &q0, physics_dt_secs)
            .map_err(|e| loaded.invalid("simulation.physics_rate_hz", e))?;
        let control_steps_total = (s.duration_s * s.controller.control_rate_hz).round() as u64;
        let runaway_force_n = s.simulation.runaway_force_n.unwrap_or(
            (RUNAWAY_FORCE_FACTOR * (s.task.force_desired_n + s.task.force_profile.max_offset_n()))
                .max(RUNAWAY_FORCE_FLOOR_N),
        );
        let hardware = super::hardware::Hardware::new(&s.hardware, &plant.model)
            .map_err(|(field, message)| loaded.invalid(&field, message))?;
        // The joint-rate filter's coefficient: exact discretisation of a first-order low-pass.
        let rate_filter = s
            .hardware
            .joint_rate_filter_hz
            .map(|fc| 1.0 - (-dt_secs * std::f64::consts::TAU * fc).exp());
        Ok(Self {
            plant,
            controller: Controller {
                nominal,
                tool,
                frame,
                surface_path,
                task_space,
                dt_secs,
                rate_filter,
            },
            environment,
            sensor: s.sensor,
            path,
            q0,
            substeps,
            physics_dt_secs,
            integrator: s.simulation.integrator,
            runaway_force_n,
            control_steps_total,
            hardware,
            inner_loop,
            loaded,
        })
    }

    /// Moving joints.
    pub fn dof(&self) -> usize {
        self.plant.model.dof()
    }

    /// The tool on the arm.
    pub fn tool(&self) -> &ToolMount {
        &self.controller.tool
    }

    /// Control rate, Hz.
    pub fn control_rate_hz(&self) -> f64 {
        self.loaded.scenario.controller.control_rate_hz
    }

    /// The parameters as the scenario gives them.
    pub fn scenario_params(&self) -> Params {
        let s = &self.loaded.scenario;
        Params {
            control: ControlParams::new(
                &s.controller,
                self.inner_loop,
                s.task.force_desired_n,
                s.task.force_profile,
                s.task.path.speed_m_per_s,
            ),
            stiffness: s.environment.contact.stiffness.clone(),
            sensor_noise_std_n: s.sensor.noise_std_n,
        }
    }
}

/// The nominal model (what the controller believes) and the true plant.
fn build_robot(loaded: &LoadedScenario) -> Result<(RobotModel, Plant), ScenarioError> {
    let s = &loaded.scenario;
    let desc = if let Some(text) = crate::robots::builtin_urdf(&s.robot.urdf) {
        crate::urdf::load_urdf_str(text, &s.robot.urdf)
    } else {
        let package_paths = s
            .robot
            .package_paths
            .iter()
            .map(|(name, dir)| (name.clone(), loaded.base_dir.join(dir)))
            .collect();
        let xacro_args: Vec<(String, String)> =
            s.robot.xacro_args.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        crate::urdf::load_description_file(&loaded.base_dir.join(&s.robot.urdf), package_paths, &xacro_args)
    }
    .map_err(|e| model_error(loaded, "robot.urdf", e))?;
    if s.robot.strict_inertia {
        desc.strict_inertia()
            .map_err(|e| model_error(loaded, "robot.strict_inertia", e))?;
    }
    let options = ModelOptions {
        locked_joints: s.robot.locked_joints.iter().map(|(k, v)| (k.clone(), *v)).collect(),
        rotor_inertia: s.robot.rotor_inertia,
        ..ModelOptions::default()
    };
    let nominal =
        RobotModel::from_description(&desc, &options).map_err(|e| model_error(loaded, "robot.locked_joints", e))?;
    let mut true_model = nominal.clone();
    if let Some(p) = &s.plant.payload {
        let inertia = RigidInertia {
            mass_kg: p.mass_kg,
            com: DVec3::from_array(p.com_m),
            inertia_about_com: DMat3::from_diagonal(DVec3::from_array(p.inertia_kg_m2)),
        };
        true_model = true_model
            .with_payload(&p.link, &inertia)
            .map_err(|e| model_error(loaded, "plant.payload.link", e))?;
    }
    let mut plant = Plant::frictionless(true_model);
    if let Some(f) = &s.plant.friction {
        plant = plant.with_uniform_friction(JointFriction::symmetric(f.coulomb_n_m, f.viscous_n_m_s_per_rad));
    }
    if s.plant.drive_friction {
        plant = plant.with_drive_friction();
    }
    for (i, f) in s.plant.joint_friction.iter().enumerate() {
        let Some(j) = plant.model.joints.iter().position(|j| j.name == f.joint) else {
            let names: Vec<&str> = plant.model.joints.iter().map(|j| j.name.as_str()).collect();
            return Err(loaded.invalid(
                &format!("plant.joint_friction.{i}.joint"),
                format!(
                    "no joint `{}` moves in this arm; its joints are {}",
                    f.joint,
                    names.join(", ")
                ),
            ));
        };
        plant.friction[j] = JointFriction {
            coulomb_pos_n_m: f.coulomb_pos_n_m,
            coulomb_neg_n_m: f.coulomb_neg_n_m,
            viscous_n_m_s_per_rad: f.viscous_n_m_s_per_rad,
        };
    }
    if let Some(w) = s.plant.friction_smoothing_rad_per_s {
        plant.friction_smoothing_rad_per_s = w;
    }
    if let Some(r) = s.plant.stiction_ratio {
        plant.stribeck.static_ratio = r;
    }
    if let Some(v) = s.plant.stribeck_velocity_rad_per_s {
        plant.stribeck.velocity_rad_per_s = v;
    }
    if let Some(k) = &s.plant.joint_stiffness_n_m_per_rad {
        plant = plant
            .with_joint_compliance(k, s.plant.joint_damping_ratio.unwrap_or(DEFAULT_JOINT_DAMPING_RATIO))
            .map_err(|e| loaded.invalid("plant.joint_stiffness_n_m_per_rad", e))?;
    }
    Ok((nominal, plant))
}

/// The tool ball on its link.
fn build_tool(loaded: &LoadedScenario, nominal: &RobotModel) -> Result<ToolMount, ScenarioError> {
    let s = &loaded.scenario;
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
    Ok(ToolMount {
        body,
        ball_centre_in_body: link
            .body_from_link
            .transform_point(DVec3::from_array(s.robot.tool_offset_m)),
        body_from_sensor: link.body_from_link.rotation,
    })
}

/// The initial joint angles: the scenario's, or IK to its start point; within the limits.
fn initial_pose(
    loaded: &LoadedScenario,
    nominal: &RobotModel,
    tool: &ToolMount,
    surface_path: Option<&SurfacePath>,
) -> Result<JointArray, ScenarioError> {
    let s = &loaded.scenario;
    let n = nominal.dof();
    // On a surface path the tool starts over the path's start, turned to its orientation there
    // (unless the scenario places the tip itself).
    let path_start = surface_path.map(|p| {
        let first = &p.samples[0];
        let body = glam::DMat3::from_quat(first.orientation) * tool.body_from_sensor.transpose();
        (first.centre + first.normal * APPROACH_CLEARANCE_M, body)
    });
    let tip = s.robot.initial_tip_m.map(DVec3::from_array).or(path_start.map(|p| p.0));
    let q0 = match tip {
        Some(tip) => {
            let mut ws = DynamicsWorkspace::new(nominal);
            forward_kinematics(nominal, &mut ws, &s.robot.initial_q_rad);
            let orientation = path_start.map_or(ws.world_from_body[tool.body].rotation, |p| p.1);
            let field = if s.robot.initial_tip_m.is_some() {
                "robot.initial_tip_m"
            } else {
                "task.surface_path"
            };
            crate::ik::solve(
                nominal,
                tool.body,
                tool.ball_centre_in_body,
                tip,
                Some(orientation),
                &s.robot.initial_q_rad,
            )
            .map_err(|e| loaded.invalid(field, format!("the arm cannot start over the path: {e}")))?
        }
        None => {
            let mut q = [0.0; MAX_DOF];
            q[..n].copy_from_slice(&s.robot.initial_q_rad);
            q
        }
    };
    for (i, j) in nominal.joints.iter().enumerate() {
        if q0[i] < j.lower || q0[i] > j.upper {
            return Err(loaded.invalid(
                "robot.initial_q_rad",
                format!(
                    "joint '{}' starts at {:.4} rad, outside its limits [{:.4}, {:.4}]",
                    j.name, q0[i], j.lower, j.upper
                ),
            ));
        }
    }
    Ok(q0)
}

/// One initial angle per moving joint.
fn check_joint_count(loaded: &LoadedScenario, nominal: &RobotModel) -> Result<(), ScenarioError> {
    let s = &loaded.scenario;
    let n = nominal.dof();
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
    Ok(())
}

/// How far above the surface (along its normal) the ball starts on a surface path, m.
pub const APPROACH_CLEARANCE_M: f64 = 0.005;

/// The inner loop's settings, its alpha derived from the arm at its start pose where the
/// scenario leaves it out.
fn resolve_inner_loop(
    loaded: &LoadedScenario,
    nominal: &RobotModel,
    task_space: TaskSpace,
    q0: &JointArray,
    tool: &ToolMount,
    frame: &TaskFrame,
) -> Result<InnerLoop, ScenarioError> {
    loaded.scenario.controller.inner_loop.resolve(|| {
        crate::control::alpha_rule(
            nominal,
            task_space,
            q0,
            (tool.body, tool.ball_centre_in_body),
            frame.world_from_task.x_axis,
        )
        .map(|rule| rule.alpha)
        .map_err(|e| {
            loaded.invalid(
                "controller.inner_loop.alpha",
                format!("left out, so derived from the arm at its start pose, but {e}"),
            )
        })
    })
}

/// The task frame from the surface the controller is told about (its nominal plane), or the
/// surface path's frame at its start; and the path along it. `tip0` is the ball's centre and
/// `orientation_world` the sensor's axes at the start pose.
fn task_frame_and_path(
    s: &crate::scenario::Scenario,
    environment: &Environment,
    surface_path: Option<&SurfacePath>,
    tip0: DVec3,
    orientation_world: DMat3,
) -> (TaskFrame, PathPlan) {
    match surface_path {
        None => {
            let u = -environment.surface.nominal_normal_world();
            let path_dir = environment.surface.path_direction_world();
            let lateral = path_dir.cross(u);
            let surface_origin = DVec3::from_array(s.environment.placement.origin_m);
            let frame = TaskFrame {
                world_from_task: DMat3::from_cols(u, lateral, path_dir),
                wall_estimate_m: u.dot(surface_origin) - s.robot.tool_radius_m + s.task.wall_estimate_offset_m,
                lateral_m: lateral.dot(tip0),
                orientation_world,
            };
            let path = PathPlan {
                start_m: path_dir.dot(tip0),
                start_time_s: s.task.path.start_time_s,
                length_m: s.task.path.length_m.unwrap_or(0.0),
                acceleration_m_per_s2: f64::INFINITY,
                from_rest: true,
            };
            (frame, path)
        }
        Some(p) => {
            let start = p.point_at(0.0);
            let t = start.world_from_task;
            let frame = TaskFrame {
                world_from_task: t,
                wall_estimate_m: t.x_axis.dot(start.centre) + p.wall_offset_m,
                lateral_m: t.y_axis.dot(start.centre),
                orientation_world,
            };
            let path = PathPlan {
                start_m: 0.0,
                start_time_s: s.task.path.start_time_s,
                length_m: p.length_m,
                acceleration_m_per_s2: p.acceleration_m_per_s2,
                from_rest: true,
            };
            (frame, path)
        }
    }
}

/// The surface path, projected on the surface, with the tool orientation of the scenario's
/// seed pose as its start.
fn build_surface_path(
    loaded: &LoadedScenario,
    spec: &crate::control::SurfacePathSpec,
    nominal: &RobotModel,
    tool: &ToolMount,
    environment: &Environment,
) -> Result<SurfacePath, EnvironmentError> {
    let s = &loaded.scenario;
    let mut ws = DynamicsWorkspace::new(nominal);
    forward_kinematics(nominal, &mut ws, &s.robot.initial_q_rad);
    let offset = DVec3::from_array(s.robot.tool_offset_m);
    crate::control::build_surface_path(
        spec,
        &environment.surface,
        s.robot.tool_radius_m,
        s.task.wall_estimate_offset_m,
        ToolAxis {
            start_orientation: ws.world_from_body[tool.body].rotation * tool.body_from_sensor,
            // The tool offset is given in the tool link's (the sensor's) axes.
            axis_in_sensor: offset.try_normalize().unwrap_or(DVec3::Z),
        },
    )
}

/// The surface where the arm can reach it, with its contact law.
fn build_environment(
    loaded: &LoadedScenario,
    nominal: &RobotModel,
    tool: &ToolMount,
) -> Result<Environment, EnvironmentError> {
    let s = &loaded.scenario;
    let surface = Surface::new_in(
        s.environment.surface.clone(),
        s.environment.placement.clone(),
        s.robot.tool_radius_m,
        "environment",
        &loaded.base_dir,
    )?;
    // Reach: the link offsets on the path from the tool to the base, plus each prismatic
    // joint's longest stroke; measured from the first moving joint on that path.
    let mut reach = tool.ball_centre_in_body.length();
    let mut shoulder = DVec3::ZERO;
    let mut k = Some(tool.body);
    while let Some(b) = k {
        let tj = &nominal.tree[b];
        let stroke = if tj.prismatic {
            let j = &nominal.joints[tj.coord];
            (tj.multiplier * j.lower + tj.offset)
                .abs()
                .max((tj.multiplier * j.upper + tj.offset).abs())
        } else {
            0.0
        };
        reach += stroke;
        match tj.parent {
            Some(_) => reach += tj.parent_from_joint.translation.length(),
            None => shoulder = tj.parent_from_joint.translation,
        }
        k = tj.parent;
    }
    check_reachable(&surface, shoulder, reach, "environment.placement")?;
    Environment::new(
        surface,
        s.environment.contact.clone(),
        s.robot.tool_radius_m,
        "environment.contact",
    )
}

#[cfg(test)]
mod tests {
    // Test code: a failed unwrap is a test failure with its location.
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    /// `robot.strict_inertia`: a scenario on a URDF whose inertia breaks the triangle
    /// inequality (the UR5e's link 2 made so) builds with the repair and its warning, or, strict,
    /// is refused by the field.
    #[test]
    fn a_strict_scenario_refuses_a_repaired_inertia() {
        let dir = std::env::temp_dir().join(format!("forcelab-strict-inertia-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let urdf = include_str!("../../../assets/ur5e.urdf").replace(
            r#"<inertia ixx="0.0145044" ixy="0" ixz="0" iyy="0.1285418875""#,
            r#"<inertia ixx="0.0145044" ixy="0" ixz="0" iyy="0.01""#,
        );
        std::fs::write(dir.join("vendor.urdf"), urdf).unwrap();
        let text = include_str!("../../../assets/scenarios/ur5e-crack-integral.toml")
            .replace(r#"urdf = "builtin:ur5e""#, r#"urdf = "vendor.urdf""#);
        let lenient = crate::scenario::load_str(&text, "vendor.toml", &dir).unwrap();
        let model = SimModel::new(lenient).unwrap();
        assert_eq!(model.plant.model.load_warnings.len(), 1);
        let strict_text = text.replace("[robot]\n", "[robot]\nstrict_inertia = true\n");
        assert_ne!(strict_text, text);
        let strict = crate::scenario::load_str(&strict_text, "vendor.toml", &dir).unwrap();
        let e = SimModel::new(strict).unwrap_err().to_string();
        assert!(e.contains("robot.strict_inertia") && e.contains("link 'link2'"), "{e}");
    }
}
