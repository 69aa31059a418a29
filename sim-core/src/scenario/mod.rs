//! Scenario files (TOML, `assets/scenarios/`): robot, plant uncertainties, environment, sensor,
//! task, controller and simulation settings. Unknown keys and wrong types are reported by the
//! TOML reader with line and column; values out of range are reported here, also with the
//! line and column of the offending value.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::contact::{ContactParams, SensorParams, SurfaceKind, SurfacePlacement};
use crate::control::ControllerConfig;
pub use crate::metrics::MetricsSpec;
use crate::plant::Integrator;

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Seed of every random stream (sensor noise).
    #[serde(default)]
    pub seed: u64,
    /// The arm.
    pub robot: RobotSpec,
    /// What the true plant adds to the nominal model.
    #[serde(default)]
    pub plant: PlantSpec,
    /// The surface and contact law.
    pub environment: EnvironmentSpec,
    /// The wrist force sensor.
    #[serde(default)]
    pub sensor: SensorParams,
    /// Force and path.
    pub task: TaskSpec,
    /// The controller.
    pub controller: ControllerConfig,
    /// Realistic sensing and actuation (encoders, delay, torque limits; all off by default).
    #[serde(default)]
    pub hardware: HardwareSpec,
    /// Physics settings.
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// Metric windows.
    #[serde(default)]
    pub metrics: MetricsSpec,
}

/// The arm and its tool.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF path relative to the scenario file, or `builtin:puma560` / `builtin:ur5e` for the
    /// embedded ones ([`crate::robots`]).
    pub urdf: String,
    /// Where ROS packages named by the URDF's `package://NAME/...` mesh URIs are, relative to
    /// the scenario file (tried before ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and the folders
    /// above the URDF).
    #[serde(default)]
    pub package_paths: BTreeMap<String, String>,
    /// Arguments for a xacro description (`urdf` ending in `.xacro`), NAME = "VALUE", passed to
    /// the `xacro` program as `NAME:=VALUE` (`forcelab_model::urdf::expand_xacro`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub xacro_args: BTreeMap<String, String>,
    /// Joints held at fixed angles, rad (the paper's three-link arm locks joints 4-6).
    #[serde(default)]
    pub locked_joints: BTreeMap<String, f64>,
    /// Include the drives' rotor inertia in the arm (the real PUMA has it).
    #[serde(default = "yes")]
    pub rotor_inertia: bool,
    /// Refuse a URDF whose inertia the loader would repair (one that breaks the triangle
    /// inequality) instead of loading the nearest physical inertia with a warning.
    #[serde(default)]
    pub strict_inertia: bool,
    /// Initial joint angles (moving joints), rad; the IK seed when `initial_tip_m` is given.
    pub initial_q_rad: Vec<f64>,
    /// Where the ball centre starts, world frame, m (solved by IK from `initial_q_rad`).
    #[serde(default)]
    pub initial_tip_m: Option<[f64; 3]>,
    /// The link the tool is mounted on (its frame is also the sensor's).
    #[serde(default = "tool_flange")]
    pub tool_link: String,
    /// Ball centre in the tool link's frame, m.
    #[serde(default)]
    pub tool_offset_m: [f64; 3],
    /// Ball radius, m.
    pub tool_radius_m: f64,
}

fn yes() -> bool {
    true
}

fn tool_flange() -> String {
    "tool_flange".to_string()
}

/// The true plant's extras (unknown to the controller).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// A rigid payload (the paper's 10 kg tool).
    #[serde(default)]
    pub payload: Option<PayloadSpec>,
    /// Friction added to every joint (the paper's 5.0 sgn(qd) + 8.0 qd).
    #[serde(default)]
    pub friction: Option<FrictionSpec>,
    /// Add the drives' motor friction from the URDF too.
    #[serde(default)]
    pub drive_friction: bool,
    /// Width of the Coulomb sign ramp, rad/s (default 0.01).
    #[serde(default)]
    pub friction_smoothing_rad_per_s: Option<f64>,
    /// The Coulomb level's rise at rest, as breakaway over Coulomb (>= 1; default 1: none).
    #[serde(default)]
    pub stiction_ratio: Option<f64>,
    /// The speed over which the rise falls off, rad/s (default 0.1).
    #[serde(default)]
    pub stribeck_velocity_rad_per_s: Option<f64>,
    /// Elastic joints: each joint's stiffness between its drive and its link, N m/rad (one per
    /// joint; default: rigid). The encoders then read the drive side.
    #[serde(default)]
    pub joint_stiffness_n_m_per_rad: Option<Vec<f64>>,
    /// The elastic joints' damping ratio against the drive's inertia (default 0.05).
    #[serde(default)]
    pub joint_damping_ratio: Option<f64>,
    /// Joints whose friction is given whole (a fitted robot's, `forcelab fit`): it replaces
    /// what `friction` and `drive_friction` give them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint_friction: Vec<JointFrictionSpec>,
}

/// One joint's friction, given whole.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFrictionSpec {
    /// The URDF joint.
    pub joint: String,
    /// Viscous coefficient, N m s/rad.
    pub viscous_n_m_s_per_rad: f64,
    /// Coulomb level while moving forward, N m.
    pub coulomb_pos_n_m: f64,
    /// Coulomb level while moving backward, N m.
    pub coulomb_neg_n_m: f64,
}

/// A payload.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// URDF link it is fixed to.
    pub link: String,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the link frame, m.
    pub com_m: [f64; 3],
    /// Principal inertia about the COM (link axes), kg m^2.
    #[serde(default)]
    pub inertia_kg_m2: [f64; 3],
}

/// Symmetric joint friction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// Coulomb level, N m.
    pub coulomb_n_m: f64,
    /// Viscous coefficient, N m s/rad.
    pub viscous_n_m_s_per_rad: f64,
}

/// Surface and contact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    /// The geometry.
    pub surface: SurfaceKind,
    /// Where it is.
    pub placement: SurfacePlacement,
    /// The contact law.
    pub contact: ContactParams,
}

/// What the controller is asked to do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Desired contact force, N (> 0).
    pub force_desired_n: f64,
    /// How far inside the surface (along the force axis) the controller's wall estimate lies,
    /// relative to the true nominal surface, m (the paper: 0.03).
    pub wall_estimate_offset_m: f64,
    /// The motion along the surface: its speed and start (and, without a surface path, its
    /// length along the placement's path direction).
    pub path: PathSpec,
    /// A path drawn on the part (a polyline, points or a raster, projected onto the surface);
    /// the task frame and the tool orientation follow the surface along it.
    #[serde(default)]
    pub surface_path: Option<crate::control::SurfacePathSpec>,
    /// A ramp or parabola added to the desired force (default: constant).
    #[serde(default)]
    pub force_profile: crate::control::ForceProfile,
}

/// Constant-speed motion along the surface's path direction from the start point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// When the motion starts, s.
    pub start_time_s: f64,
    /// Speed, m/s.
    pub speed_m_per_s: f64,
    /// Length, m (the straight path's; a surface path has its own).
    #[serde(default)]
    pub length_m: Option<f64>,
}

/// Physics settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Physics rate, Hz (an integer multiple of the control rate).
    #[serde(default = "default_physics_rate")]
    pub physics_rate_hz: f64,
    /// Integrator.
    #[serde(default)]
    pub integrator: Integrator,
    /// Stop with an error if the true contact force exceeds this, N (default: 100 f_d, at
    /// least 2000 N).
    #[serde(default)]
    pub runaway_force_n: Option<f64>,
}

fn default_physics_rate() -> f64 {
    10_000.0
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            physics_rate_hz: default_physics_rate(),
            integrator: Integrator::default(),
            runaway_force_n: None,
        }
    }
}

/// The `[hardware]` section of a scenario (built for an arm by `crate::sim::hardware`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareSpec {
    /// Encoder counts per motor revolution (after quadrature); absent: exact angles.
    #[serde(default)]
    pub encoder_counts_per_rev: Option<f64>,
    /// Cut-off of the low-pass on the differenced joint rates and accelerations, Hz; absent:
    /// raw differences.
    #[serde(default)]
    pub joint_rate_filter_hz: Option<f64>,
    /// Control periods between computing a torque and applying it.
    #[serde(default)]
    pub compute_delay_steps: u32,
    /// Per-joint torque limits of the drives, N m; absent: unlimited.
    #[serde(default)]
    pub torque_limit_n_m: Option<Vec<f64>>,
}

/// A problem with a scenario file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Cannot read it.
    // The OS error is the source: `{:#}` (anyhow) prints it after this, once.
    #[error("{path}: cannot read the scenario")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// TOML syntax, unknown key or wrong type (the message carries line and column).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// toml's message.
        message: String,
    },
    /// A value out of range.
    #[error("{file}:{line}:{column}: {field}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// 1-based line (0: unknown).
        line: usize,
        /// 1-based column (0: unknown).
        column: usize,
        /// Dotted path of the field.
        field: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A parameter set from outside the file (a sweep) is unknown or out of range.
    #[error("{file}: parameter {field}: {message}")]
    Parameter {
        /// The scenario file.
        file: String,
        /// The parameter name(s).
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// A parsed scenario with where it came from (for relative paths and messages).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedScenario {
    /// The scenario.
    pub scenario: Scenario,
    /// File name for messages.
    pub source_name: String,
    /// Directory relative paths are resolved against.
    pub base_dir: PathBuf,
    /// The TOML text (for locating fields in later errors, and to record with results).
    pub text: String,
}

impl LoadedScenario {
    /// An `Invalid` error for `field`, located in the text.
    pub fn invalid(&self, field: &str, message: impl Into<String>) -> ScenarioError {
        let (line, column) = locate(&self.text, field).unwrap_or((0, 0));
        ScenarioError::Invalid {
            file: self.source_name.clone(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// Reads, parses and validates a scenario file.
pub fn load_file(path: &Path) -> Result<LoadedScenario, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_str(&text, &path.display().to_string(), &base)
}

/// Parses and validates scenario text; `base_dir` resolves relative URDF paths.
pub fn load_str(text: &str, source_name: &str, base_dir: &Path) -> Result<LoadedScenario, ScenarioError> {
    let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
        file: source_name.to_string(),
        message: e.to_string(),
    })?;
    let loaded = LoadedScenario {
        scenario,
        source_name: source_name.to_string(),
        base_dir: base_dir.to_path_buf(),
        text: text.to_string(),
    };
    validate(&loaded)?;
    Ok(loaded)
}

/// 1-based (line, column) of the value at a dotted path (`a.b[2].c`) in TOML text; the
/// deepest existing prefix when the full path is absent.
pub fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut span = doc.span();
    let mut table = Some(doc.get_ref());
    for part in path.split('.') {
        let (key, index) = match part.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        let Some(t) = table else { break };
        let Some((_, value)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        span = value.span();
        table = None;
        let mut current = value.get_ref();
        if let Some(i) = index
            && let toml::de::DeValue::Array(a) = current
            && let Some(item) = a.get(i)
        {
            span = item.span();
            current = item.get_ref();
        }
        if let toml::de::DeValue::Table(t) = current {
            table = Some(t);
        }
    }
    let before = &text[..span.start.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    Some((line, column))
}

pub mod builtin;
mod overrides;
mod validate;

pub use overrides::with_overrides;
use validate::validate;

#[cfg(test)]
mod tests;
