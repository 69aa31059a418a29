//! `forcelab run --rrd`: the recording read back with Rerun's own decoder (re_log_encoding),
//! checking entity paths, row counts, the blueprint, and that the file is closed properly (its
//! footer present) after a normal end, a simulation error and Ctrl-C.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::Path;

use forcelab_tests::{forcelab, forcelab_bin, repo_root, scratch_dir};

pub(crate) struct Contents {
    /// Temporal rows per entity path in the recording store.
    pub(crate) rows: BTreeMap<String, usize>,
    /// Entity paths with static data.
    pub(crate) statics: std::collections::BTreeSet<String>,
    /// A blueprint store was present.
    blueprint: bool,
    /// The footer was found (the stream was closed properly).
    pub(crate) closed: bool,
}

pub(crate) fn read(path: &Path) -> Contents {
    let file = std::fs::File::open(path).unwrap();
    let mut it = re_log_encoding::Decoder::<re_log_types::LogMsg>::decode_eager(std::io::BufReader::new(file)).unwrap();
    let mut rows = BTreeMap::new();
    let mut statics = std::collections::BTreeSet::new();
    let mut blueprint = false;
    for msg in it.by_ref() {
        match msg.unwrap() {
            re_log_types::LogMsg::ArrowMsg(store, arrow) => {
                if store.kind() == re_log_types::StoreKind::Blueprint {
                    blueprint = true;
                    continue;
                }
                let chunk = re_chunk::Chunk::from_arrow_msg(&arrow).unwrap();
                if chunk.is_static() {
                    statics.insert(chunk.entity_path().to_string());
                } else {
                    *rows.entry(chunk.entity_path().to_string()).or_insert(0) += chunk.num_rows();
                }
            }
            re_log_types::LogMsg::SetStoreInfo(info) => {
                blueprint |= info.info.store_id.kind() == re_log_types::StoreKind::Blueprint
            }
            re_log_types::LogMsg::BlueprintActivationCommand(_) => blueprint = true,
        }
    }
    let closed = !it.rrd_manifests().unwrap().is_empty();
    Contents {
        rows,
        statics,
        blueprint,
        closed,
    }
}

#[test]
fn recording_holds_the_arm_surface_and_series() {
    let dir = scratch_dir("rrd");
    let rrd = dir.join("crack.rrd");
    let run = forcelab(&[
        "run",
        "assets/scenarios/paper-crack-integral.toml",
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    assert!(
        run.stdout.contains("recording: written to its end and closed"),
        "{}",
        run.stdout
    );
    let c = read(&rrd);
    assert!(c.closed, "no footer: the file was not closed");
    assert!(c.blueprint, "no blueprint");
    let get = |p: &str| {
        c.rows
            .get(p)
            .copied()
            .unwrap_or_else(|| panic!("no entity {p}; have {:?}", c.rows.keys().collect::<Vec<_>>()))
    };
    // 6 s at 1 kHz control: one row per control step per series.
    for series in [
        "/plots/force",
        "/plots/force_error",
        "/plots/position",
        "/plots/torque",
        "/plots/tde",
    ] {
        assert_eq!(get(series), 6000, "{series}");
    }
    // 6 s at 60 Hz: 361 frames of link transforms.
    assert_eq!(get("/world/arm/link2"), 361);
    for static_entity in ["/world/surface", "/info/scenario", "/info/run", "/plots/force"] {
        assert!(c.statics.contains(static_entity), "no static {static_entity}");
    }
    // The arm's visuals: one static mesh per body, on the body's own (moving) entity.
    for body in [
        "/world/arm/base",
        "/world/arm/link1",
        "/world/arm/link2",
        "/world/arm/link3",
    ] {
        assert!(c.statics.contains(body), "no arm mesh on {body}");
    }
    assert!(get("/world/contact/forces") > 100);
    // The nine gains, at the first and the last time.
    assert_eq!(get("/plots/gains"), 2);
}

#[test]
fn recording_is_closed_after_a_simulation_error() {
    let dir = scratch_dir("rrd-error");
    let scenario = dir.join("bad-gamma.toml");
    let text = std::fs::read_to_string(repo_root().join("assets/scenarios/paper-crack-integral.toml")).unwrap();
    let text = text.replace("gamma = 0.3 }", "gamma = 20.0 }").replace(
        "integrator = \"semi_implicit_euler\"",
        "integrator = \"semi_implicit_euler\"\nrunaway_force_n = 150.0",
    );
    std::fs::write(&scenario, text).unwrap();
    let rrd = dir.join("bad.rrd");
    let run = forcelab(&["run", scenario.to_str().unwrap(), "--rrd", rrd.to_str().unwrap()]);
    assert!(
        !run.success && run.stderr.contains("runaway contact force"),
        "{}",
        run.stderr
    );
    let c = read(&rrd);
    assert!(c.closed, "no footer after the error");
    let rows = c.rows["/plots/force"];
    assert!(rows > 0 && rows < 6000, "{rows}");
}

#[test]
fn recording_is_closed_after_ctrl_c() {
    let dir = scratch_dir("rrd-sigint");
    let scenario = dir.join("long.toml");
    let text = std::fs::read_to_string(repo_root().join("assets/scenarios/paper-crack-integral.toml")).unwrap();
    std::fs::write(
        &scenario,
        text.replace("duration_s = 6.0", "duration_s = 600.0")
            .replace("length_m = 0.22", "length_m = 0.0"),
    )
    .unwrap();
    let rrd = dir.join("long.rrd");
    let csv = dir.join("long.csv");
    let child = std::process::Command::new(forcelab_bin())
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--rrd",
            rrd.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ])
        .current_dir(repo_root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("interrupted (Ctrl-C)"),
        "{stderr}"
    );
    let c = read(&rrd);
    assert!(c.closed, "no footer after Ctrl-C");
    let rows = c.rows["/plots/force"];
    let csv_rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
    assert!(rows > 0 && rows == csv_rows, "rrd {rows} rows, csv {csv_rows}");
}

#[test]
fn frames_are_rendered_offscreen_into_the_recording() {
    let dir = scratch_dir("rrd-frames");
    let rrd = dir.join("frames.rrd");
    let run = forcelab(&[
        "run",
        "builtin:paper-crack-integral",
        "--rrd",
        rrd.to_str().unwrap(),
        "--frames",
        "4",
        "--frame-size",
        "160x90",
    ]);
    assert!(run.success, "{}", run.stderr);
    assert!(run.stdout.contains("frames: 4 rendered offscreen"), "{}", run.stdout);
    let c = read(&rrd);
    assert!(c.closed);
    assert_eq!(
        c.rows.get("/render/frame").copied(),
        Some(4),
        "{:?}",
        c.rows.keys().collect::<Vec<_>>()
    );
    // --frames without --rrd is a usage error.
    let bad = forcelab(&["run", "builtin:paper-crack-integral", "--frames", "4"]);
    assert!(!bad.success);
    assert!(bad.stderr.contains("--rrd"), "{}", bad.stderr);
}

#[test]
fn lz4_and_uncompressed_recordings_hold_the_same_data() {
    let dir = scratch_dir("rrd-compression");
    let mut contents = Vec::new();
    let mut sizes = Vec::new();
    for compression in ["off", "lz4"] {
        let rrd = dir.join(format!("{compression}.rrd"));
        let run = forcelab(&[
            "run",
            "builtin:paper-sinusoid",
            "--rrd",
            rrd.to_str().unwrap(),
            "--rrd-compression",
            compression,
        ]);
        assert!(run.success, "{}", run.stderr);
        let c = read(&rrd);
        assert!(c.closed && c.blueprint, "{compression}");
        contents.push((c.rows, c.statics));
        sizes.push(std::fs::metadata(&rrd).unwrap().len());
    }
    assert_eq!(contents[0], contents[1]);
    assert!(sizes[1] < sizes[0], "lz4 {} B, off {} B", sizes[1], sizes[0]);
    // A value it does not know names the choices.
    let bad = forcelab(&[
        "run",
        "builtin:paper-sinusoid",
        "--rrd",
        dir.join("x.rrd").to_str().unwrap(),
        "--rrd-compression",
        "zstd",
    ]);
    assert!(
        !bad.success && bad.stderr.contains("off") && bad.stderr.contains("lz4"),
        "{}",
        bad.stderr
    );
}

/// A disk that fills up during the run (Linux's /dev/full accepts the open and fails every
/// write): the run stops with one error naming the file, not a panic or a silent truncated file.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_one_clear_error_naming_the_recording() {
    let run = forcelab(&["run", "builtin:paper-crack-integral", "--rrd", "/dev/full"]);
    assert!(!run.success);
    assert!(
        run.stderr.contains("cannot write the recording /dev/full") && run.stderr.contains("No space left on device"),
        "{}",
        run.stderr
    );
    assert_eq!(run.stderr.matches("error:").count(), 1, "{}", run.stderr);
}

/// The recording is completed while the CSV and the plot are written; if writing the CSV fails,
/// the error names the CSV and the recording is still closed properly.
#[cfg(target_os = "linux")]
#[test]
fn a_failing_csv_still_leaves_a_complete_recording() {
    let dir = scratch_dir("rrd-csv-full");
    let rrd = dir.join("crack.rrd");
    let run = forcelab(&[
        "run",
        "builtin:paper-crack-integral",
        "--rrd",
        rrd.to_str().unwrap(),
        "--csv",
        "/dev/full",
    ]);
    assert!(!run.success);
    assert!(
        run.stderr.contains("writing /dev/full") && run.stderr.contains("No space left on device"),
        "{}",
        run.stderr
    );
    assert_eq!(run.stderr.matches("error:").count(), 1, "{}", run.stderr);
    let c = read(&rrd);
    assert!(c.closed, "no footer: the recording was not completed");
    assert_eq!(c.rows.get("/plots/force").copied(), Some(6000));
    assert_eq!(c.rows.get("/world/arm/link2").copied(), Some(361));
}
