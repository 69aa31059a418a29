//! `forcelab sweep merge`: joins the shard CSVs of one grid into the CSV a single-process sweep
//! writes, refusing what would make it wrong: a row from another grid (its `grid_id` differs),
//! a grid point twice, a point missing. Given the shard count it names each missing shard, and
//! given the log pattern of the array job (`logs/shard-%a.out`) the log to read, with its end.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

/// Where a row came from, for messages.
struct Origin {
    file: usize,
    line: u64,
}

/// What the merge was asked to do.
pub struct MergeRequest<'a> {
    pub out_path: &'a Path,
    pub shards: &'a [PathBuf],
    /// The number of shards the grid was split into (`--shards`), to name missing ones.
    pub shard_count: Option<usize>,
    /// Each shard's log, `%a` standing for the shard number (`--log`, Slurm's notation).
    pub log_pattern: Option<&'a str>,
}

/// The columns every sweep CSV ends with: the grid's identity and its number of points.
pub const GRID_ID_COLUMN: &str = "grid_id";
/// See [`GRID_ID_COLUMN`].
pub const GRID_POINTS_COLUMN: &str = "grid_points";

/// The last lines of a log, indented, for an error message.
fn log_tail(path: &Path, lines: usize) -> String {
    match std::fs::read_to_string(path) {
        Err(e) => format!("(cannot read {}: {e})", path.display()),
        Ok(text) if text.trim().is_empty() => format!("({} is empty)", path.display()),
        Ok(text) => {
            let all: Vec<&str> = text.lines().collect();
            let tail = &all[all.len().saturating_sub(lines)..];
            format!(
                "its log {} ends:\n{}",
                path.display(),
                tail.iter().map(|l| format!("      {l}")).collect::<Vec<_>>().join("\n")
            )
        }
    }
}

/// What the shards read so far hold.
#[derive(Default)]
struct Collected {
    /// The first shard's header, and where its grid-identity columns are.
    header: Option<csv::StringRecord>,
    columns: (usize, usize),
    /// The first row's grid identity (id, points), and where it came from.
    grid: Option<(String, usize, Origin)>,
    /// Every row: its grid index, where it came from, the record.
    rows: Vec<(usize, Origin, csv::StringRecord)>,
}

/// Reads shard `file` (at path `s`) into `c`, refusing a row that is not of the grid so far.
fn read_shard(req: &MergeRequest, file: usize, s: &Path, c: &mut Collected) -> anyhow::Result<()> {
    let reader = std::fs::File::open(s).with_context(|| format!("cannot read shard {}", s.display()))?;
    let mut reader = csv::ReaderBuilder::new().has_headers(false).from_reader(reader);
    let mut records = reader.records();
    let h = match records.next() {
        None => bail!("{}: empty file, expected a sweep CSV", s.display()),
        Some(h) => h.with_context(|| format!("{}: line 1", s.display()))?,
    };
    match &c.header {
        None => {
            let col = |name: &str| {
                h.iter().position(|c| c == name).with_context(|| {
                    format!(
                        "{}: line 1 has no {name:?} column: not a sweep CSV of this version of forcelab",
                        s.display()
                    )
                })
            };
            c.columns = (col(GRID_ID_COLUMN)?, col(GRID_POINTS_COLUMN)?);
            c.header = Some(h);
        }
        Some(prev) if *prev != h => bail!(
            "{}: line 1: its columns differ from those of {} (another grid: other swept parameters)",
            s.display(),
            req.shards[0].display()
        ),
        _ => {}
    }
    let mut shard_of_file: Option<(usize, u64)> = None;
    for record in records {
        let record = record.with_context(|| format!("{}: not a sweep CSV", s.display()))?;
        let line = record.position().map_or(0, csv::Position::line);
        let index: usize = record
            .get(0)
            .and_then(|i| i.parse().ok())
            .with_context(|| format!("{}:{line}: no grid index in the first column", s.display()))?;
        let id = record.get(c.columns.0).unwrap_or_default().to_string();
        let points: usize = record.get(c.columns.1).and_then(|p| p.parse().ok()).with_context(|| {
            format!(
                "{}:{line}: no number of grid points in column {GRID_POINTS_COLUMN}",
                s.display()
            )
        })?;
        match &c.grid {
            None => c.grid = Some((id, points, Origin { file, line })),
            Some((id0, points0, o)) if *id0 != id || *points0 != points => bail!(
                "{}:{line}: a row from another grid (grid_id {id}, {points} points), not the grid of {}:{} (grid_id {id0}, {points0} points): a shard of another scenario, grid or forcelab version",
                s.display(),
                req.shards[o.file].display(),
                o.line
            ),
            _ => {}
        }
        if index >= points {
            bail!(
                "{}:{line}: grid point {index} is outside the grid of {points} points",
                s.display()
            );
        }
        if let Some(n) = req.shard_count {
            let shard = index % n + 1;
            match shard_of_file {
                None => shard_of_file = Some((shard, line)),
                Some((first, first_line)) if first != shard => bail!(
                    "{}:{line}: grid point {index} belongs to shard {shard}/{n}, but line {first_line} to shard {first}/{n}: was this file written with another shard count than --shards {n}?",
                    s.display()
                ),
                _ => {}
            }
        }
        c.rows.push((index, Origin { file, line }, record));
    }
    Ok(())
}

pub fn merge(req: &MergeRequest, out: &mut impl Write) -> anyhow::Result<()> {
    if req.shard_count == Some(0) {
        bail!("--shards 0: expected the number of shards the grid was split into (1 or more)");
    }
    let mut collected = Collected::default();
    for (file, s) in req.shards.iter().enumerate() {
        read_shard(req, file, s, &mut collected)?;
    }
    let Collected {
        header, grid, mut rows, ..
    } = collected;
    let Some((_, total, _)) = grid else {
        bail!("the shards hold no rows: nothing to merge");
    };
    rows.sort_by_key(|r| r.0);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        bail!(
            "grid point {} appears twice: {}:{} and {}:{} (the same shard given twice, or shards of different shard counts?)",
            w[0].0,
            req.shards[w[0].1.file].display(),
            w[0].1.line,
            req.shards[w[1].1.file].display(),
            w[1].1.line
        );
    }
    if rows.len() < total {
        let present: std::collections::HashSet<usize> = rows.iter().map(|r| r.0).collect();
        let missing: Vec<usize> = (0..total).filter(|k| !present.contains(k)).collect();
        bail!("{}", missing_report(req, &missing, total));
    }
    let mut f = csv::Writer::from_writer(Vec::new());
    let writing = || format!("writing {}", req.out_path.display());
    if let Some(h) = &header {
        f.write_record(h).with_context(writing)?;
    }
    for (_, _, record) in &rows {
        f.write_record(record).with_context(writing)?;
    }
    let bytes = f.into_inner().map_err(|e| anyhow::anyhow!("{}: {e}", writing()))?;
    crate::export::write_atomic(req.out_path, &bytes)?;
    writeln!(
        out,
        "merged {} rows from {} shards into {}",
        rows.len(),
        req.shards.len(),
        req.out_path.display()
    )?;
    Ok(())
}

/// The error for missing grid points: by shard (with its log) when the shard count is known.
fn missing_report(req: &MergeRequest, missing: &[usize], total: usize) -> String {
    let list = |ks: &[usize]| {
        let shown: Vec<String> = ks.iter().take(8).map(usize::to_string).collect();
        format!("{}{}", shown.join(", "), if ks.len() > 8 { ", ..." } else { "" })
    };
    let Some(n) = req.shard_count else {
        return format!(
            "{} of the grid's {total} points are missing from the shards (points {}): is a shard absent? (--shards N names it)",
            missing.len(),
            list(missing)
        );
    };
    let mut text = format!("{} of the grid's {total} points are missing:", missing.len());
    for shard in 1..=n {
        let ks: Vec<usize> = missing.iter().copied().filter(|k| k % n + 1 == shard).collect();
        if ks.is_empty() {
            continue;
        }
        let of_shard = (0..total).filter(|k| k % n + 1 == shard).count();
        text.push_str(&format!(
            "\n  shard {shard}/{n}: {} of its {of_shard} points (points {})",
            ks.len(),
            list(&ks)
        ));
        if let Some(pattern) = req.log_pattern {
            let log = PathBuf::from(pattern.replace("%a", &shard.to_string()));
            text.push_str(&format!("; {}", log_tail(&log, 8)));
        }
    }
    text
}
