//! `forcelab compare LOG --scenario S [--out DIR] [--json]`: a log of the robot beside the
//! scenario's run made to follow the log's motion (or, `--scenario-motion`, its own; sim-core's
//! `compare`): the mismatch per channel as a table or JSON, and with
//! `--out` the channels as CSV, the mismatch as JSON and PNG overlays.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use sim_core::compare::{CompareOptions, Comparison};

/// `forcelab compare`.
#[derive(Debug, clap::Args)]
pub struct CompareCommand {
    /// The log (as `forcelab fit` reads it: a CSV, a ForceLab trace or recording, or a ROS 2
    /// bag).
    log: PathBuf,
    /// The scenario to run beside it (a file or builtin:NAME).
    #[arg(long)]
    scenario: PathBuf,
    /// Write compare.csv, mismatch.json, force.png, position.png and torque.png (when the log has
    /// torques) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the mismatch as JSON.
    #[arg(long)]
    json: bool,
    /// Write the log and the simulation side by side as a Rerun recording (.rrd): the arm and
    /// the part, every channel on the log's timeline, both tool paths on the part.
    #[arg(long, value_name = "FILE.rrd")]
    rrd: Option<PathBuf>,
    #[command(flatten)]
    log_args: crate::cli::fit_cmd::LogArgs,
    /// The force that marks the contact's onset, N.
    #[arg(long, default_value_t = 2.0)]
    contact_threshold_n: f64,
    /// Run the scenario's own start pose, path timing and length (default: the log's start
    /// pose, and the path's start time, speed and length fitted to the log's travel).
    #[arg(long)]
    scenario_motion: bool,
}

/// Runs the scenario, compares, writes.
pub fn run(cmd: CompareCommand, out: &mut impl Write) -> anyhow::Result<()> {
    if !(cmd.contact_threshold_n.is_finite() && cmd.contact_threshold_n > 0.0) {
        anyhow::bail!(
            "--contact-threshold-n {}: expected a force > 0 N",
            cmd.contact_threshold_n
        );
    }
    if let Some(dir) = &cmd.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut sim = crate::scenarios::build(&cmd.scenario, &[])?;
    let joints: Vec<String> = sim.model.plant.model.joints.iter().map(|j| j.name.clone()).collect();
    let options = cmd.log_args.options();
    let log = crate::record::as_log::read_log(&cmd.log, &joints, &options)?;
    let followed = if cmd.scenario_motion {
        None
    } else {
        let motion =
            sim_core::compare::log_motion(&sim.model, &log).map_err(|e| anyhow::anyhow!("{}: {e}", log.source))?;
        let loaded = sim_core::compare::following(&sim.model.loaded, &sim.model, &motion);
        sim = sim_core::sim::Simulation::new(loaded).with_context(|| {
            format!(
                "scenario {} made to follow the log's motion (--scenario-motion runs its own)",
                cmd.scenario.display()
            )
        })?;
        crate::scenarios::check_size(&sim)?;
        Some(motion)
    };
    sim.run()
        .with_context(|| format!("scenario {}", cmd.scenario.display()))?;
    let compare_options = CompareOptions {
        contact_force_n: cmd.contact_threshold_n,
        ..CompareOptions::default()
    };
    let mut comparison = sim_core::compare::compare(&sim.model, &log, &sim.data.trace, &compare_options)
        .map_err(|e| anyhow::anyhow!("{}: {e}", log.source))?;
    comparison.followed = followed;
    if let Some(dir) = &cmd.out {
        write_outputs(&comparison, dir)?;
    }
    if let Some(path) = &cmd.rrd {
        crate::record::comparison::write(&sim, &comparison, path)?;
    }
    if cmd.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&comparison)?)?;
    } else {
        write_table(&comparison, &log.source, &sim.model.loaded.source_name, out)?;
        for note in &log.notes {
            writeln!(out, "  note: {note}")?;
        }
    }
    Ok(())
}

/// The mismatch as a table.
fn write_table(c: &Comparison, log: &str, scenario: &str, out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(out, "{log} beside {scenario}")?;
    match &c.followed {
        Some(m) => writeln!(
            out,
            "  following the log's motion: its start pose, the path from {:.4} s at {:.5} m/s for {:.4} m (the log's path coordinate {:.3e} m RMS from that plan)",
            m.start_time_s, m.speed_m_per_s, m.travel_m, m.plan_rms_m
        )?,
        None => writeln!(out, "  the scenario's own start pose and path (--scenario-motion)")?,
    }
    let onset = |t: Option<f64>| t.map_or("none".to_string(), |t| format!("{t:.4} s"));
    writeln!(
        out,
        "  lag {:.4} s (the simulation's time plus the lag is the log's); contact onset: log {}, simulation {}",
        c.lag_s,
        onset(c.onset_log_s),
        onset(c.onset_sim_s)
    )?;
    writeln!(
        out,
        "  {:<28} {:>12} {:>10} {:>12} {:>8}  unit",
        "channel", "RMS", "NRMSE", "peak", "samples"
    )?;
    for m in &c.mismatch {
        writeln!(
            out,
            "  {:<28} {:>12.4e} {:>10.4} {:>12.4e} {:>8}  {}",
            m.name, m.rms, m.nrmse, m.peak, m.samples, m.unit
        )?;
    }
    Ok(())
}

/// compare.csv, mismatch.json and the figures in `dir`.
fn write_outputs(c: &Comparison, dir: &Path) -> anyhow::Result<()> {
    let mut csv = String::from("time_s");
    for ch in &c.channels {
        csv.push_str(&format!(",{0}_measured,{0}_simulated", ch.name));
    }
    csv.push('\n');
    // Every channel is on the same log times (the force's span is each one's).
    let rows = c.channels.iter().map(|ch| ch.time_s.len()).min().unwrap_or(0);
    for k in 0..rows {
        csv.push_str(&c.channels[0].time_s[k].to_string());
        for ch in &c.channels {
            csv.push_str(&format!(",{},{}", ch.measured[k], ch.simulated[k]));
        }
        csv.push('\n');
    }
    crate::export::write_atomic(&dir.join("compare.csv"), csv.as_bytes())?;
    crate::export::write_atomic(&dir.join("mismatch.json"), serde_json::to_string_pretty(c)?.as_bytes())?;
    let pick = |prefix: &str| {
        c.channels
            .iter()
            .filter(|ch| ch.name.starts_with(prefix))
            .collect::<Vec<_>>()
    };
    crate::plot::overlay_figure(
        &pick("force"),
        "normal force: log and simulation",
        &dir.join("force.png"),
    )?;
    crate::plot::overlay_figure(
        &pick("tip_"),
        "tool position: log and simulation",
        &dir.join("position.png"),
    )?;
    let torques = pick("tau_");
    if !torques.is_empty() {
        crate::plot::overlay_figure(&torques, "joint torques: log and simulation", &dir.join("torque.png"))?;
    }
    Ok(())
}
