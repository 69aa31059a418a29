//! `forcelab model inspect|dynamics|bench|energy`: the robot model from the command line.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};
use sim_core::dynamics::{DynamicsWorkspace, crba, gravity_torque, rnea};
use sim_core::plant::Integrator;
use sim_core::{ModelOptions, RobotModel};

#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Joints, links, masses, limits and drive (rotor) data.
    Inspect {
        #[command(flatten)]
        model: ModelArgs,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Gravity torque, inverse dynamics and mass matrix at one or more states, as JSON.
    Dynamics {
        #[command(flatten)]
        model: ModelArgs,
        /// Joint angles, rad, comma-separated.
        #[arg(long, allow_hyphen_values = true, conflicts_with = "states")]
        q: Option<String>,
        /// Joint rates, rad/s, comma-separated (default zeros).
        #[arg(long, allow_hyphen_values = true, conflicts_with = "states")]
        qd: Option<String>,
        /// Joint accelerations, rad/s^2, comma-separated (default zeros).
        #[arg(long, allow_hyphen_values = true, conflicts_with = "states")]
        qdd: Option<String>,
        /// A JSON file holding a list of {"q": [..], "qd": [..], "qdd": [..]}.
        #[arg(long)]
        states: Option<PathBuf>,
    },
    /// Forward kinematics: every link's world position and axes at joint angles Q.
    Fk {
        #[command(flatten)]
        model: ModelArgs,
        /// Joint angles, rad, comma-separated.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
    },
    /// Median time per call of RNEA, CRBA and forward dynamics over random states.
    Bench {
        #[command(flatten)]
        model: ModelArgs,
        /// Calls per algorithm.
        #[arg(long, default_value_t = 200_000)]
        iters: usize,
    },
    /// Draws the arm with its meshes at joint values Q into a PNG (offscreen, framed
    /// automatically).
    Render {
        #[command(flatten)]
        model: ModelArgs,
        /// Joint values (rad or m), comma-separated, in the order `inspect` lists; default: 0
        /// for each joint (clamped into its limits).
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// Output PNG.
        #[arg(long)]
        out: PathBuf,
        /// Image size, WIDTHxHEIGHT pixels.
        #[arg(long, default_value = "960x720", value_parser = crate::args::parse_size)]
        size: (u32, u32),
        /// Camera: yaw=DEG,pitch=DEG,distance=M,fov=DEG,target=X;Y;Z (any subset).
        #[arg(long)]
        camera: Option<String>,
    },
    /// Energy drift of the free, frictionless arm (a check of the integrator).
    Energy {
        #[command(flatten)]
        model: ModelArgs,
        /// Simulated time, s.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Physics step, s.
        #[arg(long, default_value_t = 1e-4)]
        dt: f64,
        /// semi-implicit-euler or rk4.
        #[arg(long, default_value = "semi-implicit-euler", value_parser = parse_integrator)]
        integrator: Integrator,
    },
}

/// clap's parser for `--integrator`.
fn parse_integrator(text: &str) -> Result<Integrator, String> {
    match text {
        "semi-implicit-euler" => Ok(Integrator::SemiImplicitEuler),
        "rk4" => Ok(Integrator::Rk4),
        other => Err(format!("{other:?}: expected semi-implicit-euler or rk4")),
    }
}

#[derive(Debug, Args)]
pub struct ModelArgs {
    /// The URDF file, or a xacro file (`.xacro`, expanded by the `xacro` program).
    urdf: PathBuf,
    /// Lock a joint at an angle (rad), e.g. --lock joint4=0; repeat for several.
    #[arg(long = "lock", value_name = "JOINT=RAD")]
    locks: Vec<String>,
    /// Leave the drives' rotor inertia out of the dynamics.
    #[arg(long)]
    no_rotor_inertia: bool,
    /// Where a ROS package's files are, for `package://NAME/...` mesh URIs (tried before
    /// ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and the folders above the URDF); repeat for several.
    #[arg(long = "package-path", value_name = "NAME=DIR")]
    package_paths: Vec<String>,
    /// Refuse a link whose inertia breaks the triangle inequality instead of loading the
    /// nearest physical inertia with a warning.
    #[arg(long)]
    strict_inertia: bool,
    /// An argument for a xacro file, NAME:=VALUE (as `xacro` takes it); repeat for several.
    #[arg(long = "xacro-arg", value_name = "NAME:=VALUE")]
    xacro_args: Vec<String>,
}

impl ModelArgs {
    fn options(&self) -> anyhow::Result<ModelOptions> {
        let mut locked = Vec::new();
        for l in &self.locks {
            let Some((name, angle)) = l.split_once('=') else {
                bail!("--lock {l:?}: expected JOINT=RADIANS, e.g. --lock joint4=0");
            };
            let angle: f64 = angle
                .trim()
                .parse()
                .with_context(|| format!("--lock {l:?}: '{angle}' is not a number of radians"))?;
            locked.push((name.trim().to_string(), angle));
        }
        Ok(ModelOptions {
            locked_joints: locked,
            rotor_inertia: !self.no_rotor_inertia,
            ..ModelOptions::default()
        })
    }

    fn load(&self, rotor: Option<bool>) -> anyhow::Result<RobotModel> {
        let mut options = self.options()?;
        if let Some(r) = rotor {
            options.rotor_inertia = r;
        }
        let source = Source {
            package_paths: &self.package_paths,
            xacro_args: &self.xacro_args,
        };
        load_model(&self.urdf, &options, &source, self.strict_inertia)
    }
}

/// Where a description's files come from: the `--package-path` and `--xacro-arg` texts.
pub struct Source<'a> {
    /// `NAME=DIR` texts.
    pub package_paths: &'a [String],
    /// `NAME:=VALUE` texts.
    pub xacro_args: &'a [String],
}

/// Parses the `--xacro-arg NAME:=VALUE` arguments.
pub fn parse_xacro_args(args: &[String]) -> anyhow::Result<Vec<(String, String)>> {
    args.iter()
        .map(|a| sim_core::urdf::parse_xacro_arg(a).map_err(|e| anyhow::anyhow!("--xacro-arg {e}")))
        .collect()
}

/// Parses the `--package-path NAME=DIR` arguments.
pub fn parse_package_paths(args: &[String]) -> anyhow::Result<Vec<(String, PathBuf)>> {
    args.iter()
        .map(|a| {
            sim_core::urdf::ResolveOptions::parse_package_path(a).map_err(|e| anyhow::anyhow!("--package-path {e}"))
        })
        .collect()
}

fn load_model(
    path: &Path,
    options: &ModelOptions,
    source: &Source<'_>,
    strict_inertia: bool,
) -> anyhow::Result<RobotModel> {
    let desc = sim_core::urdf::load_description_file(
        path,
        parse_package_paths(source.package_paths)?,
        &parse_xacro_args(source.xacro_args)?,
    )?;
    if strict_inertia {
        desc.strict_inertia()?;
    }
    Ok(RobotModel::from_description(&desc, options)?)
}

pub fn run(cmd: ModelCommand, out: &mut impl Write) -> anyhow::Result<()> {
    match cmd {
        ModelCommand::Inspect { model, json } => super::model_inspect::inspect(&model.load(None)?, json, out),
        ModelCommand::Dynamics {
            model,
            q,
            qd,
            qdd,
            states,
        } => {
            let rigid = model.load(Some(false))?;
            let states = match (states, q) {
                (Some(path), _) => read_states(&path, rigid.dof())?,
                (None, Some(q)) => vec![state_from_args(&q, qd.as_deref(), qdd.as_deref(), rigid.dof())?],
                (None, None) => bail!("give the state with --q (and optionally --qd, --qdd), or a file with --states"),
            };
            let with_rotor = model.load(Some(true))?;
            dynamics(&rigid, &with_rotor, &states, out)
        }
        ModelCommand::Bench { model, iters } => {
            // Loading (URDF, meshes, model) timed on a cold mesh cache: the first load in this process.
            let t0 = Instant::now();
            let m = model.load(None)?;
            let load_ms = t0.elapsed().as_secs_f64() * 1e3;
            writeln!(out, "load_ms {load_ms:.1}")?;
            super::model_tools::bench(&m, iters, out)
        }
        ModelCommand::Fk { model, q } => {
            let m = model.load(None)?;
            let q = parse_list("q", &q, m.dof())?;
            fk(&m, &q, out)
        }
        ModelCommand::Render {
            model,
            q,
            out: png,
            size,
            camera,
        } => {
            let m = model.load(None)?;
            let q = match q {
                Some(text) => parse_list("q", &text, m.dof())?,
                None => m.joints.iter().map(|j| 0.0_f64.clamp(j.lower, j.upper)).collect(),
            };
            super::model_tools::render(&m, &q, &png, size, camera.as_deref(), out)
        }
        ModelCommand::Energy {
            model,
            seconds,
            dt,
            integrator,
        } => {
            if !(dt > 0.0 && seconds > 0.0 && seconds / dt <= 1e8) {
                bail!("--dt {dt} and --seconds {seconds}: both must be positive with at most 1e8 steps");
            }
            super::model_tools::energy(&model.load(None)?, seconds, dt, integrator, out)
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateIn {
    q: Vec<f64>,
    #[serde(default)]
    qd: Option<Vec<f64>>,
    #[serde(default)]
    qdd: Option<Vec<f64>>,
}

struct JointState {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

fn parse_list(field: &str, text: &str, dof: usize) -> anyhow::Result<Vec<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .enumerate()
        .map(|(i, s)| {
            let v: f64 = s
                .trim()
                .parse()
                .with_context(|| format!("--{field}: entry {} '{}' is not a number", i + 1, s.trim()))?;
            if !v.is_finite() {
                bail!("--{field}: entry {} is {v}; expected a finite number", i + 1);
            }
            Ok(v)
        })
        .collect::<anyhow::Result<_>>()?;
    if values.len() != dof {
        bail!("--{field}: {} values given, the model has {dof} joints", values.len());
    }
    Ok(values)
}

fn state_from_args(q: &str, qd: Option<&str>, qdd: Option<&str>, dof: usize) -> anyhow::Result<JointState> {
    Ok(JointState {
        q: parse_list("q", q, dof)?,
        qd: qd
            .map(|t| parse_list("qd", t, dof))
            .transpose()?
            .unwrap_or_else(|| vec![0.0; dof]),
        qdd: qdd
            .map(|t| parse_list("qdd", t, dof))
            .transpose()?
            .unwrap_or_else(|| vec![0.0; dof]),
    })
}

fn read_states(path: &Path, dof: usize) -> anyhow::Result<Vec<JointState>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read states file {}", path.display()))?;
    parse_states(&text, path, dof).map(|states| {
        states
            .into_iter()
            .map(|(q, qd, qdd)| JointState { q, qd, qdd })
            .collect()
    })
}

/// One state's (q, qd, qdd).
pub type StateValues = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The states of a `--states` file: (q, qd, qdd) each of `dof` values, finite and of a size a
/// joint can have (|q| <= 1000 rad, |qd| <= 1e4 rad/s, |qdd| <= 1e6 rad/s^2); errors name the
/// file, the state and the field.
pub fn parse_states(text: &str, path: &Path, dof: usize) -> anyhow::Result<Vec<StateValues>> {
    let raw: Vec<StateIn> = serde_json::from_str(text).with_context(|| {
        format!(
            "{}: expected a JSON list of {{\"q\": [..], \"qd\": [..], \"qdd\": [..]}}",
            path.display()
        )
    })?;
    if raw.is_empty() {
        bail!("{}: the list of states is empty", path.display());
    }
    raw.into_iter()
        .enumerate()
        .map(|(k, s)| {
            let check = |field: &str, v: Option<Vec<f64>>, limit: f64| -> anyhow::Result<Vec<f64>> {
                let v = v.unwrap_or_else(|| vec![0.0; dof]);
                if v.len() != dof {
                    bail!(
                        "{}: state {k}: \"{field}\" has {} values, the model has {dof} joints",
                        path.display(),
                        v.len()
                    );
                }
                if let Some(bad) = v.iter().find(|x| !(x.is_finite() && x.abs() <= limit)) {
                    bail!(
                        "{}: state {k}: \"{field}\" value {bad}: expected a finite number of at most {limit:e} in size",
                        path.display()
                    );
                }
                Ok(v)
            };
            Ok((
                check("q", Some(s.q), 1e3)?,
                check("qd", s.qd, 1e4)?,
                check("qdd", s.qdd, 1e6)?,
            ))
        })
        .collect()
}

#[derive(Serialize)]
struct DynamicsOut<'a> {
    q: &'a [f64],
    qd: &'a [f64],
    qdd: &'a [f64],
    gravity_torque: Vec<f64>,
    rigid_tau: Vec<f64>,
    rigid_mass_matrix: Vec<Vec<f64>>,
    rotor_inertia: Vec<f64>,
    tau_with_rotor_inertia: Vec<f64>,
    mass_matrix_with_rotor_inertia: Vec<Vec<f64>>,
}

fn dynamics(
    rigid: &RobotModel,
    with_rotor: &RobotModel,
    states: &[JointState],
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let n = rigid.dof();
    let mut ws = DynamicsWorkspace::new(rigid);
    let mut results = Vec::with_capacity(states.len());
    for s in states {
        let g = gravity_torque(rigid, &mut ws, &s.q);
        let tau = rnea(rigid, &mut ws, &s.q, &s.qd, &s.qdd, &[]);
        let m = crba(rigid, &mut ws, &s.q).to_rows();
        let tau_r = rnea(with_rotor, &mut ws, &s.q, &s.qd, &s.qdd, &[]);
        let m_r = crba(with_rotor, &mut ws, &s.q).to_rows();
        results.push(DynamicsOut {
            q: &s.q,
            qd: &s.qd,
            qdd: &s.qdd,
            gravity_torque: g[..n].to_vec(),
            rigid_tau: tau[..n].to_vec(),
            rigid_mass_matrix: m,
            rotor_inertia: with_rotor.armature[..n].to_vec(),
            tau_with_rotor_inertia: tau_r[..n].to_vec(),
            mass_matrix_with_rotor_inertia: m_r,
        });
    }
    serde_json::to_writer_pretty(&mut *out, &results)?;
    writeln!(out)?;
    Ok(())
}

#[derive(Serialize)]
struct LinkPose<'a> {
    link: &'a str,
    position_m: [f64; 3],
    x_axis: [f64; 3],
    y_axis: [f64; 3],
    z_axis: [f64; 3],
}

fn fk(model: &RobotModel, q: &[f64], out: &mut impl Write) -> anyhow::Result<()> {
    let mut ws = DynamicsWorkspace::new(model);
    sim_core::dynamics::forward_kinematics(model, &mut ws, q);
    let poses: Vec<LinkPose<'_>> = model
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let x = sim_core::dynamics::link_pose(model, &ws, i);
            LinkPose {
                link: &l.name,
                position_m: x.translation.to_array(),
                x_axis: x.rotation.x_axis.to_array(),
                y_axis: x.rotation.y_axis.to_array(),
                z_axis: x.rotation.z_axis.to_array(),
            }
        })
        .collect();
    serde_json::to_writer_pretty(&mut *out, &poses)?;
    writeln!(out)?;
    Ok(())
}
