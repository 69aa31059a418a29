//! One control period, in its phases: [`sense`] (the true contact, the sensor's reading, the
//! encoders), control (the simulator's controller, or one outside it that read the same
//! [`Sensed`]), then [`actuate`]: the physics substeps with the torque held (a zero-order
//! hold), one trace row, and the divergence checks. `step(&SimModel, &Params, &mut SimData)`:
//! only the data changes.

use glam::{DMat3, DVec3};

use super::{Params, SimData, SimError, SimModel};
use crate::contact::ContactResult;
use crate::contact::SensorParams;
use crate::control::{ControlError, ControlStep};
use crate::dynamics::{DynamicsWorkspace, ExternalForce, forward_kinematics, point_velocity};
use crate::linalg::{JointArray, MAX_DOF};
use crate::trace::TraceRow;

/// Advances `data` by one control period. A divergence's error names its likely cause, from
/// the stability analysis.
pub fn step(model: &SimModel, params: &Params, data: &mut SimData) -> Result<(), SimError> {
    step_unexplained(model, params, data).map_err(|mut e| {
        if e.likely_cause.is_empty() {
            e.likely_cause = super::likely_cause(model, params);
        }
        e
    })
}

/// [`step`] whose divergence errors leave the likely cause empty: the stability analysis's own
/// probes ([`super::small_signal`]) run through this, so that a probe that diverges does not
/// start another analysis.
pub(crate) fn step_unexplained(model: &SimModel, params: &Params, data: &mut SimData) -> Result<(), SimError> {
    step_with(model, params, data, Encoders::AsModelled)
}

/// Whether the controller reads quantised encoders (as the model says) or exact angles (the
/// linearisation: rounding has no derivative).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Encoders {
    AsModelled,
    Exact,
}

/// What the controller reads at the start of a control period, and the true contact then
/// (what the trace records beside it).
#[derive(Clone, Debug)]
pub struct Sensed {
    /// The period's time, s (from the step count).
    pub time_s: f64,
    /// The joint angles as the encoders read them, rad (m for prismatic joints).
    pub q_measured: JointArray,
    /// The true joint angles at the period's start (the trace records them with the period's
    /// time and the force sensed then), rad (m for prismatic joints).
    pub q_true: JointArray,
    /// The wrist sensor's force reading (force on the tool, sensor axes), N.
    pub force_sensor_n: DVec3,
    /// The same reading in world axes (the sensor's true orientation), N: what a log of the
    /// robot records as its measured wrench in the base frame.
    pub force_sensor_world_n: DVec3,
    /// The true ball centre, world, m.
    centre: DVec3,
    /// The true contact.
    reaction: ContactResult,
}

/// Sense: the true tool state and contact, the sensor's reading and the encoders' angles.
pub(crate) fn sense(model: &SimModel, params: &Params, data: &mut SimData, encoders: Encoders) -> Sensed {
    let n = model.dof();
    // Times come from step counts, never from sums of dt, so that events such as a stiffness
    // switch at 3 s fall on the same step whatever the physics rate.
    let t = data.control_steps_done as f64 / model.control_rate_hz();
    data.state.time_s = t;
    let (centre, vel, world_from_sensor) = tool_state(
        &model.plant.model,
        &mut data.ws_tool,
        model.tool(),
        &data.state.q,
        &data.state.qd,
    );
    let reaction = model
        .environment
        .reaction_in(&params.stiffness, t, centre, vel, &mut data.contact_patch);
    let sensor = SensorParams {
        noise_std_n: params.sensor_noise_std_n,
        ..model.sensor
    };
    let force_sensor_n = data.sensor.sample(
        &sensor,
        reaction.force_on_robot_world,
        &world_from_sensor,
        model.controller.dt_secs,
    );
    // With elastic joints the encoders sit on the drive side.
    let (q_encoders, _) = model.plant.encoder_side(&data.state);
    let q_measured = match encoders {
        Encoders::AsModelled => model.hardware.measure(&q_encoders[..n]),
        Encoders::Exact => *q_encoders,
    };
    Sensed {
        time_s: t,
        q_measured,
        q_true: data.state.q,
        force_sensor_n,
        force_sensor_world_n: world_from_sensor * force_sensor_n,
        centre,
        reaction,
    }
}

/// Control: the simulator's own controller on what was sensed.
fn control(model: &SimModel, params: &Params, data: &mut SimData, sensed: &Sensed) -> Result<ControlStep, SimError> {
    let n = model.dof();
    model
        .controller
        .step(
            &params.control,
            &mut data.controller,
            sensed.time_s,
            &sensed.q_measured[..n],
            sensed.force_sensor_n,
        )
        .map_err(|e| match e {
            ControlError::SingularJacobian { time_s } => SimError {
                time_s,
                what: e.to_string(),
                likely_cause: "the path or the initial pose takes the arm through a singularity".into(),
            },
        })
}

/// One control period with the encoders as given.
pub(crate) fn step_with(
    model: &SimModel,
    params: &Params,
    data: &mut SimData,
    encoders: Encoders,
) -> Result<(), SimError> {
    let sensed = sense(model, params, data, encoders);
    let control = control(model, params, data, &sensed)?;
    actuate(model, params, data, sensed, control)
}

/// The rest of a control period after the controller has run (its own, or one outside the
/// simulator that read `sensed`): the torque through the drives, the physics substeps with it
/// held, one trace row, the divergence checks.
pub(crate) fn actuate(
    model: &SimModel,
    params: &Params,
    data: &mut SimData,
    sensed: Sensed,
    control: ControlStep,
) -> Result<(), SimError> {
    let w_true = physics(model, params, data, sensed.time_s, &control)?;
    let row = trace_row(model, params, &sensed, &control);
    // Every value of a row is of the period's start: the angles too (the state has moved on by
    // a period here).
    data.trace
        .push(row, &control.tau, &control.w_hat, &w_true, &sensed.q_true);
    data.last_control = control;
    data.last_reaction = sensed.reaction;
    data.control_steps_done += 1;
    data.state.time_s = data.control_steps_done as f64 / model.control_rate_hz();
    check_divergence(data, model)
}

/// Physics: the drives apply the commanded torque (delay, limits), the plant takes its substeps
/// with it held; returns the true `w = tau - Dbar qdd` over the period (tau the applied torque).
fn physics(
    model: &SimModel,
    params: &Params,
    data: &mut SimData,
    t: f64,
    control: &ControlStep,
) -> Result<JointArray, SimError> {
    let n = model.dof();
    let rate = model.control_rate_hz();
    let tool = model.tool();
    let plant_model = &model.plant.model;
    let environment = &model.environment;
    let tau_applied = model.hardware.actuate(&mut data.tau_queue, &control.tau);
    let qd_before = *model.plant.encoder_side(&data.state).1;
    let patch = &mut data.contact_patch;
    for k in 0..model.substeps {
        let t_sub = t + f64::from(k) / (rate * f64::from(model.substeps));
        let mut ext = |ws: &DynamicsWorkspace, _q: &[f64], qd: &[f64]| -> Option<ExternalForce> {
            let x = ws.world_from_body[tool.body];
            let c = x.transform_point(tool.ball_centre_in_body);
            let v = point_velocity(plant_model, ws, tool.body, c, qd);
            let r = environment.reaction_in(&params.stiffness, t_sub, c, v, patch);
            r.in_contact().then_some(ExternalForce {
                body: tool.body,
                point_in_body: tool.ball_centre_in_body,
                force_world: r.force_on_robot_world,
                moment_world: r.moment_about_centre_world,
            })
        };
        model
            .plant
            .step(
                &mut data.ws,
                &mut data.state,
                &tau_applied,
                &mut ext,
                model.physics_dt_secs,
                model.integrator,
            )
            .map_err(|e| SimError {
                time_s: data.state.time_s,
                what: format!("the plant's dynamics failed: {e}"),
                likely_cause: "the state became non-finite; see the trace before this time".into(),
            })?;
    }
    // The true w = tau - Dbar qdd over the period, tau the torque the drives applied (after any
    // delay and limits): what TDE estimates one step late from the torque it commanded.
    let alpha = params.control.alpha().unwrap_or(0.0);
    let mut w_true = [0.0; MAX_DOF];
    let qd_after = model.plant.encoder_side(&data.state).1;
    for i in 0..n {
        w_true[i] = tau_applied[i] - alpha * (qd_after[i] - qd_before[i]) / model.controller.dt_secs;
    }
    Ok(w_true)
}

/// Record: the trace row of the period, from what was sensed at its start and the control.
fn trace_row(model: &SimModel, params: &Params, sensed: &Sensed, control: &ControlStep) -> TraceRow {
    let (t, centre, reaction) = (sensed.time_s, sensed.centre, &sensed.reaction);
    let environment = &model.environment;
    let frame = &model.controller.frame;
    let task = control.world_from_task;
    let u = task.x_axis;
    let surface = &environment.surface;
    let local = surface.world_to_local(centre);
    let contact = reaction.contacts.iter().next();
    // A mesh answers "the surface under the tip" with a ray cast (microseconds); in contact the
    // contact point is on the surface already.
    let surface_point = match (contact, surface.workpiece()) {
        (Some(c), Some(_)) => c.point_world,
        _ => surface.surface_point_under(centre),
    };
    let normal_world = match contact {
        Some(c) => c.normal_world,
        None => surface
            .point_over(local.x, local.y)
            .map_or(surface.nominal_normal_world(), |(_, n)| {
                surface.world_from_surface.transform_vector(n)
            }),
    };
    let force = reaction.force_on_robot_world;
    let force_tangential_n = (force - normal_world * force.dot(normal_world)).length();
    let (path_m, lateral_error_m, path_distance_m) = match (control.on_path, &model.controller.surface_path) {
        (Some((s_d, c_d)), Some(p)) => (
            s_d + task.z_axis.dot(centre - c_d),
            task.y_axis.dot(c_d - centre),
            p.distance_from_path(centre, s_d),
        ),
        _ => {
            let lateral = control.desired_task.y - frame.world_from_task.y_axis.dot(centre);
            (frame.world_from_task.z_axis.dot(centre), lateral, lateral.abs())
        }
    };
    TraceRow {
        time_s: t,
        force_desired_n: control.force_desired_n,
        force_n: control.force_n,
        force_true_n: reaction.normal_force_n,
        in_contact: control.in_contact,
        touching: reaction.in_contact(),
        tip_m: centre.to_array(),
        tip_force_axis_m: u.dot(centre),
        wall_depth_m: u.dot(surface_point) - environment.tool_radius_m,
        wall_estimate_m: control.desired_task.x,
        path_desired_m: control.desired_task.z,
        path_m,
        lateral_error_m,
        integral_n: control.integral_term_n,
        stiffness_n_per_m: params.stiffness.stiffness_at(t, local.x),
        manipulability_m3: control.manipulability,
        normal_world: normal_world.to_array(),
        force_tangential_n,
        path_distance_m,
        force_sensor_world_n: sensed.force_sensor_world_n.to_array(),
    }
}

/// Ball centre, its velocity and the sensor's axes for the true state.
fn tool_state(
    model: &crate::model::RobotModel,
    ws: &mut DynamicsWorkspace,
    tool: &crate::control::ToolMount,
    q: &[f64],
    qd: &[f64],
) -> (DVec3, DVec3, DMat3) {
    forward_kinematics(model, ws, q);
    let x = ws.world_from_body[tool.body];
    let centre = x.transform_point(tool.ball_centre_in_body);
    (
        centre,
        point_velocity(model, ws, tool.body, centre, qd),
        x.rotation * tool.body_from_sensor,
    )
}

/// A non-finite state, a runaway force or a joint beyond its limits stops the run.
fn check_divergence(data: &SimData, model: &SimModel) -> Result<(), SimError> {
    let n = model.dof();
    let t = data.state.time_s;
    let joints = &model.plant.model.joints;
    // The likely cause is filled in by `step` (empty here: see `step_unexplained`).
    let stop = |what: String| SimError {
        time_s: t,
        what,
        likely_cause: String::new(),
    };
    if let Some(i) = (0..n).find(|&i| !data.state.q[i].is_finite() || !data.state.qd[i].is_finite()) {
        return Err(stop(format!("joint '{}' state became non-finite", joints[i].name)));
    }
    let f = data.last_reaction.normal_force_n;
    if f > model.runaway_force_n {
        let at = data.trace.rows.last().map_or(String::new(), |r| {
            let [x, y, z] = r.tip_m;
            format!(" with the tip at ({x:.4}, {y:.4}, {z:.4}) m")
        });
        return Err(stop(format!(
            "runaway contact force {f:.1} N (limit {:.0} N){at}",
            model.runaway_force_n
        )));
    }
    for (i, j) in joints.iter().enumerate() {
        let q = data.state.q[i];
        if q < j.lower || q > j.upper {
            return Err(stop(format!(
                "joint '{}' reached {q:.4} rad, beyond its limits [{:.4}, {:.4}]",
                j.name, j.lower, j.upper
            )));
        }
    }
    Ok(())
}
