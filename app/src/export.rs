//! Files a run writes, shared by the CLI and the GUI: the trace as CSV, images as PNG, and the
//! statistics of timed frames.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use sim_core::sim::Simulation;

/// Writes the trace as CSV (atomically).
pub fn write_csv(sim: &Simulation, path: &Path) -> anyhow::Result<()> {
    with_atomic(path, |tmp| {
        let file = std::fs::File::create(tmp).with_context(|| format!("cannot create {}", path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        let trace = &sim.data.trace;
        writeln!(w, "{}", trace.csv_header()).with_context(|| format!("writing {}", path.display()))?;
        for k in 0..trace.rows.len() {
            writeln!(w, "{}", trace.csv_row(k)).with_context(|| format!("writing {}", path.display()))?;
        }
        w.flush().with_context(|| format!("writing {}", path.display()))?;
        Ok(())
    })
}

/// Writes an image as PNG (atomically), naming the file on error.
pub fn save_png(image: &image::RgbaImage, path: &Path) -> anyhow::Result<()> {
    with_atomic(path, |tmp| {
        image
            .save_with_format(tmp, image::ImageFormat::Png)
            .with_context(|| format!("cannot write {}", path.display()))
    })
}

/// The temporary name beside `path` that [`with_atomic`] writes first: hidden, with the
/// process id, keeping the extension (image writers choose the format by it).
fn temporary_beside(path: &Path) -> anyhow::Result<std::path::PathBuf> {
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    // Unique to this process and call: two writers of one file (a shard re-run by the scheduler
    // while the first attempt still ends, on another node of a shared file system with the same
    // process id) never share a temporary file; the last rename wins, whole.
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    Ok(path.with_file_name(format!(
        ".{}.tmp-{}-{nanos:09}-{call}{ext}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Runs `write` on a temporary file beside `path`, then renames it onto `path`: an error, a
/// crash or Ctrl-C never leaves a half-written file under the final name (the temporary one is
/// removed on an error).
pub fn with_atomic(path: &Path, write: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    if special(path) {
        return write(path);
    }
    let target = resolved(path);
    let tmp = temporary_beside(&target)?;
    let result = write(&tmp)
        .and_then(|()| std::fs::rename(&tmp, &target).with_context(|| format!("cannot write {}", path.display())));
    if result.is_err() {
        // Best effort: the temporary file is ours; the error that matters is the write's.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Fails now if `path` could not be written later (its folder missing or read-only), without
/// leaving anything under its name: outputs that cannot be created fail before a run.
pub fn check_writable(path: &Path) -> anyhow::Result<()> {
    if special(path) {
        return std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map(drop)
            .with_context(|| format!("cannot create {}", path.display()));
    }
    let tmp = temporary_beside(&resolved(path))?;
    std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", path.display()))?;
    std::fs::remove_file(&tmp).with_context(|| format!("cannot create {}", path.display()))
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed, then renamed, so
/// that an error or a crash never leaves a half-written file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    with_atomic(path, |tmp| {
        let mut f = std::fs::File::create(tmp).with_context(|| format!("cannot create {}", path.display()))?;
        f.write_all(bytes)
            .and_then(|()| f.sync_all().or_else(|e| if special(tmp) { Ok(()) } else { Err(e) }))
            .with_context(|| format!("cannot write {}", path.display()))
    })
}

/// Whether `path` is something other than a regular file (a device such as /dev/null or
/// /dev/full, a pipe, a terminal): written in place, never replaced by a rename.
fn special(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.file_type().is_file() && !m.is_dir())
}

/// Where an atomic write of `path` lands: the file a symbolic link points to (renaming onto
/// the link would replace the link).
fn resolved(path: &Path) -> std::path::PathBuf {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => path.canonicalize().unwrap_or_else(|_| path.to_path_buf()),
        _ => path.to_path_buf(),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A write that fails leaves nothing: neither the final name nor the temporary one; one
    /// that succeeds leaves only the final file.
    #[test]
    fn atomic_writes_leave_whole_files_or_nothing() {
        let dir = std::env::temp_dir().join(format!("forcelab-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("trace.csv");
        let e = with_atomic(&path, |tmp| {
            std::fs::write(tmp, "half a row,")?;
            anyhow::bail!("interrupted")
        })
        .unwrap_err();
        assert!(e.to_string().contains("interrupted"));
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert!(left.is_empty(), "{left:?}");
        write_atomic(&path, b"a,b\n1,2\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "a,b\n1,2\n");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        check_writable(&dir.join("later.png")).unwrap();
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "the check leaves nothing");
        assert!(check_writable(&dir.join("no-such-folder").join("x.csv")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A device is written in place, never replaced: /dev/null stays a device, and /dev/full's
    /// "no space" is the write's error (a rename onto /dev/full once replaced the device node).
    #[cfg(target_os = "linux")]
    #[test]
    fn devices_are_written_in_place() {
        use std::os::unix::fs::FileTypeExt;
        write_atomic(Path::new("/dev/null"), b"x").unwrap();
        with_atomic(Path::new("/dev/null"), |p| Ok(std::fs::write(p, "y")?)).unwrap();
        check_writable(Path::new("/dev/null")).unwrap();
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        let e = write_atomic(Path::new("/dev/full"), b"x").unwrap_err();
        assert!(format!("{e:#}").contains("No space left on device"), "{e:#}");
        assert!(std::fs::metadata("/dev/full").unwrap().file_type().is_char_device());
    }

    /// Through a symbolic link the file it points to is replaced, and the link stays.
    #[test]
    fn a_link_keeps_pointing_at_the_new_file() {
        let dir = std::env::temp_dir().join(format!("forcelab-atomic-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("real.csv"), "old").unwrap();
        std::os::unix::fs::symlink(dir.join("real.csv"), dir.join("link.csv")).unwrap();
        write_atomic(&dir.join("link.csv"), b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(dir.join("link.csv"))
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(dir.join("real.csv")).unwrap(), "new");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
