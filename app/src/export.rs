//! Files a run writes, shared by the CLI and the GUI: the trace as CSV, images as PNG, and the
//! statistics of timed frames.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use sim_core::sim::Simulation;

/// Writes the trace as CSV.
pub fn write_csv(sim: &Simulation, path: &Path) -> anyhow::Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let trace = &sim.data.trace;
    writeln!(w, "{}", trace.csv_header()).with_context(|| format!("writing {}", path.display()))?;
    for k in 0..trace.rows.len() {
        writeln!(w, "{}", trace.csv_row(k)).with_context(|| format!("writing {}", path.display()))?;
    }
    w.flush().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes an image as PNG, naming the file on error.
pub fn save_png(image: &image::RgbaImage, path: &Path) -> anyhow::Result<()> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed, then renamed, so
/// that an error or a crash never leaves a half-written file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = path.with_file_name(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        // Best effort: the temporary file is ours; the error that matters is the write's.
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    Ok(())
}

/// Frame-time statistics of `frames` timings, ms.
pub fn stats_ms(mut frames_ms: Vec<f64>) -> (f64, f64, f64, f64) {
    if frames_ms.is_empty() {
        return (0.0, 0.0, 0.0, 0.0);
    }
    frames_ms.sort_by(f64::total_cmp);
    let n = frames_ms.len();
    let mean = frames_ms.iter().sum::<f64>() / n as f64;
    let at = |q: f64| frames_ms[((q * (n - 1) as f64).round() as usize).min(n - 1)];
    (mean, at(0.5), at(0.95), frames_ms[n - 1])
}
