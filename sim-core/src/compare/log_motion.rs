//! The scenario made to follow a log's motion (`forcelab compare`'s default): the log's first
//! joint angles as the start pose, and the path's timing (when the motion starts, its speed,
//! on a straight path its length) fitted to the tool's travel along the scenario's path in the
//! log. The force direction is the controller's own: the simulation presses as the scenario's
//! controller does, the motion along the part is the log's.
//!
//! The tool's path coordinate comes from the log's angles through the arm's kinematics: along
//! the straight path's direction, or the arc length of the nearest point of a surface path. The
//! plan is a constant speed: the least-squares line through the samples between 10 % and 90 %
//! of the tool's travel (a scenario's plan is a constant speed, with the acceleration limit of
//! its surface path);
//! how far the log's coordinate is from that plan is reported (`plan_rms_m`), so that a motion
//! the plan does not describe shows.

use serde::Serialize;

use crate::dynamics::{DynamicsWorkspace, forward_kinematics};
use crate::linalg::MAX_DOF;
use crate::measured::MeasuredLog;
use crate::scenario::LoadedScenario;
use crate::sim::SimModel;

/// A travel shorter than this is no motion along the path, m.
const NO_TRAVEL_M: f64 = 1e-3;

/// The log's motion as a scenario's start pose and path plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogMotion {
    /// The log's first joint angles, rad (m for a prismatic joint).
    pub start_q_rad: Vec<f64>,
    /// When the motion along the path starts, s after the log's first sample.
    pub start_time_s: f64,
    /// Its speed, m/s (the scenario's where the log does not travel).
    pub speed_m_per_s: f64,
    /// How far the tool travels along the path, m.
    pub travel_m: f64,
    /// The log's span, s.
    pub duration_s: f64,
    /// RMS of the log's path coordinate against the plan's, m.
    pub plan_rms_m: f64,
    /// Whether the path is a surface path (its length is its own: the travel is not written).
    pub surface_path: bool,
}

/// The tool's coordinate along `model`'s path at joint angles `q`: along the straight path's
/// direction, or the arc length of the nearest point of the surface path (searched within
/// 5 cm of `hint`, the whole path where `hint` is None).
fn path_coordinate(model: &SimModel, ws: &mut DynamicsWorkspace, q: &[f64], hint: Option<f64>) -> f64 {
    let arm = &model.plant.model;
    forward_kinematics(arm, ws, q);
    let tool = model.tool();
    let centre = ws.world_from_body[tool.body].transform_point(tool.ball_centre_in_body);
    match model.controller.surface_path.as_deref() {
        None => model.environment.surface.path_direction_world().dot(centre),
        Some(path) => path.arc_length_nearest(centre, hint),
    }
}

/// The log's motion for `model`'s scenario. Refused: a log that travels backwards along the
/// path (the scenario's path runs the other way).
pub fn log_motion(model: &SimModel, log: &MeasuredLog) -> Result<LogMotion, String> {
    let n = model.plant.model.dof();
    if log.is_empty() {
        return Err("the log has no samples".to_string());
    }
    let mut ws = DynamicsWorkspace::new(&model.plant.model);
    let mut q = [0.0; MAX_DOF];
    let mut coordinate = Vec::with_capacity(log.len());
    let mut hint = None;
    for k in 0..log.len() {
        log.q_at(k, &mut q[..n]);
        let s = path_coordinate(model, &mut ws, &q[..n], hint);
        hint = Some(s);
        coordinate.push(s);
    }
    log.q_at(0, &mut q[..n]);
    let time: Vec<f64> = log.time_s.iter().map(|t| t - log.time_s[0]).collect();
    // The run covers the log's last sample.
    let duration_s = time[time.len() - 1] + log.mean_period_s();
    let s0 = coordinate[0];
    let travel = coordinate[coordinate.len() - 1] - s0;
    let surface_path = model.controller.surface_path.is_some();
    let scenario_speed = model.scenario_params().control.path_speed_m_per_s;
    if travel < -NO_TRAVEL_M {
        return Err(format!(
            "the log's tool travels {:.4} m against the scenario's path direction (its path coordinate goes from {s0:.4} to {:.4} m): the scenario's path runs the other way",
            -travel,
            s0 + travel
        ));
    }
    let (start_time_s, speed_m_per_s, travel_m) = if travel < NO_TRAVEL_M {
        (duration_s, scenario_speed, 0.0)
    } else {
        let (t0, speed) = straight_line(&time, &coordinate, s0, travel, scenario_speed);
        (t0, speed, travel)
    };
    // The plan's path coordinate at `t` for a start time and a speed: a straight path's constant
    // speed over the travel, a surface path's own profile (its stops and acceleration limit).
    let plan_at = |start_time_s: f64, speed: f64, t: f64| {
        if travel_m == 0.0 {
            s0
        } else if surface_path {
            let plan = crate::control::PathPlan {
                start_time_s,
                ..model.path
            };
            plan.motion(speed, t, model.controller.stops()).0
        } else {
            s0 + speed * (t - start_time_s).clamp(0.0, travel_m / speed)
        }
    };
    let cost = |(t0, v): (f64, f64)| -> f64 {
        if v <= 0.0 || !t0.is_finite() {
            return f64::INFINITY;
        }
        time.iter()
            .zip(&coordinate)
            .map(|(t, s)| (s - plan_at(t0, v, *t)).powi(2))
            .sum()
    };
    // A surface path rests at its vertices: the line's speed is the mean, not the plan's; its
    // start time and speed are searched against the plan's own profile instead.
    let (start_time_s, speed_m_per_s) = if surface_path && travel_m > 0.0 {
        nelder_mead_2d(&cost, (start_time_s, speed_m_per_s))
    } else {
        (start_time_s, speed_m_per_s)
    };
    let sum = cost((start_time_s, speed_m_per_s));
    Ok(LogMotion {
        start_q_rad: q[..n].to_vec(),
        start_time_s,
        speed_m_per_s,
        travel_m,
        duration_s,
        plan_rms_m: (sum / time.len() as f64).sqrt(),
        surface_path,
    })
}

/// The least-squares line through the samples between 10 % and 90 % of the tool's travel
/// `travel` from `s0`: where it leaves `s0` (not before the log starts) and its speed (the
/// scenario's where the line does not rise).
fn straight_line(time: &[f64], coordinate: &[f64], s0: f64, travel: f64, scenario_speed: f64) -> (f64, f64) {
    let crossing = |fraction: f64| coordinate.iter().position(|s| s - s0 >= fraction * travel).unwrap_or(0);
    let (a, b) = (crossing(0.1), crossing(0.9));
    let (t, c) = (&time[a..=b.max(a)], &coordinate[a..=b.max(a)]);
    let m = t.len() as f64;
    let (t_mean, s_mean) = (t.iter().sum::<f64>() / m, c.iter().sum::<f64>() / m);
    let (mut stt, mut sts) = (0.0, 0.0);
    for (ti, si) in t.iter().zip(c) {
        stt += (ti - t_mean).powi(2);
        sts += (ti - t_mean) * (si - s_mean);
    }
    let speed = if stt > 0.0 && sts > 0.0 {
        sts / stt
    } else {
        scenario_speed
    };
    ((t_mean - (s_mean - s0) / speed).max(0.0), speed)
}

/// The minimum of `cost` over (start time, speed) by Nelder-Mead from `start` (steps of 0.2 s
/// and a fifth of the speed; 200 evaluations at most, or until the simplex is within 1e-5 s and
/// 1e-6 of the speed).
fn nelder_mead_2d(cost: &dyn Fn((f64, f64)) -> f64, start: (f64, f64)) -> (f64, f64) {
    let mut simplex = [start, (start.0 + 0.2, start.1), (start.0, start.1 * 1.2)].map(|p| (p, cost(p)));
    let mut evaluations = 3;
    let point = |a: (f64, f64), b: (f64, f64), f: f64| (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
    while evaluations < 200 {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].0, simplex[2].0);
        let spread = simplex
            .iter()
            .map(|(p, _)| ((p.0 - best.0).abs(), (p.1 - best.1).abs() / best.1.abs().max(1e-12)));
        if spread.clone().all(|(dt, dv)| dt < 1e-5 && dv < 1e-6) {
            break;
        }
        let centre = point(simplex[0].0, simplex[1].0, 0.5);
        let reflected = point(centre, worst, -1.0);
        let r = cost(reflected);
        evaluations += 1;
        if r < simplex[0].1 {
            let expanded = point(centre, worst, -2.0);
            let e = cost(expanded);
            evaluations += 1;
            simplex[2] = if e < r { (expanded, e) } else { (reflected, r) };
        } else if r < simplex[1].1 {
            simplex[2] = (reflected, r);
        } else {
            let contracted = point(centre, worst, 0.5);
            let c = cost(contracted);
            evaluations += 1;
            if c < simplex[2].1 {
                simplex[2] = (contracted, c);
            } else {
                // Shrink towards the best.
                for k in 1..3 {
                    let p = point(best, simplex[k].0, 0.5);
                    simplex[k] = (p, cost(p));
                    evaluations += 1;
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0].0
}

/// `loaded` with the log's motion written in: the start pose (on a surface path the tool
/// starts where the log's does, turned as the path's start wants), the path's start time and
/// speed, a straight path's length, the run as long as the log. Its text (which a recording
/// keeps) is the file's, with a comment block at the end saying what was changed.
pub fn following(loaded: &LoadedScenario, model: &SimModel, motion: &LogMotion) -> LoadedScenario {
    let mut out = loaded.clone();
    let s = &mut out.scenario;
    s.robot.initial_q_rad = motion.start_q_rad.clone();
    s.robot.initial_tip_m = if motion.surface_path {
        let mut ws = DynamicsWorkspace::new(&model.plant.model);
        forward_kinematics(&model.plant.model, &mut ws, &motion.start_q_rad);
        let tool = model.tool();
        Some(
            ws.world_from_body[tool.body]
                .transform_point(tool.ball_centre_in_body)
                .to_array(),
        )
    } else {
        None
    };
    s.task.path.start_time_s = motion.start_time_s;
    s.task.path.speed_m_per_s = motion.speed_m_per_s;
    if !motion.surface_path {
        s.task.path.length_m = Some(motion.travel_m);
    }
    s.duration_s = motion.duration_s;
    out.text.push_str(&format!(
        "\n# forcelab compare made this scenario follow the log's motion:\n#   robot.initial_q_rad = {:?}\n#   task.path: start_time_s = {}, speed_m_per_s = {}{}\n#   duration_s = {}\n",
        motion.start_q_rad,
        motion.start_time_s,
        motion.speed_m_per_s,
        if motion.surface_path {
            String::new()
        } else {
            format!(", length_m = {}", motion.travel_m)
        },
        motion.duration_s
    ));
    out
}

#[cfg(test)]
mod tests {
    // Test code: a failed unwrap is a test failure with its location.
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    /// A 4-s run of the shipped table scenario whose path starts at 1 s, read back as a log.
    fn sliding_log() -> (LoadedScenario, std::sync::Arc<SimModel>, MeasuredLog) {
        let text = include_str!("../../../assets/scenarios/puma-flat-surface.toml")
            .replace("duration_s = 30.0", "duration_s = 4.0")
            .replace("start_time_s = 5.0", "start_time_s = 1.0");
        let loaded = crate::scenario::load_str(&text, "sliding.toml", std::path::Path::new(".")).unwrap();
        let (model, log, _) = crate::fit::tests::log_of(loaded.clone());
        (loaded, model, log)
    }

    #[test]
    fn the_plan_is_the_logs_and_a_backwards_log_is_refused() {
        let (loaded, model, mut log) = sliding_log();
        let motion = log_motion(&model, &log).unwrap();
        assert!((motion.start_time_s - 1.0).abs() < 5e-3, "{motion:?}");
        assert!((motion.speed_m_per_s / 0.0166667 - 1.0).abs() < 2e-3, "{motion:?}");
        // About 3 s of travel at the plan's speed, less the tool's lag behind it.
        assert!((motion.travel_m - 0.05).abs() < 2e-3, "{motion:?}");
        // The approach's transient (the touch at 0.18 s) moves the tool along the path too:
        // 0.1 mm RMS from the plan.
        assert!(motion.plan_rms_m < 2e-4 && !motion.surface_path, "{motion:?}");
        assert!((motion.duration_s - 4.0).abs() < 1e-9, "{motion:?}");
        let follow = following(&loaded, &model, &motion);
        let s = &follow.scenario;
        assert_eq!(s.robot.initial_q_rad, motion.start_q_rad);
        assert_eq!(s.task.path.length_m, Some(motion.travel_m));
        assert!(
            follow
                .text
                .contains("# forcelab compare made this scenario follow the log's motion")
        );
        // The log's first angles are the scenario's start pose.
        let q0: Vec<f64> = model.q0[..model.plant.model.dof()].to_vec();
        for (a, b) in motion.start_q_rad.iter().zip(&q0) {
            assert!((a - b).abs() < 1e-12, "{a} against {b}");
        }
        // The same angles played backwards run the path the other way.
        for q in log.q.iter_mut() {
            q.reverse();
        }
        let e = log_motion(&model, &log).unwrap_err();
        assert!(e.contains("against the scenario's path direction"), "{e}");
    }
}
