//! `forcelab sweep`: a grid of scenario variants run in parallel (rayon), one CSV row per run,
//! deterministic whatever the number of threads; `--shard I/N` runs a deterministic part of the
//! grid (for Slurm array jobs or Kubernetes Indexed Jobs) and `sweep merge` joins the parts.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use rayon::prelude::*;
use sim_core::scenario::LoadedScenario;
use sim_core::sim::{BOUNCING_WINDOW_MAX_S, Simulation, small_signal};
use sim_core::sweep::{METRICS, SweepAxis, SweepPlan, SweepRow, run_point};
use sim_core::tuning::{Resolved, Tunable, resolve};

use super::sweep_merge::{GRID_ID_COLUMN, GRID_POINTS_COLUMN};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepCommand {
    #[command(subcommand)]
    merge: Option<SweepSub>,
    /// Scenario TOML file, or builtin:NAME.
    scenario: Option<PathBuf>,
    /// A swept parameter: NAME=START:STOP:STEP (STOP included), e.g. controller.gamma=0:0.6:0.05.
    #[arg(long = "grid", value_name = "NAME=START:STOP:STEP")]
    grids: Vec<String>,
    /// Results CSV.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Heat map of --metric over the first two grid parameters.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The metric the heat map shows (a results column).
    #[arg(long, default_value = "rms_error_moving_n")]
    metric: String,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only part I of N of the grid (1-based), e.g. 3/8.
    #[arg(long)]
    shard: Option<String>,
}

#[derive(Debug, Subcommand)]
enum SweepSub {
    /// Join shard CSVs into one, checking that every grid point is there exactly once.
    Merge {
        /// The merged CSV.
        out: PathBuf,
        /// The shards.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// The number of shards the grid was split into: names each missing shard.
        #[arg(long = "shards", value_name = "N")]
        shard_count: Option<usize>,
        /// Each shard's log, %a standing for its number (e.g. logs/shard-%a.out): a missing
        /// shard's error shows the end of its log.
        #[arg(long = "log", value_name = "PATTERN")]
        log_pattern: Option<String>,
    },
}

/// `--grid NAME=START:STOP:STEP` as (name, values), for the fuzz tests.
pub fn parse_grid(spec: &str) -> anyhow::Result<(String, Vec<f64>)> {
    parse_axis(spec).map(|a| (a.name, a.values))
}

fn parse_axis(spec: &str) -> anyhow::Result<SweepAxis> {
    let Some((name, range)) = spec.split_once('=') else {
        bail!("--grid {spec:?}: expected NAME=START:STOP:STEP");
    };
    let parts: Vec<&str> = range.split(':').collect();
    let [start, stop, step] = parts.as_slice() else {
        bail!("--grid {spec:?}: expected START:STOP:STEP after '=', got {range:?}");
    };
    let num = |what: &str, s: &str| -> anyhow::Result<f64> {
        let v: f64 = s
            .trim()
            .parse()
            .with_context(|| format!("--grid {spec:?}: {what} '{s}' is not a number"))?;
        if !v.is_finite() {
            bail!("--grid {spec:?}: {what} must be finite");
        }
        Ok(v)
    };
    let (start, stop, step) = (num("START", start)?, num("STOP", stop)?, num("STEP", step)?);
    if step <= 0.0 {
        bail!("--grid {spec:?}: STEP must be positive");
    }
    if stop < start {
        bail!("--grid {spec:?}: the range is reversed (STOP {stop} < START {start})");
    }
    // Counted as a float first: a huge range would overflow an integer count.
    let count_f = ((stop - start) / step + 1e-9).floor() + 1.0;
    if !(count_f.is_finite() && count_f <= 1e6) {
        bail!("--grid {spec:?}: {count_f} values is too many (at most 1000000)");
    }
    let count = count_f as usize;
    // Values from the index, not by accumulation, so they are exact multiples of the step.
    let values = (0..count).map(|i| start + step * i as f64).collect();
    Ok(SweepAxis {
        name: name.trim().to_string(),
        values,
    })
}

fn parse_shard(s: &str) -> anyhow::Result<(usize, usize)> {
    let parse = || -> Option<(usize, usize)> {
        let (i, n) = s.split_once('/')?;
        Some((i.trim().parse().ok()?, n.trim().parse().ok()?))
    };
    match parse() {
        Some((i, n)) if n >= 1 && (1..=n).contains(&i) => Ok((i, n)),
        _ => bail!("--shard {s:?}: expected I/N with 1 <= I <= N, e.g. 3/8"),
    }
}

/// The most grid points a sweep runs without `--allow-large`.
pub const MAX_GRID_POINTS: usize = 100_000;

fn header(axes: &[SweepAxis]) -> Vec<String> {
    std::iter::once("index".to_string())
        .chain(axes.iter().map(|a| a.name.clone()))
        .chain(std::iter::once("status".to_string()))
        .chain(METRICS.iter().map(|m| (*m).to_string()))
        .chain(["message", GRID_ID_COLUMN, GRID_POINTS_COLUMN].map(String::from))
        .collect()
}

/// Which grid a row belongs to: every row carries it, so that a merge can refuse a shard of
/// another grid, and a single-process sweep writes the same columns as a merged one.
struct GridId {
    /// FNV-1a (64 bits) of the forcelab version, the scenario's text and every axis's name
    /// and values (their bits), in hex: stable across runs, machines and Rust versions.
    hex: String,
    points: usize,
}

impl GridId {
    fn new(scenario_text: &str, axes: &[SweepAxis]) -> Self {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut feed = |bytes: &[u8]| {
            for b in bytes {
                h ^= u64::from(*b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
            // A separator, so that ("ab", "c") and ("a", "bc") differ.
            h ^= 0xff;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        };
        feed(env!("CARGO_PKG_VERSION").as_bytes());
        feed(scenario_text.as_bytes());
        for a in axes {
            feed(a.name.as_bytes());
            for v in &a.values {
                feed(&v.to_bits().to_le_bytes());
            }
        }
        Self {
            hex: format!("{h:016x}"),
            points: axes.iter().map(|a| a.values.len()).product(),
        }
    }
}

/// One row's fields (the csv writer quotes the free-text message where it needs to).
fn csv_record(r: &SweepRow, grid: &GridId) -> Vec<String> {
    std::iter::once(r.index.to_string())
        .chain(r.params.iter().map(f64::to_string))
        .chain(std::iter::once(r.status.to_string()))
        .chain(r.metrics.iter().map(|m| m.map(|v| v.to_string()).unwrap_or_default()))
        .chain([r.message.clone(), grid.hex.clone(), grid.points.to_string()])
        .collect()
}

pub fn run(cmd: SweepCommand, out: &mut impl Write) -> anyhow::Result<()> {
    if let Some(SweepSub::Merge {
        out: merged,
        shards,
        shard_count,
        log_pattern,
    }) = cmd.merge
    {
        let req = super::sweep_merge::MergeRequest {
            out_path: &merged,
            shards: &shards,
            shard_count,
            log_pattern: log_pattern.as_deref(),
        };
        return super::sweep_merge::merge(&req, out);
    }
    let Some(scenario_path) = cmd.scenario else {
        bail!("give a scenario: forcelab sweep SCENARIO --grid NAME=START:STOP:STEP --out results.csv");
    };
    let Some(out_path) = cmd.out else {
        bail!("give the results file with --out results.csv");
    };
    if cmd.grids.is_empty() {
        bail!("give at least one --grid NAME=START:STOP:STEP");
    }
    let axes: Vec<SweepAxis> = cmd.grids.iter().map(|g| parse_axis(g)).collect::<anyhow::Result<_>>()?;
    let base = crate::scenarios::load(&scenario_path)?;
    // Every parameter name must exist before any work starts: the plan tries the first point.
    let plan = SweepPlan::new(&base, &[], &axes).with_context(|| format!("sweeping {}", scenario_path.display()))?;
    let total = checked_grid_size(cmd.plot.is_some(), &cmd.metric, &axes)?;
    crate::scenarios::check_size(&sim_core::tuning::run_with_overrides(&base, &[])?)?;
    let (shard_i, shard_n) = cmd.shard.as_deref().map(parse_shard).transpose()?.unwrap_or((1, 1));
    let indices: Vec<usize> = (0..total).filter(|k| k % shard_n == shard_i - 1).collect();
    // Fail on an unwritable output before running anything; the files are written whole at
    // the end (crate::export: a temporary name, then a rename).
    crate::export::check_writable(&out_path)?;
    if let Some(p) = &cmd.plot {
        crate::export::check_writable(p)?;
    }
    let pool = super::worker_pool(cmd.jobs)?;
    let threads = pool.current_num_threads();
    let bar = indicatif::ProgressBar::new(indices.len() as u64);
    if !std::io::stdout().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let t0 = Instant::now();
    let rows: Vec<SweepRow> = pool.install(|| {
        indices
            .par_iter()
            .map(|&k| {
                let r = run_point(&plan, &axes, k);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    write_results(&out_path, &GridId::new(&base.text, &axes), &axes, &rows)?;
    write_summary(&rows, (shard_i, shard_n, total), threads, wall, &out_path, out)?;
    if let Some(p) = &cmd.plot {
        write_map(&base, &axes, &rows, &cmd.metric, p, out)?;
    }
    Ok(())
}

/// The grid's size, once the map's metric and axes and the size limit are checked.
fn checked_grid_size(plot: bool, metric: &str, axes: &[SweepAxis]) -> anyhow::Result<usize> {
    if plot && !METRICS.contains(&metric) {
        bail!("--metric {metric:?}: expected one of {}", METRICS.join(", "));
    }
    if plot && axes.len() < 2 {
        bail!("--plot needs two --grid parameters (x and y of the map)");
    }
    let total = sim_core::sweep::grid_size(axes);
    if total > MAX_GRID_POINTS && !crate::scenarios::allow_large() {
        bail!(
            "the grid has {total} points, more than the {MAX_GRID_POINTS} a sweep runs without --allow-large (shard it with --shard I/N, or pass --allow-large)"
        );
    }
    Ok(total)
}

/// The rows as CSV, written whole (a temporary name, then a rename).
fn write_results(
    out_path: &std::path::Path,
    grid: &GridId,
    axes: &[SweepAxis],
    rows: &[SweepRow],
) -> anyhow::Result<()> {
    let mut file = csv::Writer::from_writer(Vec::new());
    let writing = || format!("writing {}", out_path.display());
    file.write_record(header(axes)).with_context(writing)?;
    for r in rows {
        file.write_record(csv_record(r, grid)).with_context(writing)?;
    }
    let bytes = file.into_inner().map_err(|e| anyhow::anyhow!("{}: {e}", writing()))?;
    crate::export::write_atomic(out_path, &bytes)
}

/// The run's summary lines: the runs per thread and their time, the parallel efficiency, the
/// status counts, where the results are.
fn write_summary(
    rows: &[SweepRow],
    (shard_i, shard_n, total): (usize, usize, usize),
    threads: usize,
    wall: f64,
    out_path: &std::path::Path,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    // By name: a position went stale once when a metric was inserted before it.
    let wall_column = METRICS.iter().position(|m| *m == "wall_s");
    let busy: f64 = rows.iter().filter_map(|r| wall_column.and_then(|i| r.metrics[i])).sum();
    let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
    writeln!(
        out,
        "{} runs (shard {shard_i}/{shard_n} of {total}) on {threads} threads in {wall:.2} s: {:.1} ms per run",
        rows.len(),
        1e3 * wall / rows.len().max(1) as f64
    )?;
    writeln!(
        out,
        "parallel efficiency {:.1} % (sum of run times {busy:.2} s / (threads x wall))",
        100.0 * busy / (threads as f64 * wall).max(1e-12)
    )?;
    writeln!(
        out,
        "stable {}, oscillating {}, bouncing {}, diverged {}, invalid {}",
        count("stable"),
        count("oscillating"),
        count("bouncing"),
        count("diverged"),
        count("invalid")
    )?;
    writeln!(out, "results: {}", out_path.display())?;
    Ok(())
}

/// The heat map of `metric` over the first two axes, with the stability boundaries when the
/// axes are gamma and the stiffness.
fn write_map(
    base: &LoadedScenario,
    axes: &[SweepAxis],
    rows: &[SweepRow],
    metric: &str,
    p: &std::path::Path,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let boundaries = stability_boundaries(base, axes);
    let metric_col = METRICS.iter().position(|m| *m == metric).unwrap_or(5);
    use crate::plot_map::{Cell, CellStatus};
    let cells: Vec<Cell> = rows
        .iter()
        .map(|r| Cell {
            x: r.params[0],
            y: r.params[1],
            value: r.metrics[metric_col],
            status: match r.status {
                "stable" => CellStatus::Stable,
                "oscillating" => CellStatus::Oscillating,
                _ => CellStatus::Failed,
            },
        })
        .collect();
    crate::plot_map::heat_map(&cells, (&axes[0].name, &axes[1].name, metric), &boundaries, p)?;
    writeln!(
        out,
        "map: {}{}",
        p.display(),
        if boundaries.iter().all(|(_, l)| l.is_empty()) {
            " (no stability boundary for these parameters)"
        } else {
            " (with the small-signal gamma bound of the linearised loop, and the bouncing boundary of the simulated approach)"
        }
    )?;
    Ok(())
}

/// Labels of the two boundaries a gamma-stiffness map shows.
pub const SMALL_SIGNAL_LABEL: &str = "small-signal bound (linearised loop, standing)";
/// See [`SMALL_SIGNAL_LABEL`].
pub const BOUNCING_LABEL: &str = "bouncing boundary (simulated approach)";

/// (k_e, small-signal bound, bouncing boundary) at one stiffness of the map.
type Bounds = (f64, Option<f64>, Option<f64>);

/// When one axis is gamma and the other the environment stiffness: the small-signal bound of
/// the whole loop linearised standing in contact, and the bouncing boundary of the scenario's
/// own approach, each as (x, y) points in the map's axes at 21 stiffnesses (empty otherwise).
fn stability_boundaries(base: &LoadedScenario, axes: &[SweepAxis]) -> Vec<(&'static str, Vec<(f64, f64)>)> {
    let is = |name: &str, t: Tunable| resolve(name) == Resolved::Param(t);
    let (gamma_axis, k_axis) = match (axes[0].name.as_str(), axes[1].name.as_str()) {
        (a, b) if is(a, Tunable::Gamma) && is(b, Tunable::Stiffness) => (0, 1),
        (a, b) if is(a, Tunable::Stiffness) && is(b, Tunable::Gamma) => (1, 0),
        _ => return Vec::new(),
    };
    let Ok(sim) = Simulation::new(base.clone()) else {
        return Vec::new();
    };
    let ks = &axes[k_axis].values;
    let samples: Vec<f64> = (0..=20)
        .map(|i| ks[0] + (ks[ks.len() - 1] - ks[0]) * f64::from(i) / 20.0)
        .collect();
    let window_s = sim.model.loaded.scenario.duration_s.min(BOUNCING_WINDOW_MAX_S);
    let bounds: Vec<Bounds> = samples
        .par_iter()
        .map(|&k| {
            let params = sim.params.with_constant_stiffness(k);
            let small =
                small_signal::gamma_bound_at_stiffness(&sim.model, &params, k, None).and_then(|b| b.gamma_max());
            let bounce = small_signal::bouncing_gamma_bound(&sim.model, &params, window_s)
                .ok()
                .flatten();
            (k, small, bounce)
        })
        .collect();
    let line = |pick: fn(&Bounds) -> Option<f64>| -> Vec<(f64, f64)> {
        bounds
            .iter()
            .filter_map(|b| {
                let g = pick(b).filter(|g| g.is_finite())?;
                Some(if gamma_axis == 0 { (g, b.0) } else { (b.0, g) })
            })
            .collect()
    };
    vec![(SMALL_SIGNAL_LABEL, line(|b| b.1)), (BOUNCING_LABEL, line(|b| b.2))]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A message with a comma, a quote and a newline survives writing, merging and reading:
    /// the CSV is written and read by the csv crate, not by splitting lines.
    #[test]
    fn free_text_messages_round_trip_through_shards_and_merge() {
        let dir = std::env::temp_dir().join(format!("forcelab-sweep-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let axes = vec![SweepAxis {
            name: "controller.gamma".into(),
            values: vec![0.1, 0.2],
        }];
        let row = |index: usize, message: &str| SweepRow {
            index,
            params: vec![axes[0].values[index]],
            status: "diverged",
            metrics: [
                Some(1.5),
                None,
                Some(-2.0),
                None,
                Some(0.0),
                None,
                None,
                Some(3.0),
                Some(7.0),
                None,
                Some(0.01),
            ],
            message: message.into(),
        };
        let tricky = "the run stopped at t = 0.5 s: \"runaway\", at [0.6, 0.1]\nsecond line";
        let grid = GridId::new("scenario text", &axes);
        let mut shards = Vec::new();
        for (i, r) in [row(1, tricky), row(0, "")].into_iter().enumerate() {
            let path = dir.join(format!("s{i}.csv"));
            let mut w = csv::Writer::from_path(&path).unwrap();
            w.write_record(header(&axes)).unwrap();
            w.write_record(csv_record(&r, &grid)).unwrap();
            w.flush().unwrap();
            shards.push(path);
        }
        let merged = dir.join("merged.csv");
        let mut out = Vec::new();
        let req = super::super::sweep_merge::MergeRequest {
            out_path: &merged,
            shards: &shards,
            shard_count: Some(2),
            log_pattern: None,
        };
        super::super::sweep_merge::merge(&req, &mut out).unwrap();
        let mut reader = csv::Reader::from_path(&merged).unwrap();
        assert_eq!(reader.headers().unwrap().len(), 3 + METRICS.len() + 3);
        let records: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
        assert_eq!(records.len(), 2);
        assert_eq!(&records[0][0], "0");
        assert_eq!(&records[1][0], "1");
        assert_eq!(records[1].get(3 + METRICS.len()), Some(tricky));
        assert_eq!(records[1].iter().next_back(), Some("2"), "the grid's number of points");
        assert_eq!(&records[1][1], "0.2");
        assert_eq!(&records[1][4], "", "a missing metric is an empty field");
        std::fs::remove_dir_all(&dir).ok();
    }
}
