//! `forcelab fit` end to end on logs from ForceLab itself with hidden values: the PUMA pressing on
//! and sliding along a table whose stiffness (a third of the prior's), damping, height and
//! sensor bias the prior does not know. The fit recovers them; the fitted scenario runs the
//! experiment's force again where the prior's does not; a log that never touches or never
//! slides reports what it cannot determine; bad logs are refused with the file and the line.
//! `forcelab compare` on the same logs is `cli_compare`.
//! docs/fitting.md has the numbers.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use forcelab_tests::{asset, forcelab, scratch_dir};

/// The truth's hidden values.
const STIFFNESS: f64 = 33_000.0;
const DAMPING: f64 = 150.0;
const HEIGHT_M: f64 = 0.0008;
const BIAS: [f64; 3] = [0.3, -0.2, 0.25];

/// The prior (the shipped flat-table experiment, 12 s, its sensor without the low-pass the
/// equation-error model has no term for) and the truth (the hidden values written in).
pub(crate) fn scenarios(dir: &Path) -> (PathBuf, PathBuf) {
    let shipped = std::fs::read_to_string(asset("scenarios/puma-flat-surface.toml")).unwrap();
    let prior = shipped
        .replace("cutoff_hz = 100.0", "# no low-pass")
        .replace("duration_s = 30.0", "duration_s = 12.0");
    assert_ne!(prior, shipped);
    let truth = prior
        .replace(
            "stiffness_n_per_m = 100000.0 }",
            &format!("stiffness_n_per_m = {STIFFNESS} }}\ndamping_n_s_per_m = {DAMPING}"),
        )
        .replace(
            "origin_m = [0.575, -0.15, 0.50]",
            &format!("origin_m = [0.575, -0.15, {}]", 0.5 + HEIGHT_M),
        )
        .replace(
            "bias_n = [0.1, -0.1, 0.2]",
            &format!("bias_n = [{}, {}, {}]", BIAS[0], BIAS[1], BIAS[2]),
        );
    assert_eq!(truth.matches("33000").count(), 1, "the truth has its stiffness");
    let (p, t) = (dir.join("prior.toml"), dir.join("truth.toml"));
    std::fs::write(&p, prior).unwrap();
    std::fs::write(&t, truth).unwrap();
    (p, t)
}

pub(crate) fn run_csv(scenario: &Path, csv: &Path) {
    let run = forcelab(&["run", scenario.to_str().unwrap(), "--csv", csv.to_str().unwrap()]);
    assert!(run.success, "{}", run.stderr);
}

pub(crate) fn fit_json(log: &Path, prior: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "fit",
        log.to_str().unwrap(),
        "--scenario",
        prior.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let run = forcelab(&args);
    assert!(run.success, "{}", run.stderr);
    serde_json::from_str(&run.stdout).unwrap()
}

fn parameter<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no parameter {name} in {report}"))
}

/// A column of a trace CSV by name.
fn column(csv: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let c = lines.next().unwrap().split(',').position(|h| h == name).unwrap();
    lines.map(|l| l.split(',').nth(c).unwrap().parse().unwrap()).collect()
}

fn rms_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// The first `rows` samples of a CSV log.
fn truncated(csv: &Path, rows: usize, out: &Path) -> PathBuf {
    let text = std::fs::read_to_string(csv).unwrap();
    let kept: Vec<&str> = text.lines().take(rows + 1).collect();
    std::fs::write(out, kept.join("\n")).unwrap();
    out.to_path_buf()
}

#[test]
fn a_forcelab_log_with_hidden_values_is_recovered_and_the_fitted_scenario_reproduces_it() {
    let dir = scratch_dir("fit-hidden");
    let (prior, truth) = scenarios(&dir);
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    let fitted = dir.join("fitted.toml");
    let report_dir = dir.join("report");
    let report = fit_json(
        &log,
        &prior,
        &[
            "--out",
            fitted.to_str().unwrap(),
            "--report",
            report_dir.to_str().unwrap(),
        ],
    );
    // --report: report.md with the contact law's force before and after, and its figures.
    let md = std::fs::read_to_string(report_dir.join("report.md")).unwrap();
    let rms_after: f64 = md
        .split("N RMS with the prior's values and by ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(rms_after < 0.1, "{md}");
    assert!(
        md.contains("| `environment.contact.stiffness` |") && md.contains("## Correlations"),
        "{md}"
    );
    for png in ["force_fit.png", "residual.png", "correlation.png"] {
        assert!(image::open(report_dir.join(png)).is_ok(), "{png}");
    }
    let value = |name: &str| {
        let p = parameter(&report, name);
        assert_eq!(p["identifiable"], true, "{p}");
        p["value"].as_f64().unwrap()
    };
    let within = |name: &str, truth: f64, tolerance: f64| {
        let v = value(name);
        assert!(
            (v - truth).abs() <= tolerance,
            "{name} = {v}, truth {truth} (tolerance {tolerance})"
        );
    };
    within("environment.contact.stiffness", STIFFNESS, 0.01 * STIFFNESS);
    within("environment.contact.damping_n_s_per_m", DAMPING, 0.01 * DAMPING);
    within("surface_offset_m", HEIGHT_M, 0.01 * HEIGHT_M);
    within("sensor.bias_n.0", BIAS[0], 0.01 * BIAS[0].abs());
    within("sensor.bias_n.1", BIAS[1], 0.01 * BIAS[1].abs());
    // Along the normal the bias shows only in the 0.18 s before the first touch (its std is
    // the sensor's 0.05 N noise over those samples, about 4 mN).
    within("sensor.bias_n.2", BIAS[2], 0.012);
    within("environment.contact.friction_coefficient", 0.0, 1e-3);
    let stiffness = parameter(&report, "environment.contact.stiffness");
    assert!(stiffness["std"].as_f64().unwrap() > 0.0 && stiffness["prior"] == 100_000.0);
    assert_eq!(
        report["correlation"].as_array().unwrap().len(),
        report["correlation_names"].as_array().unwrap().len()
    );

    // The fitted scenario runs the experiment's force again; the prior's (3 times as stiff,
    // the table 0.8 mm off) does not.
    let text = std::fs::read_to_string(&fitted).unwrap();
    assert!(text.starts_with("# Fitted by `forcelab fit` from"), "{}", &text[..200]);
    let (after, before) = (dir.join("after.csv"), dir.join("before.csv"));
    run_csv(&fitted, &after);
    run_csv(&prior, &before);
    let measured = column(&log, "force_true_n");
    let rms = |csv: &Path| rms_difference(&column(csv, "force_true_n"), &measured);
    let measured_rms = (measured.iter().map(|f| f * f).sum::<f64>() / measured.len() as f64).sqrt();
    let (rms_before, rms_after) = (rms(&before), rms(&after));
    println!("force RMS against the log: prior {rms_before:.3} N, fitted {rms_after:.3} N, of {measured_rms:.2} N");
    assert!(
        rms_after < 0.25 * measured_rms,
        "fitted: {rms_after} N of {measured_rms} N"
    );
    assert!(
        rms_after < 0.25 * rms_before,
        "before {rms_before} N, after {rms_after} N"
    );
}

/// A sensor with a 30-Hz low-pass (the prior knows it): the equation-error stage reads the
/// filter's lag as negative damping and holds the damping at 0; the output-error refinement,
/// which simulates the filter along the log's motion, recovers it.
#[test]
fn a_filtered_sensors_damping_is_recovered_by_the_output_error_refinement() {
    let dir = scratch_dir("fit-filtered");
    let (prior, truth) = scenarios(&dir);
    for path in [&prior, &truth] {
        let text = std::fs::read_to_string(path).unwrap();
        std::fs::write(path, text.replace("# no low-pass", "cutoff_hz = 30.0")).unwrap();
    }
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    let first = fit_json(&log, &prior, &["--equation-error-only"]);
    assert!(
        first["stage"].as_str().unwrap().starts_with("equation error"),
        "{}",
        first["stage"]
    );
    let d = parameter(&first, "environment.contact.damping_n_s_per_m");
    assert!(
        d["value"] == 0.0 && d["note"].as_str().unwrap().starts_with("at its bound 0"),
        "{d}"
    );
    let refined = fit_json(&log, &prior, &[]);
    assert!(
        refined["stage"].as_str().unwrap().starts_with("output error"),
        "{}",
        refined["stage"]
    );
    let value = |name: &str| parameter(&refined, name)["value"].as_f64().unwrap();
    let d = parameter(&refined, "environment.contact.damping_n_s_per_m");
    assert!(
        d["note"].as_str().unwrap().contains("the equation-error stage gave 0"),
        "{d}"
    );
    for (name, truth, tolerance) in [
        ("environment.contact.damping_n_s_per_m", DAMPING, 0.02 * DAMPING),
        ("environment.contact.stiffness", STIFFNESS, 0.01 * STIFFNESS),
        ("surface_offset_m", HEIGHT_M, 0.01 * HEIGHT_M),
        ("sensor.bias_n.0", BIAS[0], 0.01 * BIAS[0].abs()),
        ("sensor_delay_s", 0.0, 2e-4),
    ] {
        let v = value(name);
        assert!((v - truth).abs() <= tolerance, "{name} = {v}, truth {truth}");
    }
    let rms = |r: &serde_json::Value| r["residual"]["rms_n"].as_f64().unwrap();
    assert!(
        rms(&refined) <= rms(&first),
        "{} against {}",
        rms(&refined),
        rms(&first)
    );
}

/// A table tilted by 4 mrad along the path (its normal turned towards +x) beside a prior that
/// has it level: the fit finds the tilt along the path, reports the one across it (the path is a
/// line along x) not identifiable, and the fitted scenario presses as the log does.
#[test]
fn a_tilted_tables_tilt_along_the_path_is_recovered() {
    const TILT_RAD: f64 = 0.004;
    let dir = scratch_dir("fit-tilt");
    let (prior, truth) = scenarios(&dir);
    let text = std::fs::read_to_string(&truth).unwrap();
    let tilted = text.replace("normal = [0.0, 0.0, 1.0]", &format!("normal = [{TILT_RAD}, 0.0, 1.0]"));
    assert_ne!(tilted, text);
    std::fs::write(&truth, tilted).unwrap();
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    let fitted = dir.join("fitted.toml");
    let report = fit_json(&log, &prior, &["--out", fitted.to_str().unwrap()]);
    let tilt_x = parameter(&report, "surface_tilt_x_rad");
    assert_eq!(tilt_x["identifiable"], true, "{tilt_x}");
    let value = tilt_x["value"].as_f64().unwrap();
    assert!(
        (value - TILT_RAD).abs() < 0.02 * TILT_RAD,
        "tilt {value}, truth {TILT_RAD}"
    );
    let tilt_y = parameter(&report, "surface_tilt_y_rad");
    assert_eq!(
        (tilt_y["identifiable"].as_bool(), tilt_y["value"].as_f64()),
        (Some(false), Some(0.0)),
        "{tilt_y}"
    );
    assert!(
        tilt_y["note"]
            .as_str()
            .unwrap()
            .contains("do not spread along the surface's y"),
        "{tilt_y}"
    );
    // The offset at the placement's origin, where the truth's tilted table passes 0.8 mm up.
    let offset = parameter(&report, "surface_offset_m")["value"].as_f64().unwrap();
    assert!((offset - HEIGHT_M).abs() < 0.02 * HEIGHT_M, "offset {offset}");
    let stiffness = parameter(&report, "environment.contact.stiffness")["value"]
        .as_f64()
        .unwrap();
    assert!(
        (stiffness - STIFFNESS).abs() < 0.01 * STIFFNESS,
        "stiffness {stiffness}"
    );
    // The fitted scenario turns the table's normal and runs the log's force again.
    let text = std::fs::read_to_string(&fitted).unwrap();
    assert!(text.contains("normal = [0.00"), "{text}");
    let after = dir.join("after.csv");
    run_csv(&fitted, &after);
    let measured = column(&log, "force_true_n");
    let measured_rms = (measured.iter().map(|f| f * f).sum::<f64>() / measured.len() as f64).sqrt();
    let rms_after = rms_difference(&column(&after, "force_true_n"), &measured);
    println!(
        "tilted table: fitted tilt {value:.6} rad, force RMS against the log {rms_after:.3} N of {measured_rms:.2} N"
    );
    assert!(
        rms_after < 0.05 * measured_rms,
        "fitted: {rms_after} N of {measured_rms} N"
    );
}

#[test]
fn a_log_that_never_touches_or_never_slides_reports_what_it_cannot_determine() {
    let dir = scratch_dir("fit-unexcited");
    let (prior, truth) = scenarios(&dir);
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    // 0.15 s: the tool has not reached the table.
    let free = fit_json(&truncated(&log, 150, &dir.join("free.csv")), &prior, &[]);
    for name in [
        "environment.contact.stiffness",
        "surface_offset_m",
        "environment.contact.damping_n_s_per_m",
    ] {
        let p = parameter(&free, name);
        assert_eq!(p["identifiable"], false, "{p}");
        assert_eq!(p["std"], serde_json::Value::Null);
        assert_eq!(p["value"], p["prior"], "left at the prior: {p}");
        assert!(p["note"].as_str().unwrap().contains("0 samples are in contact"), "{p}");
    }
    assert_eq!(parameter(&free, "sensor.bias_n.0")["identifiable"], true);
    // 3-4.9 s: pressed on the table and still (the path starts at 5 s): nothing slides, and
    // with no sample away from the surface the table's height and the bias along its normal
    // are one constant.
    let text = std::fs::read_to_string(&log).unwrap();
    let still: Vec<&str> = text.lines().take(1).chain(text.lines().skip(3001).take(1900)).collect();
    let still_path = dir.join("still.csv");
    std::fs::write(&still_path, still.join("\n")).unwrap();
    let pressed = fit_json(&still_path, &prior, &[]);
    let mu = parameter(&pressed, "environment.contact.friction_coefficient");
    assert_eq!(mu["identifiable"], false, "{mu}");
    assert!(mu["note"].as_str().unwrap().contains("slide along the surface"), "{mu}");
    for name in ["surface_offset_m", "sensor.bias_n.2"] {
        let p = parameter(&pressed, name);
        assert_eq!(
            (p["identifiable"].as_bool(), &p["value"]),
            (Some(false), &p["prior"]),
            "{p}"
        );
    }
    assert_eq!(pressed["residual"]["samples_free"], 0);
    // Standing still, the contact points do not spread: no tilt.
    for name in ["surface_tilt_x_rad", "surface_tilt_y_rad"] {
        assert_eq!(parameter(&pressed, name)["identifiable"], false, "{name}");
    }
    // --fix holds a parameter at the prior and says so.
    let fixed = fit_json(&log, &prior, &["--fix", "environment.contact.damping_n_s_per_m"]);
    let d = parameter(&fixed, "environment.contact.damping_n_s_per_m");
    assert_eq!(
        (d["value"].as_f64(), d["identifiable"].as_bool()),
        (Some(0.0), Some(false)),
        "{d}"
    );
}

#[test]
fn bad_logs_and_options_are_refused_with_the_file_line_and_what_was_expected() {
    let dir = scratch_dir("fit-bad");
    let (prior, _) = scenarios(&dir);
    let prior = prior.to_str().unwrap();
    let header = "time_s,q_joint1,q_joint2,q_joint3,q_joint4,q_joint5,q_joint6,force_x_n,force_y_n,force_z_n";
    let good_row = "0.0,0,0.785,-3.14,0,-0.785,0,0,0,0";
    let cases = [
        (
            format!("{header}\n{good_row}\n0.001,0,NaN,-3.14,0,-0.785,0,0,0,0\n"),
            "bad.csv:3: column `q_joint2` is NaN; expected a finite number",
        ),
        (
            format!("{}\n{good_row}\n", header.replace(",force_z_n", "")),
            "bad.csv:1: no column `force_z_n`",
        ),
        (
            format!("{}\n{good_row}\n", header.replace("q_joint6", "q_joint7")),
            "column `q_joint7` names joint `joint7`, which the URDF does not have",
        ),
        (
            format!("{header}\n{good_row}\n{good_row}\n"),
            "bad.csv:3: time_s = 0 does not increase",
        ),
    ];
    for (text, expected) in cases {
        let path = dir.join("bad.csv");
        std::fs::write(&path, text).unwrap();
        let out = dir.join("never.toml");
        let run = forcelab(&[
            "fit",
            path.to_str().unwrap(),
            "--scenario",
            prior,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            !run.success && run.stderr.contains(expected),
            "expected `{expected}` in: {}",
            run.stderr
        );
        assert!(!out.exists(), "nothing written");
    }
    let run = forcelab(&["fit", "x.csv", "--scenario", prior, "--fix", "stiffness"]);
    assert!(
        !run.success && run.stderr.contains("--fix stiffness: not a fitted parameter"),
        "{}",
        run.stderr
    );
    let run = forcelab(&["fit", "log.bag", "--scenario", prior]);
    assert!(!run.success && run.stderr.contains("log.bag"), "{}", run.stderr);
}

/// The flat-table experiment four times as fast along the path (0.1 m/s from 3 s: the joints
/// move past the friction's sign ramp, narrowed to 0.01 rad/s in prior and truth alike), the
/// truth with 3 N m Coulomb and 10 N m s/rad viscous friction on every joint beyond the drives'.
fn fast_scenarios(dir: &Path) -> (PathBuf, PathBuf) {
    let (prior, truth) = scenarios(dir);
    let faster = |text: String| {
        text.replace(
            "path = { start_time_s = 5.0, speed_m_per_s = 0.0166667, length_m = 0.25 }",
            "path = { start_time_s = 3.0, speed_m_per_s = 0.1, length_m = 0.25 }",
        )
        .replace(
            "friction_smoothing_rad_per_s = 0.1 ",
            "friction_smoothing_rad_per_s = 0.01 ",
        )
    };
    let prior_text = faster(std::fs::read_to_string(&prior).unwrap());
    let truth_text = faster(std::fs::read_to_string(&truth).unwrap()).replacen(
        "[plant]",
        "[plant]\nfriction = { coulomb_n_m = 3.0, viscous_n_m_s_per_rad = 10.0 }\n",
        1,
    );
    assert!(prior_text.contains("speed_m_per_s = 0.1,") && prior_text.contains("= 0.01 "));
    let (p, t) = (dir.join("prior-fast.toml"), dir.join("truth-fast.toml"));
    std::fs::write(&p, prior_text).unwrap();
    std::fs::write(&t, truth_text).unwrap();
    (p, t)
}

#[test]
fn the_friction_of_the_joints_that_move_is_recovered_and_the_others_are_reported() {
    let dir = scratch_dir("fit-joints");
    let (prior, truth) = fast_scenarios(&dir);
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    let fitted = dir.join("fitted.toml");
    let report = fit_json(&log, &prior, &["--out", fitted.to_str().unwrap()]);
    let friction =
        |joint: &str, kind: &str| parameter(&report, &format!("plant.joint_friction.{joint}.{kind}")).clone();
    // The truth: the prior's (the drives') plus the added 10 N m s/rad and 3 N m.
    for (joint, kind, added, tolerance) in [
        ("joint2", "viscous_n_m_s_per_rad", 10.0, 0.1),
        ("joint3", "viscous_n_m_s_per_rad", 10.0, 0.1),
        ("joint2", "coulomb_neg_n_m", 3.0, 0.05),
        ("joint3", "coulomb_pos_n_m", 3.0, 0.05),
        ("joint3", "coulomb_neg_n_m", 3.0, 0.05),
    ] {
        let p = friction(joint, kind);
        let truth = p["prior"].as_f64().unwrap() + added;
        let v = p["value"].as_f64().unwrap();
        assert_eq!(p["identifiable"], true, "{p}");
        assert!(
            (v - truth).abs() <= tolerance * truth,
            "{joint} {kind}: {v}, truth {truth}"
        );
    }
    // The base joint and two wrist joints do not move along this path.
    for joint in ["joint1", "joint4", "joint6"] {
        let p = friction(joint, "viscous_n_m_s_per_rad");
        assert_eq!(
            (p["identifiable"].as_bool(), &p["value"]),
            (Some(false), &p["prior"]),
            "{p}"
        );
        assert!(p["note"].as_str().unwrap().contains("0 samples move the joint"), "{p}");
    }
    // The contact stage is unchanged by the friction.
    let k = parameter(&report, "environment.contact.stiffness")["value"]
        .as_f64()
        .unwrap();
    assert!((k - STIFFNESS).abs() < 0.01 * STIFFNESS, "{k}");

    // The fitted scenario carries the moving joints' friction (plant.joint_friction) and runs.
    let text = std::fs::read_to_string(&fitted).unwrap();
    let table: toml::Table = text.parse().unwrap();
    let entries = table["plant"]["joint_friction"].as_array().unwrap();
    let joints: Vec<&str> = entries.iter().map(|e| e["joint"].as_str().unwrap()).collect();
    assert!(
        joints.contains(&"joint2") && joints.contains(&"joint3") && !joints.contains(&"joint1"),
        "{joints:?}"
    );
    let joint3 = entries.iter().find(|e| e["joint"].as_str() == Some("joint3")).unwrap();
    // The same number (the TOML and the JSON readers may round its last digit apart).
    let (written, reported) = (
        joint3["viscous_n_m_s_per_rad"].as_float().unwrap(),
        friction("joint3", "viscous_n_m_s_per_rad")["value"].as_f64().unwrap(),
    );
    assert!(
        (written - reported).abs() <= 1e-12 * reported.abs(),
        "{written} {reported}"
    );
    let run = forcelab(&["run", fitted.to_str().unwrap()]);
    assert!(run.success, "{}", run.stderr);
    // A joint the arm does not have is refused by its field.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text.replace("joint = \"joint3\"", "joint = \"joint9\"")).unwrap();
    let run = forcelab(&["run", bad.to_str().unwrap()]);
    assert!(
        !run.success && run.stderr.contains("plant.joint_friction.") && run.stderr.contains("no joint `joint9`"),
        "{}",
        run.stderr
    );
}

#[test]
fn tune_takes_its_robust_ranges_from_a_fit() {
    let dir = scratch_dir("fit-tune");
    let (prior, truth) = scenarios(&dir);
    let log = dir.join("truth.csv");
    run_csv(&truth, &log);
    let fitted = dir.join("fitted.toml");
    let report = fit_json(&log, &prior, &["--out", fitted.to_str().unwrap()]);
    let fit_path = dir.join("fit.json");
    std::fs::write(&fit_path, report.to_string()).unwrap();
    let tuned = dir.join("tuned.toml");
    let run = forcelab(&[
        "tune",
        fitted.to_str().unwrap(),
        "--vary",
        "controller.gamma=0.0005:0.002",
        "--method",
        "grid2",
        "--robust-from",
        fit_path.to_str().unwrap(),
        "--robust-samples",
        "2",
        "--out",
        tuned.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    let header = std::fs::read_to_string(&tuned).unwrap();
    let k = parameter(&report, "environment.contact.stiffness");
    let (value, std) = (k["value"].as_f64().unwrap(), k["std"].as_f64().unwrap());
    let expected = format!(
        "environment.stiffness in [{}, {}]",
        value - 2.0 * std,
        value + 2.0 * std
    );
    assert!(
        header.contains(&expected),
        "expected `{expected}` in:\n{}",
        &header[..header.len().min(1500)]
    );
    assert!(
        header.contains("sensor.bias_n.0 in ["),
        "{}",
        &header[..header.len().min(1500)]
    );
    // A file that is not a fit's report is refused by name.
    let run = forcelab(&[
        "tune",
        fitted.to_str().unwrap(),
        "--vary",
        "controller.gamma=0.0005:0.002",
        "--robust-from",
        prior.to_str().unwrap(),
        "--out",
        tuned.to_str().unwrap(),
    ]);
    assert!(
        !run.success && run.stderr.contains("--robust-from") && run.stderr.contains("not JSON"),
        "{}",
        run.stderr
    );
}
