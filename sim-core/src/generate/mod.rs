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
//!   manipulability) wins. The path is shortened (0.22, 0.15, 0.10 m) for a small arm. Where
//!   nothing is found, retries (each only after the ones before it fail, so an arm placed by
//!   the first pass keeps its scenario): IK seeds sampled near each start with the tool pointing
//!   into the surface, the tool turned about the normal, higher tables, and the probe along the
//!   tool body's own joint axis instead of the tool link's z.
//! - Gains: the paper's Section 4 impedance (M = I, B = diag(440, 40, 440), K = diag(300, 100,
//!   300)) scaled by the arm's effective inertia along the force axis at the start pose,
//!   m_eff: M = m_eff I, B and K times m_eff, so that the closed loop has the paper's
//!   bandwidths whatever the arm's size. TDE's alpha makes alpha I look like m_eff along the
//!   force axis (alpha = m_eff / |J# u|^2, the rule of docs/integral-gain.md), capped at the
//!   TDE bound's half, lambda_min(M(q0)).
//! - gamma: the paper's 0.3 (crack, flat, curved) or 0.2 (sinusoid), or half the whole-loop
//!   small-signal bound when that is lower (the bound is computed on the generated scenario).
//! - Inner loop and rate: alpha I TDE, else the nominal-model TDE, where the whole-loop analysis
//!   finds the loop unstable standing in contact or the check run (the scenario plus 2 s
//!   standing) diverges or leaves the surface; both at 1 kHz, then at 2 and 4 kHz (gamma per sample scaled by 1000 / rate).

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::control::{AlphaRule, TaskSpace, alpha_rule};
use crate::dynamics::{DynamicsWorkspace, crba};
use crate::linalg::JointMatrix;
use crate::model::{ModelOptions, RobotModel};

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
    /// `NAME:=VALUE` arguments for a xacro description (written into the scenario).
    pub xacro_args: Vec<(String, String)>,
    /// The user's part instead of the task's analytic surface.
    pub workpiece: Option<WorkpieceOption>,
    /// Refuse a URDF whose inertia the loader would repair (`--strict-inertia`).
    pub strict_inertia: bool,
}

/// A generated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Generated {
    /// The scenario file's text.
    pub toml: String,
    /// What was chosen, one line each (the CLI prints it).
    pub summary: Vec<String>,
    /// What the URDF loader changed or left out (the model's load warnings).
    pub warnings: Vec<String>,
}

mod draft;
mod placement;
mod workpiece;

pub use workpiece::WorkpieceOption;

/// Generates the scenario for the URDF at `urdf_path`; `urdf_in_scenario` is how the scenario
/// file names it (relative to where the scenario is written).
pub fn new_scenario(
    urdf_path: &Path,
    urdf_in_scenario: &str,
    options: &NewScenarioOptions,
) -> Result<Generated, GenerateError> {
    let Arm {
        desc,
        locks,
        model,
        n,
        tool_name,
        frame,
        tool_body,
    } = load_arm(urdf_path, options)?;
    let ((w_min, c, q0), tool_offset, tool_point) = place_probe(&model, &frame, tool_body, options.task)?;
    // Start 2 cm off the surface (plus the ball's radius) along the normal.
    let (radius, gap) = (0.005, 0.02);
    let start_tip = c.start + c.normal * (gap + radius);
    let surface_point = c.start + c.path_dir * (0.5 * c.length_m);
    let (task, rule, m, mass) = arm_along_force(&model, n, tool_body, &q0[..n], tool_point, -c.normal)?;
    let m_eff = rule.m_eff_kg;
    let gamma_paper = if options.task == NewTask::Sinusoid { 0.2 } else { 0.3 };
    let t = draft::write_draft(&draft::DraftInputs {
        urdf_name: &desc.name,
        options,
        tool_name: &tool_name,
        n,
        locks: &locks,
        q0: &q0,
        start_tip,
        gap,
        tool_offset,
        radius,
        m: &m,
        c: &c,
        w_min,
        surface_point,
        mass,
        task,
    });
    let t = match &options.workpiece {
        Some(w) => workpiece::apply(&t, w, &c, surface_point)?,
        None => t,
    };
    // The paper's inner loop first: TDE with Dbar = alpha I. Where the whole-loop analysis finds
    // it unstable standing in contact, or its run diverges (an arm whose joint inertias span too
    // wide a range for one alpha: alpha below the lightest joint's bound leaves the heavy joints
    // far too slow), the nominal-model TDE, and the scenario says why.
    let (text, gamma, gamma_note, check, inner_note) =
        first_stable_rate((urdf_path, urdf_in_scenario), options, &rule, (&m, n), gamma_paper, &t)?;
    let summary = vec![
        format!(
            "tool link {tool_name} (body of joint '{}'), {n} joints",
            model.tree[tool_body].name
        ),
        format!("locked: {}", locked_text(&locks)),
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
    Ok(Generated {
        toml: text,
        summary,
        warnings: model.load_warnings,
    })
}

/// The arm along the force axis `u` at the start pose `q0`: the alpha rule (effective inertia
/// and |J# u|^2), the joint-space inertia, and the impedance mass (m_eff to 10 g, at least 10 g).
fn arm_along_force(
    model: &RobotModel,
    n: usize,
    tool_body: usize,
    q0: &[f64],
    tool_point: DVec3,
    u: DVec3,
) -> Result<(TaskSpace, AlphaRule, JointMatrix, f64), GenerateError> {
    let task = TaskSpace::for_arm(n).map_err(|e| e.to_string())?;
    let rule = alpha_rule(model, task, q0, (tool_body, tool_point), u)?;
    let mut ws = DynamicsWorkspace::new(model);
    let m = crba(model, &mut ws, q0).clone();
    let mass = (rule.m_eff_kg * 100.0).round() / 100.0;
    let mass = mass.max(0.01);
    Ok((task, rule, m, mass))
}

/// The draft `t` checked at the control rates in turn, the paper's inner loop first (the
/// alpha rule `rule`, the joint-space inertia `m` of `n` joints at the start for the nominal
/// model's fallback): the first rate whose run works (the scenario text, gamma, its note, the
/// check, the inner loop's note).
fn first_stable_rate(
    (urdf_path, urdf_in_scenario): (&Path, &str),
    options: &NewScenarioOptions,
    rule: &AlphaRule,
    (m, n): (&JointMatrix, usize),
    gamma_paper: f64,
    t: &str,
) -> Result<(String, f64, String, String, String), GenerateError> {
    let m_min = (0..n).map(|i| m.get(i, i)).fold(f64::INFINITY, f64::min);
    let m_max = (0..n).map(|i| m.get(i, i)).fold(0.0_f64, f64::max);
    let tde_line = tde_line(rule);
    let absolute = urdf_path.canonicalize().unwrap_or_else(|_| urdf_path.to_path_buf());
    let checked = RateCheck {
        tde_line: &tde_line,
        alpha: rule.alpha,
        joint_inertias: (m_min, m_max),
        gamma_paper,
        absolute: &absolute,
        urdf_in_scenario,
        force_desired_n: options.force_desired_n,
    };
    checked.first_stable_rate(t)
}

/// The scenario's line for the paper's inner loop, TDE with Dbar = alpha I.
fn tde_line(rule: &AlphaRule) -> String {
    format!(
        "inner_loop = {{ kind = \"tde\", alpha = {:.5} }}   # alpha |J# u|^2 = m_eff ({:.3} kg), at most lambda_min(M(q0)) = {:.4}",
        rule.alpha, rule.m_eff_kg, rule.lambda_min
    )
}

/// The locked joints' names for the summary ("none" without any).
fn locked_text(locks: &[(String, f64)]) -> String {
    if locks.is_empty() {
        "none".to_string()
    } else {
        locks.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(", ")
    }
}

/// The arm as `scenario new` uses it: the description, the joints off the tool's chain
/// locked, the model, the tool link and its body.
struct Arm {
    desc: crate::description::RobotDescription,
    locks: Vec<(String, f64)>,
    model: RobotModel,
    n: usize,
    tool_name: String,
    frame: crate::model::LinkFrame,
    tool_body: usize,
}

/// Loads the URDF and chooses the tool link; refuses a chain of fewer than 3 moving joints.
fn load_arm(urdf_path: &Path, options: &NewScenarioOptions) -> Result<Arm, GenerateError> {
    let desc = crate::urdf::load_description_file(urdf_path, options.package_paths.clone(), &options.xacro_args)
        .map_err(|e| e.to_string())?;
    if options.strict_inertia {
        desc.strict_inertia().map_err(|e| e.to_string())?;
    }
    let (tool_link, locks) = placement::choose_tool(&desc, options.tool_link.as_deref())?;
    let model = RobotModel::from_description(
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
    Ok(Arm {
        desc,
        locks,
        model,
        n,
        tool_name,
        frame,
        tool_body,
    })
}

/// A placement: the smallest manipulability along the path, the surface's candidate, the start pose.
type Placed = (f64, placement::Candidate, crate::linalg::JointArray);

/// Where the surface goes and the probe on the tool: the placement found with the ball 2 cm
/// beyond the tool frame along its approach axis (the link's z, else the tool body's own joint
/// axis), with the probe's offset in the tool link and its point in the tool body.
fn place_probe(
    model: &RobotModel,
    frame: &crate::model::LinkFrame,
    tool_body: usize,
    task: NewTask,
) -> Result<(Placed, DVec3, DVec3), GenerateError> {
    // The ball 2 cm beyond the tool frame along its approach axis: the tool link's z, or, where
    // no placement is found so, the tool body's own joint axis in the tool link's frame when
    // that is another axis (a roll joint along the link's x, as the Z1's last joint).
    let joint_axis_in_link = frame.body_from_link.rotation.transpose() * model.tree[tool_body].axis;
    let mut approaches = vec![DVec3::Z];
    if !model.tree[tool_body].prismatic && joint_axis_in_link.z.abs() < 0.9 {
        approaches.push(joint_axis_in_link.normalize());
    }
    let mut placed = Err(String::new());
    for (k, approach) in approaches.iter().enumerate() {
        let tool_offset = *approach * 0.02;
        let tool_point = frame.body_from_link.transform_point(tool_offset);
        // The IK turns this frame's z into the surface: the link's frame turned so that its z
        // is the approach axis.
        let link_rotation =
            frame.body_from_link.rotation * glam::DMat3::from_quat(glam::DQuat::from_rotation_arc(DVec3::Z, *approach));
        // Reach and shoulder, as the scenario check measures them.
        let mut reach = tool_point.length();
        let mut shoulder = DVec3::ZERO;
        let mut b = Some(tool_body);
        while let Some(i) = b {
            let tj = &model.tree[i];
            match tj.parent {
                Some(_) => reach += tj.parent_from_joint.translation.length(),
                None => shoulder = tj.parent_from_joint.translation,
            }
            b = tj.parent;
        }
        match placement::find_placement(model, tool_body, tool_point, link_rotation, task, reach, shoulder) {
            Ok(found) => {
                placed = Ok((found, tool_offset, tool_point));
                break;
            }
            Err(e) if k == 0 => placed = Err(e),
            Err(e) => {
                placed = placed.map_err(|first| {
                    format!("{first}\nand with the probe along the tool joint's axis {approach:.3} in the tool link's frame: {e}")
                });
            }
        }
    }
    Ok(placed?)
}

/// What the checks at each control rate need: the TDE line, alpha, the joint inertias at the
/// start (for the message when TDE fails), the paper's gamma, where the URDF is.
struct RateCheck<'a> {
    tde_line: &'a str,
    alpha: f64,
    joint_inertias: (f64, f64),
    gamma_paper: f64,
    absolute: &'a Path,
    urdf_in_scenario: &'a str,
    force_desired_n: f64,
}

/// What a finished draft gives: the text, gamma, its note, the check's line, the inner loop's.
type Finished = (String, f64, String, String, String);

impl RateCheck<'_> {
    /// The draft checked at each control rate in turn, TDE then the nominal-model TDE; the
    /// first stable one.
    fn first_stable_rate(&self, draft: &str) -> Result<Finished, GenerateError> {
        // Both inner loops at 1 kHz first; where neither is stable, the control rate doubles (to 2
        // and 4 kHz, the physics at ten times it) with gamma per sample scaled down to keep the
        // integral's rate per second: a light arm against a stiff wall (the SO-101's 0.39 kg
        // against the crack's 80 kN/m) needs the faster loop.
        let mut attempt = Err(GenerateError::from("no control rate tried"));
        for rate in CONTROL_RATES_HZ {
            let t_rate = at_control_rate(draft, rate);
            let gamma_rate = self.gamma_paper * 1000.0 / rate;
            let rate_note = if rate == CONTROL_RATES_HZ[0] {
                String::new()
            } else {
                format!(" at {rate:.0} Hz (at 1000 Hz neither inner loop is stable)")
            };
            attempt = match draft::finish(&t_rate, self.tde_line, gamma_rate, self.absolute, self.force_desired_n) {
                Ok((a, b, c, d)) => Ok((a, b, c, d, format!("TDE alpha {:.5}{rate_note}", self.alpha))),
                Err(tde_error) => {
                    let tde_error = draft::named(tde_error, self.urdf_in_scenario);
                    let (alpha, (m_min, m_max)) = (self.alpha, self.joint_inertias);
                    let why = format!(
                        "TDE with alpha I ({alpha:.5}) fails on this arm (joint inertias {m_min:.4} to {m_max:.3} kg m^2 at the start: {}); the nominal-model TDE is used{rate_note}",
                        tde_error.message
                    );
                    let line = format!(
                        "inner_loop = {{ kind = \"nominal_tde\" }}   # {}",
                        why.replace('\n', " ")
                    );
                    draft::finish(&t_rate, &line, gamma_rate, self.absolute, self.force_desired_n)
                        .map(|(a, b, c, d)| (a, b, c, d, why))
                        .map_err(|e| draft::named(e, self.urdf_in_scenario))
                }
            };
            if let Ok((text, _, gamma_note, _, _)) = &mut attempt {
                if rate != CONTROL_RATES_HZ[0] {
                    let scaled = format!(
                        "[paper] {} per sample at 1000 Hz, scaled to {rate:.0} Hz",
                        self.gamma_paper
                    );
                    // Only the law's line: the file's other `[paper]` comments stay as they are.
                    *text = text
                        .lines()
                        .map(|l| {
                            if l.starts_with("law = ") {
                                l.replace("# [paper]", &format!("# {scaled}"))
                            } else {
                                l.to_string()
                            }
                        })
                        .collect::<Vec<_>>()
                        .join("\n")
                        + "\n";
                    *gamma_note = gamma_note.replace("[paper]", &scaled);
                }
                break;
            }
        }
        attempt
    }
}

/// The control rates `scenario new` tries, Hz (the first that gives a stable loop is kept).
const CONTROL_RATES_HZ: [f64; 3] = [1000.0, 2000.0, 4000.0];

/// The draft at another control rate (the physics at ten times it).
fn at_control_rate(draft: &str, rate_hz: f64) -> String {
    if rate_hz == 1000.0 {
        return draft.to_string();
    }
    draft
        .replace(
            "control_rate_hz = 1000.0",
            &format!("control_rate_hz = {rate_hz:.1}   # raised from 1000 Hz: see the inner loop's note"),
        )
        .replace(
            "physics_rate_hz = 10000.0",
            &format!("physics_rate_hz = {:.1}", 10.0 * rate_hz),
        )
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
