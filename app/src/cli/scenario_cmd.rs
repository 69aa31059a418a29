//! `forcelab scenario new`: a runnable, commented scenario for the user's own arm (the rules
//! are sim-core's [`sim_core::generate`]).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Subcommand;
use sim_core::generate::{NewScenarioOptions, NewTask, new_scenario};

#[derive(Debug, Subcommand)]
pub enum ScenarioCommand {
    /// Writes a scenario of one of the paper's tasks for the arm in a URDF: the tool link, a
    /// surface placed where the whole path is reachable at a well-conditioned pose, gains from
    /// the arm's inertia, gamma within the stability bound.
    New {
        /// The robot's URDF.
        #[arg(long)]
        urdf: PathBuf,
        /// flat, crack, sinusoid or curved.
        #[arg(long, value_parser = NewTask::parse)]
        task: NewTask,
        /// The link the tool is mounted on (default: the tip of the longest arm chain).
        #[arg(long)]
        tool_link: Option<String>,
        /// Desired contact force, N.
        #[arg(long, default_value_t = 20.0)]
        force_desired: f64,
        /// Where a ROS package's files are (`package://NAME/...` URIs); repeat for several.
        #[arg(long = "package-path", value_name = "NAME=DIR")]
        package_paths: Vec<String>,
        /// The user's part (STL, OBJ, COLLADA) as the surface: placed where the task's surface
        /// would be, with a raster over its middle.
        #[arg(long)]
        workpiece: Option<PathBuf>,
        /// The workpiece file's units in metres (0.001 for millimetres).
        #[arg(long, default_value_t = 1.0, requires = "workpiece")]
        workpiece_scale: f64,
        /// Refuse a link whose inertia breaks the triangle inequality instead of loading the
        /// nearest physical inertia with a warning.
        #[arg(long)]
        strict_inertia: bool,
        /// An argument for a xacro description, NAME:=VALUE; repeat for several (written into
        /// the scenario as `robot.xacro_args`).
        #[arg(long = "xacro-arg", value_name = "NAME:=VALUE")]
        xacro_args: Vec<String>,
        /// The scenario file to write.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs the command.
pub fn run(cmd: ScenarioCommand, out: &mut impl Write) -> anyhow::Result<()> {
    let ScenarioCommand::New {
        urdf,
        task,
        tool_link,
        force_desired,
        package_paths,
        workpiece,
        workpiece_scale,
        strict_inertia,
        xacro_args,
        out: path,
    } = cmd;
    if !(force_desired.is_finite() && force_desired > 0.0) {
        bail!("--force-desired {force_desired}: expected a positive force in N");
    }
    let package_paths = super::model_cmd::parse_package_paths(&package_paths)?;
    // The scenario names the URDF (and the package folders) relative to where it is written.
    let scenario_dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let urdf_in_scenario = relative_to(&urdf, scenario_dir)?;
    let package_in_scenario = package_paths
        .iter()
        .map(|(name, dir)| Ok((name.clone(), PathBuf::from(relative_to(dir, scenario_dir)?))))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let workpiece = match workpiece {
        Some(file) => Some(sim_core::generate::WorkpieceOption {
            in_scenario: relative_to(&file, scenario_dir)?,
            path: file,
            scale: workpiece_scale,
        }),
        None => None,
    };
    let options = NewScenarioOptions {
        task,
        tool_link,
        force_desired_n: force_desired,
        package_paths,
        xacro_args: super::model_cmd::parse_xacro_args(&xacro_args)?,
        workpiece,
        strict_inertia,
    };
    let generated = match new_scenario(&urdf, &urdf_in_scenario, &options) {
        Ok(g) => g,
        Err(e) => {
            let mut message = format!("{}: cannot generate a scenario: {}", urdf.display(), e.message);
            if let Some(draft) = &e.draft {
                let draft_path = path.with_extension("draft.toml");
                crate::export::write_atomic(&draft_path, draft.as_bytes())?;
                message += &format!("\n(the draft is in {} for hand tuning)", draft_path.display());
            }
            bail!(message);
        }
    };
    let mut text = generated.toml;
    if !package_in_scenario.is_empty() {
        // The generator wrote the folders as given; the scenario needs them relative to itself.
        // The entry whole (`"NAME" = "DIR"`): a folder spelled as its package's name must not
        // rewrite the name too.
        for ((name, given), (_, rel)) in options.package_paths.iter().zip(&package_in_scenario) {
            text = text.replace(
                &format!("{name:?} = {:?}", given.display().to_string()),
                &format!("{name:?} = {:?}", rel.display().to_string()),
            );
        }
    }
    crate::export::write_atomic(&path, text.as_bytes())?;
    writeln!(out, "wrote {}", path.display())?;
    for line in &generated.summary {
        writeln!(out, "  {line}")?;
    }
    for w in &generated.warnings {
        writeln!(out, "  warning: {w}")?;
    }
    Ok(())
}

/// `path` as the scenario in `dir` should name it: relative when both are under one root,
/// else absolute.
fn relative_to(path: &Path, dir: &Path) -> anyhow::Result<String> {
    let abs = path
        .canonicalize()
        .with_context(|| format!("{}: no such file or folder", path.display()))?;
    let base = dir
        .canonicalize()
        .with_context(|| format!("{}: the output folder does not exist", dir.display()))?;
    let a: Vec<_> = abs.components().collect();
    let b: Vec<_> = base.components().collect();
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common <= 1 {
        return Ok(abs.display().to_string());
    }
    let mut rel = PathBuf::new();
    for _ in common..b.len() {
        rel.push("..");
    }
    for c in &a[common..] {
        rel.push(c);
    }
    Ok(rel.display().to_string())
}
