//! A ForceLab recording read back as a log (a run is a log): `forcelab fit` of a run's `.rrd`
//! gives the same parameters, to the bit, as the fit of the same run's trace CSV, and `compare`
//! reads it; a recording cut short is read up to where it ends, with a note; a file that is not
//! a recording, a recording of another arm, and options that only a CSV takes are refused.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{forcelab, scratch_dir};

use super::cli_fit::{fit_json, scenarios};

#[test]
fn a_recording_is_a_log_and_fits_as_its_trace_does() {
    let dir = scratch_dir("rrd-log");
    let (prior, truth) = scenarios(&dir);
    let (rrd, csv) = (dir.join("truth.rrd"), dir.join("truth.csv"));
    let run = forcelab(&[
        "run",
        truth.to_str().unwrap(),
        "--rrd",
        rrd.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    let (from_rrd, from_csv) = (fit_json(&rrd, &prior, &[]), fit_json(&csv, &prior, &[]));
    assert_eq!(from_rrd["samples"], 12_000);
    assert_eq!(from_rrd["parameters"], from_csv["parameters"]);
    assert_eq!(from_rrd["correlation"], from_csv["correlation"]);
    let k = from_rrd["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "environment.contact.stiffness")
        .unwrap();
    assert!((k["value"].as_f64().unwrap() - 33_000.0).abs() < 330.0, "{k}");
    let compare = forcelab(&[
        "compare",
        rrd.to_str().unwrap(),
        "--scenario",
        truth.to_str().unwrap(),
        "--scenario-motion",
    ]);
    assert!(
        compare.success && compare.stdout.contains("force_normal_n"),
        "{}",
        compare.stderr
    );

    // Cut short (a run killed before it finished writing): the rows every series has, a note.
    let bytes = std::fs::read(&rrd).unwrap();
    let cut = dir.join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 5]).unwrap();
    let partial = fit_json(&cut, &prior, &[]);
    let samples = partial["samples"].as_u64().unwrap();
    assert!(samples > 1000 && samples < 12_000, "{samples}");
    assert!(
        partial["log_notes"][0].as_str().unwrap().contains("cut short"),
        "{}",
        partial["log_notes"]
    );

    // Refused: not a recording, another arm, CSV-only options.
    let not_rrd = dir.join("not.rrd");
    std::fs::write(&not_rrd, "time_s,q_joint1\n0,0\n").unwrap();
    let refused = |log: &std::path::Path, scenario: &str, extra: &[&str], expected: &str| {
        let mut args = vec!["fit", log.to_str().unwrap(), "--scenario", scenario];
        args.extend_from_slice(extra);
        let r = forcelab(&args);
        assert!(!r.success && r.stderr.contains(expected), "{}", r.stderr);
    };
    refused(
        &not_rrd,
        prior.to_str().unwrap(),
        &[],
        "not.rrd: cannot read the log: not a Rerun recording",
    );
    refused(
        &rrd,
        "builtin:panda-crack-integral",
        &[],
        "the recording's arm has the joints joint1, joint2, joint3, joint4, joint5, joint6; the scenario's arm has panda_joint1",
    );
    refused(
        &rrd,
        prior.to_str().unwrap(),
        &["--map", "time_s=t"],
        "--map is for CSV logs",
    );
    refused(
        &rrd,
        prior.to_str().unwrap(),
        &["--wrench-frame", "tool_flange"],
        "in the robot's base frame",
    );
}
