//! Where the tool goes and where the surface goes: the tool link and the joints to lock, and
//! the placement search by inverse kinematics along the path (the rules in the parent module).

use glam::{DMat3, DVec3};

use super::{MIN_MANIPULABILITY_M3, NewTask, PATH_CHECKS};
use crate::control::TaskSpace;
use crate::description::{JointKind, JointType, RobotDescription};
use crate::dynamics::{DynamicsWorkspace, forward_kinematics, frame_jacobian};
use crate::linalg::JointArray;
use crate::model::RobotModel;
use crate::rng::SplitMix64;

fn is_gripper_joint(desc: &RobotDescription, j: usize) -> bool {
    let joint = &desc.joints[j];
    let JointKind::Moving { joint_type, .. } = joint.kind else {
        return false;
    };
    let has = |s: &str, words: &[&str]| {
        let s = s.to_ascii_lowercase();
        words.iter().any(|w| s.contains(w))
    };
    // A link called "gripper_link" is often the wrist's flange (SO-101): only the joint's own
    // name may say gripper; finger and jaw links are grippers whatever the joint is called.
    joint_type == JointType::Prismatic
        || joint.mimic.is_some()
        || desc
            .joints
            .iter()
            .any(|o| o.mimic.as_ref().is_some_and(|m| m.leader == j))
        || has(&joint.name, &["finger", "gripper", "jaw"])
        || has(&desc.links[joint.child].name, &["finger", "jaw"])
}

/// The joints from the root to `link` (description indices, root first).
fn root_path(desc: &RobotDescription, link: usize) -> Vec<usize> {
    let mut path = Vec::new();
    let mut l = link;
    while let Some(j) = desc.joints.iter().position(|j| j.child == l) {
        path.push(j);
        l = desc.joints[j].parent;
    }
    path.reverse();
    path
}

/// The tool link (by the rule above, unless given) and the joints to lock.
pub(super) fn choose_tool(
    desc: &RobotDescription,
    tool_link: Option<&str>,
) -> Result<(usize, Vec<(String, f64)>), String> {
    let tool = match tool_link {
        Some(name) => desc
            .link_index(name)
            .ok_or_else(|| format!("--tool-link {name}: the URDF has no link of that name"))?,
        None => {
            let mut best: Option<(usize, usize, i32, usize)> = None; // (arm joints, -, preference, link)
            for l in 0..desc.links.len() {
                let path = root_path(desc, l);
                if path.iter().any(|&j| is_gripper_joint(desc, j)) {
                    continue;
                }
                let arm = path.iter().filter(|&&j| desc.joints[j].kind.is_moving()).count();
                let name = desc.links[l].name.to_ascii_lowercase();
                let preference = ["tcp", "tool", "eef", "ee", "flange"]
                    .iter()
                    .position(|w| name.contains(w))
                    .map_or(0, |p| 10 - p as i32);
                let key = (arm, path.len(), preference, l);
                let better = match best {
                    None => true,
                    Some((a, _, p, _)) => arm > a || (arm == a && preference > p),
                };
                if better && arm > 0 {
                    best = Some(key);
                }
            }
            best.map(|b| b.3)
                .ok_or_else(|| "the URDF has no moving joint outside its gripper".to_string())?
        }
    };
    let on_path = root_path(desc, tool);
    let mut locks = Vec::new();
    for (j, joint) in desc.joints.iter().enumerate() {
        if let JointKind::Moving { lower, upper, .. } = joint.kind
            && !on_path.contains(&j)
            && joint.mimic.is_none()
        {
            locks.push((joint.name.clone(), 0.0_f64.clamp(lower, upper)));
        }
    }
    Ok((tool, locks))
}

/// The task's geometry for one candidate placement: start point, path direction and surface
/// normal (out of the material, towards the arm), world frame.
pub(super) struct Candidate {
    pub start: DVec3,
    pub path_dir: DVec3,
    pub normal: DVec3,
    pub length_m: f64,
}

/// Inverse kinematics along the path; the smallest manipulability and the start pose, or why
/// not. The tool's x axis is the path direction turned by `yaw_rad` about the tool's z (into
/// the surface): the force controller holds whatever orientation the start pose has, so the
/// turn about the normal is free.
#[allow(clippy::too_many_arguments)] // the tool, the candidate, the seeds and the turn, spelled out
fn check_path(
    model: &RobotModel,
    tool_body: usize,
    tool_point: DVec3,
    body_from_link_rotation: DMat3,
    c: &Candidate,
    seeds: &[JointArray],
    yaw_rad: f64,
) -> Result<(f64, JointArray), String> {
    let n = model.dof();
    let task = TaskSpace::for_arm(n).map_err(|e| e.to_string())?;
    // Tool z into the surface, x along the path turned by the yaw (6+ joints); a position task
    // ignores it.
    let z = -c.normal;
    let x = glam::DQuat::from_axis_angle(z, yaw_rad) * c.path_dir;
    let link_orientation = DMat3::from_cols(x, z.cross(x), z);
    // The IK holds the body's frame; the tool link sits in it at `body_from_link`.
    let orientation = link_orientation * body_from_link_rotation.transpose();
    let mut last_error = String::from("no seed");
    for seed in seeds {
        let mut q = *seed;
        let mut worst = f64::INFINITY;
        let mut start_q = None;
        let mut ok = true;
        for k in 0..PATH_CHECKS {
            let s = k as f64 / (PATH_CHECKS - 1) as f64;
            let target = c.start + c.path_dir * (s * c.length_m);
            match crate::ik::solve(model, tool_body, tool_point, target, Some(orientation), &q[..n]) {
                Ok(sol) => q = sol,
                Err(e) => {
                    last_error = e;
                    ok = false;
                    break;
                }
            }
            if let Some(j) = (0..n).find(|&i| {
                let jt = &model.joints[i];
                let margin = if jt.upper.is_finite() && jt.lower.is_finite() {
                    0.05 * (jt.upper - jt.lower)
                } else {
                    0.0
                };
                q[i] < jt.lower + margin || q[i] > jt.upper - margin
            }) {
                last_error = format!("joint '{}' within 5 % of its limits", model.joints[j].name);
                ok = false;
                break;
            }
            let mut ws = DynamicsWorkspace::new(model);
            forward_kinematics(model, &mut ws, &q[..n]);
            let jac = frame_jacobian(model, &ws, tool_body, tool_point);
            let w = task
                .dls_solve(&jac, n, &[0.0; 6], None)
                .map_or(0.0, |s| s.manipulability);
            if w < MIN_MANIPULABILITY_M3 {
                last_error = format!("manipulability {w:.1e} m^3 near a singularity");
                ok = false;
                break;
            }
            worst = worst.min(w);
            if k == 0 {
                start_q = Some(q);
            }
        }
        if ok && let Some(q0) = start_q {
            return Ok((worst, q0));
        }
    }
    Err(last_error)
}

/// How many poses [`sample_poses`] draws.
const SAMPLED_POSES: usize = 4000;

/// Poses drawn within the joint limits (a fixed seed), each with the tool point and the tool's z
/// axis in the world.
fn sample_poses(
    model: &RobotModel,
    tool_body: usize,
    tool_point: DVec3,
    body_from_link_rotation: DMat3,
) -> Vec<(JointArray, DVec3, DVec3)> {
    let n = model.dof();
    let mut rng = SplitMix64::new(20261218);
    let mut ws = DynamicsWorkspace::new(model);
    (0..SAMPLED_POSES)
        .map(|_| {
            let q: JointArray = std::array::from_fn(|i| {
                model.joints.get(i).map_or(0.0, |j| {
                    let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
                    lo + (hi - lo) * rng.next_f64()
                })
            });
            forward_kinematics(model, &mut ws, &q[..n]);
            let x = ws.world_from_body[tool_body];
            let z = (x.rotation * body_from_link_rotation).z_axis;
            (q, x.transform_point(tool_point), z)
        })
        .collect()
}

/// The sampled poses whose tool points into the candidate's surface (within 45 degrees), the
/// 6 nearest its start first, then the plain seeds.
fn nearest_seeds(sampled: &[(JointArray, DVec3, DVec3)], c: &Candidate, seeds: &[JointArray]) -> Vec<JointArray> {
    let into = -c.normal;
    let mut near: Vec<(f64, JointArray)> = sampled
        .iter()
        .filter(|(_, _, z)| z.dot(into) > std::f64::consts::FRAC_1_SQRT_2)
        .map(|(q, p, _)| ((*p - c.start).length(), *q))
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.into_iter()
        .take(6)
        .map(|(_, q)| q)
        .chain(seeds.iter().copied())
        .collect()
}

/// The IK's seeds: mid-range, zeros, and seeded random poses within the limits.
fn seed_poses(model: &RobotModel) -> Vec<JointArray> {
    let mut seeds = Vec::new();
    let mid: JointArray = std::array::from_fn(|i| {
        model.joints.get(i).map_or(0.0, |j| {
            if j.lower.is_finite() && j.upper.is_finite() {
                0.5 * (j.lower + j.upper)
            } else {
                0.0
            }
        })
    });
    seeds.push(mid);
    seeds.push(std::array::from_fn(|i| {
        model.joints.get(i).map_or(0.0, |j| 0.0_f64.clamp(j.lower, j.upper))
    }));
    let mut rng = SplitMix64::new(2026);
    for _ in 0..12 {
        seeds.push(std::array::from_fn(|i| {
            model.joints.get(i).map_or(0.0, |j| {
                let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
                lo + (hi - lo) * rng.next_f64()
            })
        }));
    }
    seeds
}

/// The heights of the candidates, in reaches: with sampled seeds also higher tables (up to
/// the shoulder's height), for an arm on a tabletop whose shoulder cannot pitch below
/// horizontal (the Z1).
fn heights(near_seeds: bool) -> &'static [f64] {
    if near_seeds {
        &[0.0, 0.15, -0.15, 0.3, 0.45, 0.6]
    } else {
        &[0.0, 0.15, -0.15, 0.3]
    }
}

/// A candidate at distance `d` and height `h` (in reaches `reach`) from the shoulder, its path
/// `length_m` long: the wall in front of the shoulder (+x) with the path down it, or the table
/// below the shoulder with the path along +x.
fn candidate(task: NewTask, shoulder: DVec3, reach: f64, d: f64, h: f64, length: f64) -> Candidate {
    if task.is_wall() {
        // The wall at distance d R in front of the shoulder (+x), the path down it.
        Candidate {
            start: shoulder + DVec3::new(d * reach, 0.0, h * reach + 0.5 * length),
            path_dir: DVec3::NEG_Z,
            normal: DVec3::NEG_X,
            length_m: length,
        }
    } else {
        // The table below the shoulder, the path along +x.
        Candidate {
            start: shoulder + DVec3::new(d * reach - 0.5 * length, 0.0, -0.3 * reach + h * reach),
            path_dir: DVec3::X,
            normal: DVec3::Z,
            length_m: length,
        }
    }
}

/// The best placement of `task` for the tool point on `tool_body` (the module's rule), or
/// every candidate with the reason it failed.
pub(super) fn find_placement(
    model: &RobotModel,
    tool_body: usize,
    tool_point: DVec3,
    body_from_link_rotation: DMat3,
    task: NewTask,
    reach: f64,
    shoulder: DVec3,
) -> Result<(f64, Candidate, JointArray), String> {
    let seeds = seed_poses(model);
    // Candidates: the paper's geometry at distances and heights scaled by the reach; the tool's
    // x along the path first, then (only where no candidate works so) turned about the normal
    // by a quarter, a half and three quarters of a turn (a wrist joint at its limit, e.g. the
    // Kinova's joint 5).
    let mut best: Option<(f64, Candidate, JointArray)> = None;
    let mut reasons = Vec::new();
    //
    // The IK follows its seed's branch, and on arms whose limits leave one branch (the Z1's
    // shoulder [0, 2.97] rad, the Kinova's) seeds drawn anywhere in the limits end on another;
    // so after the plain pass, the seeds are also poses sampled within the limits whose tool
    // already points into the surface (within 45 degrees), nearest each candidate first.
    // Drawn only when a retry needs them (an arm placed by the first pass never does).
    let sampled = std::cell::OnceCell::new();
    let passes = [(0.0, false), (0.0, true), (0.5, true), (1.0, true), (-0.5, true)];
    'yaws: for (turn, (yaw, near_seeds)) in passes.into_iter().enumerate() {
        let yaw_rad = yaw * std::f64::consts::PI;
        if turn > 0 {
            reasons.push(format!(
                "with seeds sampled near each start, the tool's x turned by {:.0} deg about the normal:",
                yaw * 180.0
            ));
        }
        'lengths: for length in [0.22, 0.15, 0.10] {
            for d in [0.55, 0.45, 0.65, 0.35] {
                for &h in heights(near_seeds) {
                    let c = candidate(task, shoulder, reach, d, h, length);
                    let candidate_seeds = if near_seeds {
                        let sampled =
                            sampled.get_or_init(|| sample_poses(model, tool_body, tool_point, body_from_link_rotation));
                        nearest_seeds(sampled, &c, &seeds)
                    } else {
                        seeds.clone()
                    };
                    match check_path(
                        model,
                        tool_body,
                        tool_point,
                        body_from_link_rotation,
                        &c,
                        &candidate_seeds,
                        yaw_rad,
                    ) {
                        Ok((w, q0)) => {
                            if best.as_ref().is_none_or(|b| w > b.0) {
                                best = Some((w, c, q0));
                            }
                        }
                        Err(e) => reasons.push(format!("d = {d:.2} R, h = {h:+.2} R, path {length} m: {e}")),
                    }
                }
            }
            if best.is_some() {
                break 'lengths;
            }
        }
        if best.is_some() || model.dof() < 6 {
            break 'yaws;
        }
    }

    best.ok_or_else(|| {
        format!(
            "no placement of the {} task is reachable at a well-conditioned pose along the whole path (reach {reach:.2} m); tried:\n  {}",
            task.name(),
            reasons.join("\n  ")
        )
    })
}
