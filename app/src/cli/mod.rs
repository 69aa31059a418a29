//! Command-line parsing and dispatch. Each subcommand lives in its own module and writes to the
//! given writer, so the integration tests can run the binary and read plain text or JSON.

mod compare_cmd;
mod figures_cmd;
mod fit_cmd;
mod fit_report;
mod model_cmd;
mod model_inspect;
pub use model_cmd::parse_states;
mod model_tools;
pub mod render_cmd;
pub mod run_cmd;
mod scenario_cmd;
mod stability_cmd;
mod sweep_cmd;
mod sweep_merge;
pub use sweep_cmd::parse_grid;
mod tune_cmd;
mod tune_plot;
mod tune_robust;
mod workpiece_cmd;

use std::io::Write;

use clap::{Parser, Subcommand};

/// ForceLab: simulate, tune and understand force-tracking impedance control on a robot arm.
#[derive(Debug, Parser)]
#[command(name = "forcelab", version, about)]
pub struct Cli {
    /// Without a command, the GUI opens on the default scenario.
    #[command(subcommand)]
    command: Option<Command>,
    /// Run scenarios and sweeps larger than the stated limits (50 million physics steps a
    /// run, 100 000 points a sweep or tuning) instead of refusing them.
    #[arg(long, global = true)]
    allow_large: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect and exercise a robot model (URDF).
    #[command(subcommand)]
    Model(model_cmd::ModelCommand),
    /// Run a scenario headless and print its metrics.
    #[command(after_long_help = crate::args::names_long_help())]
    Run {
        /// Scenario TOML file, or builtin:NAME.
        scenario: std::path::PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Write the trace (one row per control step) to this CSV file.
        #[arg(long)]
        csv: Option<std::path::PathBuf>,
        /// Plot force and position against time to this PNG.
        #[arg(long)]
        plot: Option<std::path::PathBuf>,
        /// Write a Rerun recording (.rrd) of the run.
        #[arg(long)]
        rrd: Option<std::path::PathBuf>,
        /// How the recording is stored: off writes about 1.7 times the bytes and costs the run
        /// least; lz4 is what Rerun's own file sink writes.
        #[arg(long, value_enum, default_value = "off", requires = "rrd")]
        rrd_compression: crate::record::RrdCompression,
        /// With --rrd: log N offscreen-rendered frames into the recording, evenly spaced in sim time.
        #[arg(long, value_name = "N", requires = "rrd")]
        frames: Option<u32>,
        /// Size of the --frames images, WIDTHxHEIGHT.
        #[arg(long, default_value = "640x360", value_parser = crate::args::parse_size)]
        frame_size: (u32, u32),
        /// Set a parameter for this run, NAME=VALUE (the names of `sweep --grid` and the GUI's
        /// `--set`: dotted scenario paths or their aliases); repeatable.
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = crate::args::parse_name_value)]
        set: Vec<(String, f64)>,
    },
    /// Create scenarios: `scenario new` writes one of the paper's tasks for any arm.
    #[command(subcommand)]
    Scenario(scenario_cmd::ScenarioCommand),
    /// Search gains (any run parameters) for the best objective within requirements and a
    /// stability margin, optionally robust over scenario variations.
    #[command(after_long_help = crate::args::names_long_help())]
    Tune(tune_cmd::TuneCommand),
    /// Generate the shipped workpieces, or check a mesh as a workpiece.
    #[command(subcommand)]
    Workpiece(workpiece_cmd::WorkpieceCommand),
    /// Open the desktop tuning GUI (the default without a command).
    #[command(after_long_help = crate::args::names_long_help())]
    Gui(crate::gui::GuiCommand),
    /// Simulate to a time and render the frame offscreen to a PNG (or time frames).
    Render(render_cmd::RenderCommand),
    /// Run a grid of scenario variants in parallel; one CSV row per run.
    #[command(after_long_help = crate::args::names_long_help())]
    Sweep(sweep_cmd::SweepCommand),
    /// Run every paper scenario and write fig2.png ... fig8.png and report.md.
    Figures {
        /// Output directory.
        #[arg(long, default_value = "figures")]
        out: std::path::PathBuf,
    },
    /// The force loop's characteristic polynomial, poles and bounds for a scenario.
    /// Fits the contact and the sensor to a log of the robot (equation-error stage).
    Fit(fit_cmd::FitCommand),
    /// A log of the robot beside the scenario's run: the mismatch per channel, overlays.
    Compare(compare_cmd::CompareCommand),
    #[command(after_long_help = crate::args::names_long_help())]
    Stability {
        /// Scenario TOML file, or builtin:NAME.
        scenario: std::path::PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Set a parameter first, NAME=VALUE (as `run --set`); repeatable.
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = crate::args::parse_name_value)]
        set: Vec<(String, f64)>,
        /// Check the small-signal bound by long simulated runs of this many seconds at the
        /// case that decides it: at 0.9x the bound the loop must ring down, at 1.1x not.
        #[arg(long, value_name = "SECONDS")]
        verify_s: Option<f64>,
        /// With --verify-s: also bisect the loop's own boundary with such runs.
        #[arg(long, requires = "verify_s")]
        own: bool,
    },
}

/// The worker threads of a sweep or a tuning: `jobs`, or every core.
fn worker_pool(jobs: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let threads = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        anyhow::bail!("--jobs 0: use at least one thread");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the worker threads: {e}"))
}

/// Runs the parsed command.
pub fn run(cli: Cli, out: &mut impl Write) -> anyhow::Result<()> {
    crate::scenarios::set_allow_large(cli.allow_large);
    let Some(command) = cli.command else {
        return crate::gui::run(
            crate::gui::GuiCommand {
                size: (1280, 720),
                ..Default::default()
            },
            out,
        );
    };
    match command {
        Command::Gui(cmd) => crate::gui::run(cmd, out),
        Command::Model(cmd) => model_cmd::run(cmd, out),
        Command::Scenario(cmd) => scenario_cmd::run(cmd, out),
        Command::Workpiece(cmd) => workpiece_cmd::run(cmd, out),
        Command::Run {
            scenario,
            json,
            csv,
            plot,
            rrd,
            rrd_compression,
            frames,
            frame_size,
            set,
        } => run_cmd::run(
            &scenario,
            &set,
            json,
            run_cmd::Outputs {
                csv: csv.as_ref(),
                plot: plot.as_ref(),
                rrd: rrd.as_ref(),
                rrd_compression,
                frames: frames.map(|n| (n, frame_size)),
            },
            out,
        ),
        Command::Render(cmd) => render_cmd::run(cmd, out),
        Command::Sweep(cmd) => sweep_cmd::run(cmd, out),
        Command::Tune(cmd) => tune_cmd::run(cmd, out),
        Command::Figures { out: dir } => figures_cmd::run(&dir, out),
        Command::Fit(cmd) => fit_cmd::run(cmd, out),
        Command::Compare(cmd) => compare_cmd::run(cmd, out),
        Command::Stability {
            scenario,
            json,
            set,
            verify_s,
            own,
        } => stability_cmd::stability(&scenario, &set, json, verify_s.map(|s| (s, own)), out),
    }
}
