//! `forcelab scenario new`: a runnable, commented scenario for an arm the project has never
//! seen, from its URDF alone. The rules (docs/any-arm.md explains them):
//!
//! - Tool link: the deepest link on the longest chain of arm joints, where gripper joints
//!   (prismatic joints, mimic couplings, joints whose name says finger, gripper or jaw, and
//!   joints moving a finger or jaw link) do not count; among the links fixed to that chain's last body, a name
//!   with tcp, tool, eef, ee or flange is preferred. Every moving joint off the tool's chain
//!   (the gripper, another arm) is locked at 0 (clamped into its limits).
//! - Placement: the paper's task geometry (a wall facing the arm, the path down it, for crack
//!   and sinusoid; a table with the path along it, for flat and curved), tried at distances and
//!   heights scaled by the arm's reach; a placement is accepted when inverse kinematics reaches
//!   every one of [`PATH_CHECKS`] points along the path within the joint limits (a 5 % margin)
//!   at a manipulability above [`MIN_MANIPULABILITY_M3`]; the best (largest minimum
//!   manipulability) wins. The path is shortened (0.22, 0.15, 0.10 m) for a small arm.
//! - Gains: the paper's Section 4 impedance (M = I, B = diag(440, 40, 440), K = diag(300, 100,
//!   300)) scaled by the arm's effective inertia along the force axis at the start pose,
//!   m_eff: M = m_eff I, B and K times m_eff, so that the closed loop has the paper's
//!   bandwidths whatever the arm's size. TDE's alpha makes alpha I look like m_eff along the
//!   force axis (alpha = m_eff / |J# u|^2, the rule of docs/integral-gain.md), capped at the
//!   TDE bound's half, lambda_min(M(q0)).
//! - gamma: the paper's 0.3 (crack, flat, curved) or 0.2 (sinusoid), or half the whole-loop
//!   small-signal bound when that is lower (the bound is computed on the generated scenario).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};

use crate::control::TaskSpace;
use crate::description::{JointKind, JointType, RobotDescription};
use crate::dynamics::{Workspace, crba, forward_kinematics, frame_jacobian};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::{Model, ModelOptions};
use crate::rng::SplitMix64;

/// Points along the path at which the placement is checked by inverse kinematics.
pub const PATH_CHECKS: usize = 8;
/// The smallest manipulability `sqrt(det(J J^T))` accepted along the path, m^3.
pub const MIN_MANIPULABILITY_M3: f64 = 2e-3;

/// Which of the paper's tasks to set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NewTask {
    /// Section 5's flat hard table.
    Flat,
    /// Section 4 Task A: a wall with a triangular crack.
    Crack,
    /// Section 4 Task B: a sinusoidal wall.
    Sinusoid,
    /// Section 5's curved sheet.
    Curved,
}

impl NewTask {
    /// Parses `flat`, `crack`, `sinusoid` or `curved`.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "flat" => Ok(Self::Flat),
            "crack" => Ok(Self::Crack),
            "sinusoid" => Ok(Self::Sinusoid),
            "curved" => Ok(Self::Curved),
            other => Err(format!("'{other}': expected flat, crack, sinusoid or curved")),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Flat => "flat",
            Self::Crack => "crack",
            Self::Sinusoid => "sinusoid",
            Self::Curved => "curved",
        }
    }

    /// A wall facing the arm (Section 4) rather than a table (Section 5).
    fn is_wall(self) -> bool {
        matches!(self, Self::Crack | Self::Sinusoid)
    }
}

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct NewScenarioOptions {
    /// The task.
    pub task: NewTask,
    /// The tool link (default: the rule in the module documentation).
    pub tool_link: Option<String>,
    /// Desired contact force, N.
    pub force_desired_n: f64,
    /// `NAME=DIR` package folders for the URDF's mesh URIs.
    pub package_paths: Vec<(String, PathBuf)>,
}

/// A generated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Generated {
    /// The scenario file's text.
    pub toml: String,
    /// What was chosen, one line each (the CLI prints it).
    pub summary: Vec<String>,
}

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
fn choose_tool(desc: &RobotDescription, tool_link: Option<&str>) -> Result<(usize, Vec<(String, f64)>), String> {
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
struct Candidate {
    start: DVec3,
    path_dir: DVec3,
    normal: DVec3,
    length_m: f64,
}

/// Inverse kinematics along the path; the smallest manipulability and the start pose, or why not.
fn check_path(
    model: &Model,
    tool_body: usize,
    tool_point: DVec3,
    body_from_link_rotation: DMat3,
    c: &Candidate,
    seeds: &[JointArray],
) -> Result<(f64, JointArray), String> {
    let n = model.dof();
    let task = TaskSpace::for_arm(n).map_err(|e| e.to_string())?;
    // Tool z into the surface, x along the path (6+ joints); a position task ignores it.
    let z = -c.normal;
    let x = c.path_dir;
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
            let mut ws = Workspace::new(model);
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

/// Generates the scenario for the URDF at `urdf_path`; `urdf_in_scenario` is how the scenario
/// file names it (relative to where the scenario is written).
pub fn new_scenario(
    urdf_path: &Path,
    urdf_in_scenario: &str,
    options: &NewScenarioOptions,
) -> Result<Generated, GenerateError> {
    let desc = crate::urdf::load_urdf_file_with(urdf_path, options.package_paths.clone()).map_err(|e| e.to_string())?;
    let (tool_link, locks) = choose_tool(&desc, options.tool_link.as_deref())?;
    let model = Model::from_description(
        &desc,
        &ModelOptions {
            locked_joints: locks.clone(),
            ..ModelOptions::default()
        },
    )
    .map_err(|e| e.to_string())?;
    let n = model.dof();
    if n < 3 {
        return Err(format!(
            "the chain to '{}' has {n} moving joints; the force controller needs at least 3",
            desc.links[tool_link].name
        )
        .into());
    }
    let tool_name = desc.links[tool_link].name.clone();
    let Some(frame) = model.link(&tool_name).cloned() else {
        return Err(format!("link '{tool_name}' is not in the model").into());
    };
    let Some(tool_body) = frame.body else {
        return Err(format!("link '{tool_name}' is fixed to the base").into());
    };
    // The ball 2 cm beyond the tool frame along its z axis.
    let tool_offset = DVec3::new(0.0, 0.0, 0.02);
    let tool_point = frame.body_from_link.transform_point(tool_offset);
    // Reach and shoulder, as the scenario check measures them.
    let mut reach = tool_point.length();
    let mut shoulder = DVec3::ZERO;
    let mut k = Some(tool_body);
    while let Some(b) = k {
        let tj = &model.tree[b];
        match tj.parent {
            Some(_) => reach += tj.parent_from_joint.translation.length(),
            None => shoulder = tj.parent_from_joint.translation,
        }
        k = tj.parent;
    }
    // Seeds: mid-range, zeros, and seeded random poses within the limits.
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
    // Candidates: the paper's geometry at distances and heights scaled by the reach.
    let mut best: Option<(f64, Candidate, JointArray)> = None;
    let mut reasons = Vec::new();
    'lengths: for length in [0.22, 0.15, 0.10] {
        for d in [0.55, 0.45, 0.65, 0.35] {
            for h in [0.0, 0.15, -0.15, 0.3] {
                let c = if options.task.is_wall() {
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
                };
                match check_path(&model, tool_body, tool_point, frame.body_from_link.rotation, &c, &seeds) {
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
    let Some((w_min, c, q0)) = best else {
        return Err(format!(
            "no placement of the {} task is reachable at a well-conditioned pose along the whole path (reach {reach:.2} m); tried:\n  {}",
            options.task.name(),
            reasons.join("\n  ")
        )
        .into());
    };
    // Start 2 cm off the surface (plus the ball's radius) along the normal.
    let radius = 0.005;
    let gap = 0.02;
    let start_tip = c.start + c.normal * (gap + radius);
    let surface_point = c.start + c.path_dir * (0.5 * c.length_m);
    // The arm along the force axis at the start pose: effective inertia and |J# u|^2.
    let mut ws = Workspace::new(&model);
    let task = TaskSpace::for_arm(n).map_err(|e| e.to_string())?;
    forward_kinematics(&model, &mut ws, &q0[..n]);
    let jac = frame_jacobian(&model, &ws, tool_body, tool_point);
    let u = -c.normal;
    let mut rhs = [0.0; 6];
    rhs[..3].copy_from_slice(&u.to_array());
    let jinv_u = task.solve(&jac, n, &rhs).ok_or("the start pose is singular")?;
    let jinv_u2: f64 = jinv_u[..n].iter().map(|v| v * v).sum();
    let m = crba(&model, &mut ws, &q0[..n]).clone();
    let mut chol = m.clone();
    chol.cholesky_in_place()
        .map_err(|_| "the mass matrix at the start pose is not positive definite".to_string())?;
    let mut jt_u = [0.0; MAX_DOF];
    for i in 0..n {
        jt_u[i] = jac.linear[i].dot(u);
    }
    let mut y = jt_u;
    chol.cholesky_solve_in_place(&mut y[..n]);
    let m_eff = 1.0 / (0..n).map(|i| jt_u[i] * y[i]).sum::<f64>();
    let lambda_min = m.symmetric_eigenvalues().first().copied().unwrap_or(0.0);
    let alpha = (m_eff / jinv_u2).min(lambda_min);
    let mass = (m_eff * 100.0).round() / 100.0;
    let mass = mass.max(0.01);
    let gamma_paper = if options.task == NewTask::Sinusoid { 0.2 } else { 0.3 };

    let mut t = String::new();
    let urdf_name = desc.name.clone();
    let _ = writeln!(
        t,
        "# Generated by `forcelab scenario new` for {urdf_name} ({} task).",
        options.task.name()
    );
    let _ = writeln!(
        t,
        "# The rules behind each choice: docs/any-arm.md. [paper] marks the paper's numbers."
    );
    let _ = writeln!(t, "name = \"{}-{}\"", sanitize(&urdf_name), options.task.name());
    let _ = writeln!(
        t,
        "description = \"{urdf_name}: the paper's {} task, generated (tool link {tool_name}, {n} joints).\"",
        options.task.name()
    );
    let _ = writeln!(
        t,
        "duration_s = 6.0                     # [paper] the Section 4 runs span 6 s"
    );
    let _ = writeln!(t, "seed = 1\n");
    let _ = writeln!(t, "[robot]");
    // The checks below load the draft from here with the URDF's absolute path; the file names
    // it as the caller asked (relative to where it is written).
    let _ = writeln!(t, "urdf = URDF_PATH");
    if !options.package_paths.is_empty() {
        let entries: Vec<String> = options
            .package_paths
            .iter()
            .map(|(k, v)| format!("{k:?} = {:?}", v.display().to_string()))
            .collect();
        let _ = writeln!(t, "package_paths = {{ {} }}", entries.join(", "));
    }
    if locks.is_empty() {
        let _ = writeln!(
            t,
            "locked_joints = {{}}                  # every moving joint is on the tool's chain"
        );
    } else {
        let entries: Vec<String> = locks.iter().map(|(k, v)| format!("{k:?} = {v}")).collect();
        let _ = writeln!(
            t,
            "locked_joints = {{ {} }}   # off the tool's chain (gripper, other branches); unlock by removing",
            entries.join(", ")
        );
    }
    let _ = writeln!(
        t,
        "rotor_inertia = true                 # only where the URDF has forcelab:drive data"
    );
    let q_text: Vec<String> = q0[..n].iter().map(|v| format!("{v:.6}")).collect();
    let _ = writeln!(
        t,
        "initial_q_rad = [{}]   # the IK solution at the start (checked along the path)",
        q_text.join(", ")
    );
    let _ = writeln!(
        t,
        "initial_tip_m = [{:.4}, {:.4}, {:.4}]   # {gap} m off the surface",
        start_tip.x, start_tip.y, start_tip.z
    );
    let _ = writeln!(t, "tool_link = {tool_name:?}");
    let _ = writeln!(
        t,
        "tool_offset_m = [{:.3}, {:.3}, {:.3}]   # a 2 cm probe along the tool link's z axis",
        tool_offset.x, tool_offset.y, tool_offset.z
    );
    let _ = writeln!(t, "tool_radius_m = {radius}\n");
    // Joint friction the controller does not know: a tenth of the paper's PUMA values (5 N m,
    // 8 N m s), lowered where the lightest joint could not take its slope at the 10 kHz step.
    let m_min = (0..n).map(|i| m.get(i, i)).fold(f64::INFINITY, f64::min);
    let smoothing = 0.1;
    let allowed_slope = 0.25 * m_min / 1e-4;
    let coulomb = (0.5_f64).min(0.5 * allowed_slope * smoothing);
    let viscous = (0.8_f64).min(0.5 * allowed_slope);
    let _ = writeln!(
        t,
        "[plant]                               # what the controller does not know"
    );
    let _ = writeln!(
        t,
        "friction = {{ coulomb_n_m = {coulomb:.4}, viscous_n_m_s_per_rad = {viscous:.4} }}   # a tenth of the paper's PUMA friction, at most what the lightest joint ({m_min:.4} kg m^2) takes at the physics step"
    );
    let _ = writeln!(
        t,
        "friction_smoothing_rad_per_s = {smoothing}   # [choice] the low-speed band, as puma-flat-surface\n"
    );
    let _ = writeln!(t, "[environment.surface]");
    match options.task {
        NewTask::Flat => {
            let _ = writeln!(t, "kind = \"flat\"");
        }
        NewTask::Crack => {
            let _ = writeln!(
                t,
                "kind = \"crack\"\ncenter_x_m = 0.0\nhalf_width_m = 0.05\ndepth_m = 0.02                       # [paper]\nthickness_m = 0.05"
            );
        }
        NewTask::Sinusoid => {
            let _ = writeln!(
                t,
                "kind = \"sinusoid\"\namplitude_m = 0.01\nwavelength_m = {:.3}\nphase_rad = 0.0",
                c.length_m / 2.2
            );
        }
        NewTask::Curved => {
            let _ = writeln!(
                t,
                "kind = \"curved_sheet\"\nradius_m = 1.0\ncenter_x_m = {:.4}",
                -0.5 * c.length_m
            );
        }
    }
    let _ = writeln!(
        t,
        "\n[environment.placement]              # minimum manipulability along the path {w_min:.4} m^3"
    );
    let _ = writeln!(
        t,
        "origin_m = [{:.4}, {:.4}, {:.4}]",
        surface_point.x, surface_point.y, surface_point.z
    );
    let _ = writeln!(t, "normal = [{:.1}, {:.1}, {:.1}]", c.normal.x, c.normal.y, c.normal.z);
    let _ = writeln!(
        t,
        "path_direction = [{:.1}, {:.1}, {:.1}]",
        c.path_dir.x, c.path_dir.y, c.path_dir.z
    );
    let _ = writeln!(
        t,
        "x_range_m = [{:.3}, {:.3}]",
        -0.5 * c.length_m - 0.05,
        0.5 * c.length_m + 0.05
    );
    let _ = writeln!(t, "half_width_m = 0.1\n");
    let _ = writeln!(t, "[environment.contact]\ndamping_n_s_per_m = 0.0");
    let _ = writeln!(t, "[environment.contact.stiffness]");
    if options.task.is_wall() {
        let _ = writeln!(
            t,
            "kind = \"piecewise_time\"\nsegments = [[0.0, 40000.0], [3.0, 80000.0]]   # [paper] eq. 26"
        );
    } else {
        let _ = writeln!(t, "kind = \"constant\"\nstiffness_n_per_m = 40000.0");
    }
    let _ = writeln!(t, "\n[sensor]\nnoise_std_n = 0.0\n");
    let _ = writeln!(t, "[task]");
    let _ = writeln!(t, "force_desired_n = {}", options.force_desired_n);
    let _ = writeln!(
        t,
        "wall_estimate_offset_m = 0.03        # [paper] xe_est = xe + 0.03 m, inside the surface"
    );
    let _ = writeln!(
        t,
        "path = {{ start_time_s = 0.0, speed_m_per_s = {:.7}, length_m = {} }}",
        c.length_m / 6.0,
        c.length_m
    );
    let _ = writeln!(t, "\n[controller]\ncontrol_rate_hz = 1000.0");
    let _ = writeln!(t, "law = {{ kind = \"proposed\", gamma = GAMMA }}");
    let _ = writeln!(t, "INNER_LOOP");
    let _ = writeln!(
        t,
        "contact = {{ on_threshold_n = 1.0, off_threshold_n = 0.2, off_time_s = 0.005 }}\n"
    );
    let _ = writeln!(
        t,
        "[controller.gains]                   # [paper] M = I, B = diag(440, 40, 440), K = diag(300, 100, 300), times m_eff = {mass} kg"
    );
    let _ = writeln!(
        t,
        "force = {{ m = {mass}, b = {:.2}, k = {:.2} }}",
        440.0 * mass,
        300.0 * mass
    );
    let _ = writeln!(
        t,
        "lateral = {{ m = {mass}, b = {:.2}, k = {:.2} }}",
        40.0 * mass,
        100.0 * mass
    );
    let _ = writeln!(
        t,
        "path = {{ m = {mass}, b = {:.2}, k = {:.2} }}",
        440.0 * mass,
        300.0 * mass
    );
    if task == TaskSpace::Pose6 {
        let _ = writeln!(
            t,
            "rotation = {{ m = 1.0, b = 31.4, k = 237.0 }}   # [paper] Section 5's rotational impedance"
        );
    }
    let _ = writeln!(
        t,
        "\n[simulation]\nphysics_rate_hz = 10000.0\nintegrator = \"semi_implicit_euler\""
    );

    // The paper's inner loop first: TDE with Dbar = alpha I. Where its run diverges (an arm whose
    // joint inertias span too wide a range for one alpha: alpha below the lightest joint's bound
    // leaves the heavy joints far too slow), the nominal-model TDE, and the scenario says why.
    let m_max = (0..n).map(|i| m.get(i, i)).fold(0.0_f64, f64::max);
    let tde_line = format!(
        "inner_loop = {{ kind = \"tde\", alpha = {alpha:.5} }}   # alpha |J# u|^2 = m_eff ({m_eff:.3} kg), at most lambda_min(M(q0)) = {lambda_min:.4}"
    );
    let absolute = urdf_path.canonicalize().unwrap_or_else(|_| urdf_path.to_path_buf());
    let first = finish(&t, &tde_line, gamma_paper, &absolute, options.force_desired_n);
    let (text, gamma, gamma_note, check, inner_note) = match first {
        Ok(done) => {
            let (a, b, c, d) = done;
            (a, b, c, d, format!("TDE alpha {alpha:.5}"))
        }
        Err(tde_error) => {
            let tde_error = named(tde_error, urdf_in_scenario);
            let why = format!(
                "TDE with alpha I ({alpha:.5}) diverges on this arm (joint inertias {m_min:.4} to {m_max:.3} kg m^2 at the start: {}); the nominal-model TDE is used",
                tde_error.message
            );
            let line = format!(
                "inner_loop = {{ kind = \"nominal_tde\" }}   # {}",
                why.replace('\n', " ")
            );
            let (a, b, c, d) = finish(&t, &line, gamma_paper, &absolute, options.force_desired_n)
                .map_err(|e| named(e, urdf_in_scenario))?;
            (a, b, c, d, why)
        }
    };
    let summary = vec![
        format!(
            "tool link {tool_name} (body of joint '{}'), {n} joints",
            model.tree[tool_body].name
        ),
        format!(
            "locked: {}",
            if locks.is_empty() {
                "none".to_string()
            } else {
                locks.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(", ")
            }
        ),
        format!(
            "surface at {:?}, path {} m, minimum manipulability {w_min:.4} m^3",
            surface_point.to_array().map(|v| (v * 1000.0).round() / 1000.0),
            c.length_m
        ),
        format!("m_eff {m_eff:.3} kg, gamma {gamma:.4} ({gamma_note})"),
        format!("inner loop: {inner_note}"),
        check,
    ];
    let text = text.replace("URDF_PATH", &format!("{urdf_in_scenario:?}"));
    Ok(Generated { toml: text, summary })
}

/// The draft of an error with the URDF named as the scenario will name it.
fn named(mut e: GenerateError, urdf_in_scenario: &str) -> GenerateError {
    e.draft = e
        .draft
        .map(|d| d.replace("URDF_PATH", &format!("{urdf_in_scenario:?}")));
    e
}

/// Puts the inner loop and gamma into the draft and checks it by simulation: gamma is the
/// paper's, or half the whole-loop small-signal bound when that is lower; the whole run must
/// not diverge and must touch the surface while moving. Returns the text, gamma, the note on
/// gamma and the line saying what the check measured.
fn finish(
    draft: &str,
    inner_line: &str,
    gamma_paper: f64,
    urdf_path: &Path,
    force_desired_n: f64,
) -> Result<(String, f64, String, String), GenerateError> {
    // Loaded from the current folder (the package paths are as the user gave them) with the
    // URDF's absolute path.
    let t = draft.replace("INNER_LOOP", inner_line);
    let absolute = format!("{:?}", urdf_path.display().to_string());
    let loadable = |text: &str| text.replace("URDF_PATH", &absolute);
    let base_dir = Path::new(".");
    let probe_text = t.replace("GAMMA", &format!("{gamma_paper}"));
    let probe = super::load_str(&loadable(&probe_text), "generated.toml", base_dir);
    let (gamma, gamma_note) = match probe.map(crate::sim::SimModel::new) {
        Ok(Ok(sim_model)) => {
            let params = sim_model.scenario_params();
            let summary = crate::sim::stability_summary(&sim_model, &params);
            match summary.gamma_bound {
                Some(crate::stability::GammaBound::Bounded { gamma_max, .. }) if 0.5 * gamma_max < gamma_paper => {
                    (0.5 * gamma_max, format!("half the small-signal bound {gamma_max:.4}"))
                }
                Some(crate::stability::GammaBound::Bounded { gamma_max, .. }) => (
                    gamma_paper,
                    format!("[paper]; the small-signal bound is {gamma_max:.4}"),
                ),
                Some(crate::stability::GammaBound::UnstableWithoutIntegral { stiffness_n_per_m }) => (
                    gamma_paper,
                    format!(
                        "[paper]; the small-signal analysis finds the standing loop unstable at {stiffness_n_per_m:.0} N/m even without the integral, the simulation check decides"
                    ),
                ),
                None => (
                    gamma_paper,
                    format!(
                        "[paper]; the small-signal bound was not found ({})",
                        summary.small_signal_error.as_deref().unwrap_or("no analysis")
                    ),
                ),
            }
        }
        Ok(Err(e)) | Err(e) => {
            return Err(GenerateError::with_draft(
                format!("the generated scenario does not build: {e}"),
                &probe_text,
            ));
        }
    };
    let mut t = t.replace("gamma = GAMMA }", &format!("gamma = {gamma:.4} }}   # {gamma_note}"));
    // The check that matters: the whole run, simulated. A failure is an error that keeps the
    // draft for hand tuning.
    let loaded = super::load_str(&loadable(&t), "generated.toml", base_dir)
        .map_err(|e| GenerateError::with_draft(format!("the generated scenario does not load: {e}"), &t))?;
    let mut sim = crate::sim::Simulation::new(loaded)
        .map_err(|e| GenerateError::with_draft(format!("the generated scenario does not build: {e}"), &t))?;
    if let Err(e) = sim.run() {
        return Err(GenerateError::with_draft(
            format!("the generated scenario diverges (gamma {gamma:.4}): {e}"),
            &t,
        ));
    }
    let metrics = sim.metrics();
    let Some(rms) = metrics.rms_error_moving_n else {
        return Err(GenerateError::with_draft(
            "the generated run never touches the surface while moving".to_string(),
            &t,
        ));
    };
    let check = format!(
        "checked when generated: the 6-s run tracks f_d = {force_desired_n} N with an RMS error of {rms:.2} N while moving, {} contact losses",
        metrics.contact_losses
    );
    t.insert_str(t.find("[robot]").unwrap_or(0), &format!("# {check}.\n\n"));
    Ok((t, gamma, gamma_note, check))
}

/// Why a scenario could not be generated, with the draft when there was one (the CLI writes
/// it beside the requested file for hand tuning).
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateError {
    /// What went wrong.
    pub message: String,
    /// The scenario as far as it got.
    pub draft: Option<String>,
}

impl GenerateError {
    fn with_draft(message: String, draft: &str) -> Self {
        Self {
            message,
            draft: Some(draft.to_string()),
        }
    }
}

impl From<String> for GenerateError {
    fn from(message: String) -> Self {
        Self { message, draft: None }
    }
}

impl From<&str> for GenerateError {
    fn from(message: &str) -> Self {
        Self::from(message.to_string())
    }
}

impl std::fmt::Display for GenerateError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}
