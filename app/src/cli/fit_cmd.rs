//! `forcelab fit LOG --scenario PRIOR --out FITTED.toml`: the contact and the sensor fitted to a
//! log of the robot (sim-core's `fit`: the equation-error stage, then the output-error
//! refinement of the contact and the sensor), printed as a table or JSON,
//! and the prior scenario written with the fitted values.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

use anyhow::Context;
use sim_core::fit::{FitOptions, FitReport};
use sim_core::measured::LogOptions;

/// `forcelab fit`.
#[derive(Debug, clap::Args)]
pub struct FitCommand {
    /// The log: a CSV with `time_s`, `q_<joint>` per joint, `force_x_n`, `force_y_n`,
    /// `force_z_n` (optionally `qd_<joint>`, `tau_<joint>`, `torque_x_nm`...), a ForceLab
    /// trace (`forcelab run --csv`) or recording (`forcelab run --rrd`, .rrd), or a ROS 2 bag
    /// in MCAP (.mcap: JointState and WrenchStamped).
    log: PathBuf,
    /// The prior scenario: the robot, the tool, the kind of surface and a rough placement
    /// (a file or builtin:NAME).
    #[arg(long)]
    scenario: PathBuf,
    /// The fitted scenario to write (the prior with the fitted values and a comment block).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Write report.md and its figures (the contact law's force before and after the fit, the
    /// residual, the correlation matrix) into this folder.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    #[command(flatten)]
    log_args: LogArgs,
    /// Hold a parameter at the prior (its name as the report gives it).
    #[arg(long = "fix", value_name = "NAME")]
    fix: Vec<String>,
    /// The longest sensor delay searched, ms.
    #[arg(long, default_value_t = 20.0)]
    max_delay_ms: f64,
    /// The zero-phase low-pass on the joint angles before they are differentiated into rates
    /// (when the log has no `qd_` columns), Hz. Lower it for coarse encoders; the damping
    /// needs the penetration's rate up to the contact's own frequencies.
    #[arg(long, default_value_t = 200.0)]
    rate_cutoff_hz: f64,
    /// A sample with more force than this along the normal is in contact, N.
    #[arg(long, default_value_t = 2.0)]
    contact_threshold_n: f64,
    /// Only the equation-error stage: no output-error refinement (the contact law and the
    /// sensor simulated along the log's motion) of the contact and the sensor.
    #[arg(long)]
    equation_error_only: bool,
}

/// How to read a log: the options `fit` and `compare` share.
#[derive(Debug, clap::Args)]
pub(crate) struct LogArgs {
    /// A log column with another name: CHANNEL=COLUMN (`time_s=stamp`, `q_elbow=pos_2`).
    #[arg(long = "map", value_name = "CHANNEL=COLUMN", value_parser = crate::args::parse_map)]
    map: Vec<(String, String)>,
    /// The link the force sensor is fixed to, when the log's wrench is in its axes (default:
    /// the robot's base frame).
    #[arg(long, value_name = "LINK")]
    wrench_frame: Option<String>,
    /// A bag's sensor_msgs/msg/JointState topic (default: the one topic of that type).
    #[arg(long, value_name = "TOPIC")]
    joint_topic: Option<String>,
    /// A bag's geometry_msgs/msg/WrenchStamped topic (default: the one topic of that type).
    #[arg(long, value_name = "TOPIC")]
    wrench_topic: Option<String>,
}

impl LogArgs {
    /// The reader's options.
    pub(crate) fn options(&self) -> LogOptions {
        LogOptions {
            map: self.map.clone(),
            wrench_frame: self.wrench_frame.clone(),
            joint_topic: self.joint_topic.clone(),
            wrench_topic: self.wrench_topic.clone(),
        }
    }
}

/// The fit's options from the command line, each checked (with the flag's own name).
fn fit_options(cmd: &FitCommand) -> anyhow::Result<FitOptions> {
    // The flags' own names in the CLI's messages; the rest (the --fix names) as Python's.
    if !(cmd.max_delay_ms.is_finite() && cmd.max_delay_ms >= 0.0) {
        anyhow::bail!("--max-delay-ms {}: expected a delay >= 0 ms", cmd.max_delay_ms);
    }
    if !(cmd.contact_threshold_n.is_finite() && cmd.contact_threshold_n > 0.0) {
        anyhow::bail!(
            "--contact-threshold-n {}: expected a force > 0 N",
            cmd.contact_threshold_n
        );
    }
    if !(cmd.rate_cutoff_hz.is_finite() && cmd.rate_cutoff_hz > 0.0) {
        anyhow::bail!("--rate-cutoff-hz {}: expected a frequency > 0 Hz", cmd.rate_cutoff_hz);
    }
    let mut fit_options = FitOptions {
        fixed: cmd.fix.clone(),
        equation_error_only: cmd.equation_error_only,
        ..FitOptions::default()
    };
    fit_options.contact.max_delay_s = cmd.max_delay_ms * 1e-3;
    fit_options.contact.contact_force_n = cmd.contact_threshold_n;
    fit_options.contact.rate_cutoff_hz = cmd.rate_cutoff_hz;
    fit_options.contact.free_force_n = cmd.contact_threshold_n.min(1.0);
    fit_options.check().map_err(anyhow::Error::msg)?;
    Ok(fit_options)
}

/// Runs the fit and writes the report (and the fitted scenario).
pub fn run(cmd: FitCommand, out: &mut impl Write) -> anyhow::Result<()> {
    let fit_options = fit_options(&cmd)?;
    let prior = crate::scenarios::load(&cmd.scenario)?;
    let (model, _) = sim_core::tuning::build_model(&prior, &[])?;
    let joints: Vec<String> = model.plant.model.joints.iter().map(|j| j.name.clone()).collect();
    let options = cmd.log_args.options();
    let started = std::time::Instant::now();
    // A spinner naming the phase (indicatif draws only to a terminal); Ctrl-C stops the fit at
    // the next phase, keeping the contact stage's result once it has one.
    let interrupted = crate::cli::run_cmd::interrupt_flag();
    let bar = indicatif::ProgressBar::new_spinner();
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar.set_message(format!("reading {}", cmd.log.display()));
    let log = crate::record::as_log::read_log(&cmd.log, &joints, &options);
    let read_s = started.elapsed().as_secs_f64();
    let fitted = log.map_err(anyhow::Error::from).and_then(|log| {
        if interrupted.load(Ordering::SeqCst) {
            anyhow::bail!(
                "{}: interrupted (Ctrl-C) after reading the log: nothing was fitted",
                log.source
            );
        }
        let report = sim_core::fit::fit_with(&model, &log, &fit_options, &mut |phase| {
            bar.set_message(format!("fitting: {}", phase.text()));
            !interrupted.load(Ordering::SeqCst)
        })?;
        Ok((log, report))
    });
    bar.finish_and_clear();
    let (log, report) = fitted?;
    if interrupted.load(Ordering::SeqCst) {
        eprintln!("interrupted (Ctrl-C): {}", report.stage);
    }
    let fit_s = started.elapsed().as_secs_f64() - read_s;
    if let Some(path) = &cmd.out {
        let text = sim_core::fit::fitted_scenario(&prior, &model, &report)?;
        std::fs::write(path, text).with_context(|| format!("cannot write the fitted scenario {}", path.display()))?;
    }
    if let Some(dir) = &cmd.report {
        let prediction = sim_core::fit::prediction(&model, &log, &report, &fit_options)?;
        crate::cli::fit_report::write(dir, &report, &prediction, &prior.source_name)?;
    }
    if cmd.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        write_table(&report, cmd.out.as_deref(), out)?;
        writeln!(out, "timing: read the log in {read_s:.2} s, fitted in {fit_s:.2} s")?;
    }
    Ok(())
}

/// The report as a table a person reads.
fn write_table(report: &FitReport, fitted: Option<&std::path::Path>, out: &mut impl Write) -> anyhow::Result<()> {
    let r = &report.residual;
    writeln!(
        out,
        "fit of {} ({} samples), {} stage",
        report.log, report.samples, report.stage
    )?;
    writeln!(
        out,
        "  samples: {} in contact, {} away from the surface, {} sliding; residual sigma {:.4} N, RMS {:.4} N",
        r.samples_in_contact, r.samples_free, r.samples_sliding, r.sigma_n, r.rms_n
    )?;
    for note in &report.log_notes {
        writeln!(out, "  note: {note}")?;
    }
    writeln!(
        out,
        "  {:<52} {:>14} {:>11} {:>14}  unit",
        "parameter", "value", "std", "prior"
    )?;
    for p in &report.parameters {
        let std = p.std.map_or("-".to_string(), |s| format!("{s:.3e}"));
        writeln!(
            out,
            "  {:<52} {:>14.6e} {:>11} {:>14.6e}  {}",
            p.name, p.value, std, p.prior, p.unit
        )?;
        if !p.identifiable {
            writeln!(out, "      not identifiable, left at the prior: {}", p.note)?;
        }
    }
    if let Some(path) = fitted {
        writeln!(out, "wrote {}", path.display())?;
    }
    Ok(())
}
