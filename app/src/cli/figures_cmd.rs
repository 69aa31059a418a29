//! `forcelab figures`: runs the paper's scenarios and writes fig2.png ... fig8.png in the
//! paper's layout, the force-over-part pictures of the polishing scenarios (part-*.png), plus
//! report.md with each figure's metrics next to the paper's claims.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use rayon::prelude::*;
use sim_core::metrics::Metrics;
use sim_core::sim::Simulation;

/// (figure, scenario, kind, what the paper says). Kinds: `force` (force against time),
/// `position` (z against x, Fig. 4), `position_time` (the force-axis position against time,
/// Fig. 6), `experiment` (force above, position below, Figs. 7 and 8).
const FIGURES: &[(&str, &str, &str, &str)] = &[
    (
        "fig2",
        "paper-crack-no-integral",
        "force",
        "good force tracking on the flat; notable error along the crack",
    ),
    (
        "fig3",
        "paper-crack-integral",
        "force",
        "with the integral (gamma = 0.3) the crack is tracked well",
    ),
    (
        "fig4",
        "paper-crack-integral",
        "position",
        "the tip follows the real wall; the estimate lies 0.03 m inside",
    ),
    (
        "fig5",
        "paper-sinusoid",
        "force",
        "excellent force tracking on the sinusoid (gamma = 0.2)",
    ),
    (
        "fig6",
        "paper-sinusoid",
        "position_time",
        "excellent position tracking (the paper's layout: x against time)",
    ),
    (
        "fig7",
        "puma-flat-surface",
        "experiment",
        "~60 % overshoot at contact, settles to 20 N in ~2 s, within 20 % while moving",
    ),
    (
        "fig8",
        "puma-curved-sheet",
        "experiment",
        "~60 % overshoot at contact, settles to 20 N in ~2 s, within 20 % while moving",
    ),
    (
        "fig8-limit-cycle",
        "puma-curved-sheet-limit-cycle",
        "experiment",
        "not the reproduction: a sharp drive friction makes the force hunt while the arm stands",
    ),
    (
        "part-puma-door-panel",
        "puma-polish-door-panel",
        "part",
        "(no paper figure) force over the part: within 5 % RMS of f_d while moving",
    ),
    (
        "part-puma-turbine-blade",
        "puma-polish-turbine-blade",
        "part",
        "(no paper figure) force over the part: within 5 % RMS of f_d while moving",
    ),
    (
        "part-puma-weld-plate",
        "puma-grind-weld-plate",
        "part",
        "(no paper figure) force over the part: within 5 % RMS of f_d while moving",
    ),
    (
        "part-panda-door-panel",
        "panda-polish-door-panel",
        "part",
        "(no paper figure) force over the part: within 5 % RMS of f_d while moving",
    ),
    (
        "part-panda-turbine-blade",
        "panda-polish-turbine-blade",
        "part",
        "(no paper figure) force over the part: within 5 % RMS of f_d while moving",
    ),
    (
        "part-panda-weld-plate",
        "panda-grind-weld-plate",
        "part",
        "(no paper figure) force over the part: within 5 % RMS of f_d while moving",
    ),
];

struct Done {
    name: &'static str,
    sim: Simulation,
    metrics: Metrics,
    error: Option<String>,
    wall_s: f64,
}

/// The tolerances within which a Section 5 number counts as the paper's: overshoot "approximately
/// 60 %" as 40-80 %, settling "approximately two seconds" as 1-3 s, "within 20 %" while moving.
const OVERSHOOT_PERCENT_OK: std::ops::RangeInclusive<f64> = 40.0..=80.0;
const SETTLING_S_OK: std::ops::RangeInclusive<f64> = 1.0..=3.0;
const MOVING_PERCENT_MAX: f64 = 20.0;

/// The experiment rows against the paper's three numbers, each with its verdict.
fn experiments_against_the_paper(runs: &[Done]) -> String {
    let mut out = String::from(
        "\n## Section 5 against the paper\n\nAccepted: overshoot 40-80 % (paper: approximately 60 %), settling 1-3 s (approximately two seconds), worst error while moving at most 20 % of f_d.\n\n| experiment | overshoot | settling (5 %) | worst error moving |\n|---|---|---|---|\n",
    );
    let verdict = |ok: bool| if ok { "matches" } else { "DIFFERS" };
    for name in [
        "puma-flat-surface",
        "puma-curved-sheet",
        "puma-curved-sheet-limit-cycle",
    ] {
        let Some(d) = runs.iter().find(|d| d.name == name) else {
            continue;
        };
        let m = &d.metrics;
        let cell = |v: Option<f64>, unit: &str, ok: &dyn Fn(f64) -> bool| match v {
            Some(x) => format!("{x:.2} {unit}: {}", verdict(ok(x))),
            None => format!("none: {}", verdict(false)),
        };
        out.push_str(&format!(
            "| `{name}` | {} | {} | {} |\n",
            cell(m.overshoot_percent, "%", &|x| OVERSHOOT_PERCENT_OK.contains(&x)),
            cell(m.settling_time_s, "s", &|x| SETTLING_S_OK.contains(&x)),
            cell(m.max_abs_error_moving_percent, "%", &|x| x <= MOVING_PERCENT_MAX),
        ));
    }
    out
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.3} {unit}"))
}

/// Draws figure `fig` (of kind `kind`) of run `d` of scenario `name` into `dir`; its path.
fn draw_figure(dir: &Path, fig: &str, name: &str, kind: &str, d: &Done) -> anyhow::Result<PathBuf> {
    let what = match kind {
        "force" => "contact force",
        "position" => "tip against the wall",
        "position_time" => "position along the force axis",
        "part" => "force over the part",
        _ => "force and position",
    };
    let title = if kind == "part" {
        format!("{name}: {what}")
    } else {
        format!("{} ({}): {what}", fig.replace("fig", "Fig. "), name)
    };
    let path = dir.join(format!("{fig}.png"));
    let rows = &d.sim.data.trace.rows;
    match kind {
        "force" => crate::plot::force_figure(rows, &title, &path)?,
        "position" => crate::plot::position_figure(rows, &title, &path)?,
        "position_time" => crate::plot::position_time_figure(rows, &title, &path)?,
        "part" => crate::plot_part::force_over_part(&d.sim, &title, &path)?,
        _ => crate::plot::run_plot(rows, &format!("{} ({name})", fig.replace("fig", "Fig. ")), &path)?,
    }
    Ok(path)
}

pub fn run(dir: &Path, out: &mut impl Write) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    let mut names: Vec<&'static str> = FIGURES.iter().map(|f| f.1).collect();
    names.dedup();
    let t0 = Instant::now();
    let runs: Vec<anyhow::Result<Done>> = names
        .par_iter()
        .map(|&name| {
            let mut sim = crate::scenarios::build(Path::new(&format!("builtin:{name}")), &[])?;
            let t = Instant::now();
            let error = sim.run().err().map(|e| e.to_string());
            let metrics = sim.metrics();
            Ok(Done {
                name,
                sim,
                metrics,
                error,
                wall_s: t.elapsed().as_secs_f64(),
            })
        })
        .collect();
    let runs: Vec<Done> = runs.into_iter().collect::<anyhow::Result<_>>()?;
    let find = |name: &str| runs.iter().find(|d| d.name == name);
    let mut report = String::from("# ForceLab: the paper's figures, reproduced\n\n");
    report.push_str("Written by `forcelab figures`. Each row: the scenario behind the figure, the measured metrics, and what the paper reports. docs/paper-reproduction.md explains the numbers.\n\n");
    report.push_str("| figure | scenario | first contact | overshoot | settling (5 %) | steady error | RMS error moving | max error moving | contact losses | paper |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (fig, name, kind, claim) in FIGURES {
        let Some(d) = find(name) else { continue };
        let path = draw_figure(dir, fig, name, kind, d)?;
        let m = &d.metrics;
        report.push_str(&format!(
            "| [{fig}]({fig}.png) | `{name}` | {} | {} | {} | {:.3} N | {} | {} | {} | {claim} |\n",
            opt(m.first_contact_time_s, "s"),
            opt(m.overshoot_percent, "%"),
            opt(m.settling_time_s, "s"),
            m.steady_state_error_n,
            opt(m.rms_error_moving_n, "N"),
            opt(m.max_abs_error_moving_percent, "% of f_d"),
            m.contact_losses,
        ));
        writeln!(out, "wrote {}", path.display())?;
    }
    report.push_str(&experiments_against_the_paper(&runs));
    report.push_str("\n| scenario | simulated | wall time | error |\n|---|---|---|---|\n");
    for d in &runs {
        report.push_str(&format!(
            "| `{}` | {:.1} s | {:.3} s | {} |\n",
            d.name,
            d.sim.data.state.time_s,
            d.wall_s,
            d.error.as_deref().unwrap_or("none")
        ));
    }
    let report_path = dir.join("report.md");
    crate::export::write_atomic(&report_path, report.as_bytes())?;
    writeln!(
        out,
        "wrote {} ({} scenarios in {:.2} s)",
        report_path.display(),
        runs.len(),
        t0.elapsed().as_secs_f64()
    )?;
    Ok(())
}
