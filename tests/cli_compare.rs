//! `forcelab compare` end to end on the logs of `cli_fit`: a log beside the scenario it came
//! from, its clock moved on, is aligned (the lag found) and equal channel by channel; beside
//! the prior and beside the fitted scenario its force mismatch is measured. docs/fitting.md has
//! the numbers.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use forcelab_tests::{forcelab, scratch_dir};

use super::cli_fit::{fit_json, run_csv, scenarios};

/// The log with its clock moved on by `offset_s` (a robot's clock does not start at 0).
fn shifted(csv: &Path, offset_s: f64, out: &Path) -> PathBuf {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let mut kept = vec![lines.next().unwrap().to_string()];
    for l in lines {
        let (t, rest) = l.split_once(',').unwrap();
        kept.push(format!("{},{rest}", t.parse::<f64>().unwrap() + offset_s));
    }
    std::fs::write(out, kept.join("\n")).unwrap();
    out.to_path_buf()
}

fn compare_json(log: &Path, scenario: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "compare",
        log.to_str().unwrap(),
        "--scenario",
        scenario.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let run = forcelab(&args);
    assert!(run.success, "{}", run.stderr);
    serde_json::from_str(&run.stdout).unwrap()
}

fn mismatch(report: &serde_json::Value, channel: &str, what: &str) -> f64 {
    let m = report["mismatch"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == channel)
        .unwrap();
    m[what].as_f64().unwrap()
}

#[test]
fn compare_aligns_a_log_with_its_scenario_and_measures_the_prior_and_the_fit() {
    let dir = scratch_dir("compare");
    let (prior, truth) = scenarios(&dir);
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    // The log beside the run it came from, its clock 1000.004 s on: the lag is found, the
    // channels agree.
    let late = shifted(&log, 1000.004, &dir.join("late.csv"));
    let out = dir.join("beside-truth");
    let rrd = dir.join("compare.rrd");
    let same = compare_json(
        &late,
        &truth,
        &[
            "--out",
            out.to_str().unwrap(),
            "--rrd",
            rrd.to_str().unwrap(),
            "--scenario-motion",
        ],
    );
    assert_eq!(same["followed"], serde_json::Value::Null);
    // The recording: both sides of every channel on the log's timeline, both tool paths, the
    // part, closed properly.
    let recording = crate::cli_rerun::read(&rrd);
    assert!(recording.closed);
    for side in ["log", "simulation"] {
        let rows = recording
            .rows
            .get(&format!("/compare/force_normal_n/{side}"))
            .copied()
            .unwrap_or(0);
        assert_eq!(rows, 11_999, "{side}: {:?}", recording.rows.keys().collect::<Vec<_>>());
        assert!(recording.rows.contains_key(&format!("/compare/tau_joint3_n_m/{side}")));
    }
    for path in ["/world/log_tool_path", "/world/simulated_tool_path", "/world/surface"] {
        assert!(recording.statics.contains(path), "{path}: {:?}", recording.statics);
    }
    assert!(
        (same["lag_s"].as_f64().unwrap() - 1000.004).abs() < 1e-6,
        "{}",
        same["lag_s"]
    );
    // The clock's offset leaves rounding in the interpolation: 1e-5 N of 20 N.
    assert!(mismatch(&same, "force_normal_n", "rms") < 1e-3, "{same}");
    // The trace's angles are the true ones at the row's time: the log's tool is the
    // simulation's to rounding (it was 13 um off when the angles were the period's end).
    for axis in ["tip_x_m", "tip_y_m", "tip_z_m"] {
        assert!(mismatch(&same, axis, "rms") < 1e-9, "{axis}: {same}");
    }
    assert!(mismatch(&same, "tau_joint2_n_m", "rms") < 1e-6, "{same}");
    for file in [
        "compare.csv",
        "mismatch.json",
        "force.png",
        "position.png",
        "torque.png",
    ] {
        assert!(out.join(file).exists(), "{file}");
    }
    let png = image::open(out.join("force.png")).unwrap();
    assert!(png.width() >= 800);
    let csv_header = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert!(csv_header.starts_with("time_s,force_normal_n_measured,force_normal_n_simulated,tip_x_m_measured"));

    // The prior's run is off where the fitted scenario's is not.
    let fitted = dir.join("fitted.toml");
    let _ = fit_json(&log, &prior, &["--out", fitted.to_str().unwrap()]);
    let before = mismatch(&compare_json(&log, &prior, &[]), "force_normal_n", "rms");
    let after = mismatch(&compare_json(&log, &fitted, &[]), "force_normal_n", "rms");
    println!("force RMS beside the log: prior {before:.3} N, fitted {after:.3} N");
    assert!(before > 0.2 && after < 0.25 * before, "before {before}, after {after}");
}

/// A scenario whose own path starts earlier and runs faster than the log's: with
/// `--scenario-motion` the tools part by centimetres; made to follow the log's motion (the
/// default) the plan is the log's (its start time and speed recovered) and the tools agree to
/// micrometres.
#[test]
fn compare_follows_the_logs_motion_where_the_scenarios_own_plan_differs() {
    let dir = scratch_dir("compare-follow");
    let (_, truth) = scenarios(&dir);
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    let text = std::fs::read_to_string(&truth).unwrap();
    let own_path = "path = { start_time_s = 5.0, speed_m_per_s = 0.0166667, length_m = 0.25 }";
    assert!(text.contains(own_path));
    let other = dir.join("other.toml");
    let other_path = "path = { start_time_s = 2.0, speed_m_per_s = 0.03, length_m = 0.25 }";
    std::fs::write(&other, text.replace(own_path, other_path)).unwrap();
    let own = compare_json(&log, &other, &["--scenario-motion"]);
    let followed = compare_json(&log, &other, &[]);
    let m = &followed["followed"];
    println!(
        "followed: start {} s, speed {} m/s, travel {} m, plan RMS {} m; tool x RMS {} m (own plan {} m)",
        m["start_time_s"],
        m["speed_m_per_s"],
        m["travel_m"],
        m["plan_rms_m"],
        mismatch(&followed, "tip_x_m", "rms"),
        mismatch(&own, "tip_x_m", "rms")
    );
    assert!((m["start_time_s"].as_f64().unwrap() - 5.0).abs() < 5e-3, "{m}");
    assert!(
        (m["speed_m_per_s"].as_f64().unwrap() / 0.0166667 - 1.0).abs() < 1e-3,
        "{m}"
    );
    assert!(mismatch(&own, "tip_x_m", "rms") > 0.05, "{own}");
    assert!(mismatch(&followed, "tip_x_m", "rms") < 2e-5, "{followed}");
    assert!(mismatch(&followed, "force_normal_n", "rms") < 0.05, "{followed}");
    // A log that runs the path backwards is refused, naming the direction.
    let reversed = dir.join("reversed.toml");
    let forwards = "path_direction = [1.0, 0.0, 0.0]";
    assert!(text.contains(forwards));
    std::fs::write(&reversed, text.replace(forwards, "path_direction = [-1.0, 0.0, 0.0]")).unwrap();
    let refused = forcelab(&[
        "compare",
        log.to_str().unwrap(),
        "--scenario",
        reversed.to_str().unwrap(),
    ]);
    assert!(!refused.success);
    assert!(
        refused.stderr.contains("truth.csv: the log's tool travels 0.11")
            && refused.stderr.contains("against the scenario's path direction"),
        "{}",
        refused.stderr
    );

    // A surface path (the door panel's raster) rests at its vertices: its start time and speed
    // are searched against the path's own profile, not read off a line.
    let door_text = std::fs::read_to_string(forcelab_tests::asset("scenarios/puma-polish-door-panel.toml")).unwrap();
    let door_path = "path = { start_time_s = 3.0, speed_m_per_s = 0.04 }";
    assert!(door_text.contains(door_path));
    let (door, door_other) = (dir.join("door.toml"), dir.join("door-other.toml"));
    std::fs::write(&door, &door_text).unwrap();
    std::fs::write(
        &door_other,
        door_text.replace(door_path, "path = { start_time_s = 1.0, speed_m_per_s = 0.06 }"),
    )
    .unwrap();
    let door_log = dir.join("door.csv");
    run_csv(&door, &door_log);
    let door_own = compare_json(&door_log, &door_other, &["--scenario-motion"]);
    let door_followed = compare_json(&door_log, &door_other, &[]);
    let m = &door_followed["followed"];
    assert_eq!(m["surface_path"], true);
    assert!((m["start_time_s"].as_f64().unwrap() - 3.0).abs() < 5e-3, "{m}");
    assert!((m["speed_m_per_s"].as_f64().unwrap() / 0.04 - 1.0).abs() < 1e-3, "{m}");
    assert!(mismatch(&door_own, "tip_x_m", "rms") > 0.01, "{door_own}");
    assert!(mismatch(&door_followed, "tip_x_m", "rms") < 2e-5, "{door_followed}");
}
