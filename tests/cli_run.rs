//! End-to-end tests of `forcelab run` and `forcelab stability`, and of scenario-file errors.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{forcelab, repo_root, scratch_dir};
use serde_json::Value;

#[test]
fn run_prints_metrics_timing_and_writes_the_csv() {
    let dir = scratch_dir("run-csv");
    let csv = dir.join("trace.csv");
    let run = forcelab(&[
        "run",
        "assets/scenarios/paper-crack-integral.toml",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["control_steps"], 6000);
    assert_eq!(v["physics_steps"], 60000);
    assert!(v["real_time_factor"].as_f64().unwrap() > 1.0);
    assert!(v["metrics"]["rms_error_moving_n"].as_f64().unwrap() < 1.0);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "time_s",
        "force_desired_n",
        "force_n",
        "in_contact",
        "tip_x_m",
        "tip_y_m",
        "tip_z_m",
        "wall_depth_m",
        "wall_estimate_m",
        "tau_0_n_m",
        "tau_2_n_m",
    ] {
        assert!(header.contains(&col), "missing column {col}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 6000);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let idx = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let last = rows.last().unwrap();
    assert!((last[idx("force_n")] - 20.0).abs() < 0.1);
    assert_eq!(last[idx("in_contact")], 1.0);
    // The wall is at x = 0.60 m; the estimate 3 cm inside it, both for the ball's centre.
    assert!((last[idx("wall_estimate_m")] - (0.60 - 0.005 + 0.03)).abs() < 1e-12);
}

#[test]
fn text_report_and_builtin_scenarios() {
    let run = forcelab(&["run", "builtin:paper-sinusoid"]);
    assert!(run.success, "{}", run.stderr);
    for key in [
        "real-time factor",
        "first contact",
        "overshoot",
        "settling (5 %)",
        "RMS error moving",
        "contact losses",
    ] {
        assert!(run.stdout.contains(key), "{key} missing from {}", run.stdout);
    }
    let bad = forcelab(&["run", "builtin:nope"]);
    assert!(
        !bad.success
            && bad.stderr.contains("no built-in scenario 'nope'")
            && bad.stderr.contains("paper-crack-integral")
    );
}

#[test]
fn stability_reports_polynomial_poles_and_bounds() {
    let run = forcelab(&["stability", "assets/scenarios/paper-crack-integral.toml", "--json"]);
    assert!(run.success, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    let s = &v["summary"];
    assert!((s["gamma_bound_continuous"].as_f64().unwrap() - 0.44).abs() < 1e-12);
    let cases = s["per_stiffness"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    assert_eq!(
        cases[0]["continuous_polynomial"][3].as_f64().unwrap(),
        40_000.0 * 0.3 / 1e-3
    );
    assert_eq!(cases[0]["continuous_poles"].as_array().unwrap().len(), 3);
    let bound = cases[0]["gamma_bound_discrete"].as_f64().unwrap();
    assert!(bound > 0.3 && bound < 1.0, "{bound}");
    assert!(s["alpha_bound_at_start"].as_f64().unwrap() > s["alpha"].as_f64().unwrap());
    let text = forcelab(&["stability", "assets/scenarios/paper-crack-integral.toml"]);
    assert!(
        text.stdout
            .contains("characteristic polynomial  1 s^3 + 440 s^2 + 40000 s + 12000000"),
        "{}",
        text.stdout
    );
}

fn scenario_error(edit: impl Fn(&str) -> String) -> String {
    let dir = scratch_dir(&format!("bad-scenario-{}", std::process::id()));
    let text = std::fs::read_to_string(repo_root().join("assets/scenarios/paper-crack-integral.toml")).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, edit(&text)).unwrap();
    let run = forcelab(&["run", path.to_str().unwrap()]);
    assert!(!run.success);
    let _ = std::fs::remove_dir_all(&dir);
    run.stderr
}

/// 1-based line of the first line of the shipped crack scenario that starts with `prefix`.
fn line_of(prefix: &str) -> usize {
    let text = std::fs::read_to_string(repo_root().join("assets/scenarios/paper-crack-integral.toml")).unwrap();
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn scenario_errors_give_file_line_column_and_field() {
    let e = scenario_error(|t| t.replace("duration_s = 6.0", "duration_s = 6.0\nduraton = 1"));
    assert!(
        e.contains("bad.toml") && e.contains("line 6") && e.contains("unknown field `duraton`"),
        "{e}"
    );
    let e = scenario_error(|t| t.replace("force_desired_n = 20.0", "force_desired_n = \"twenty\""));
    assert!(
        e.contains("bad.toml") && e.contains("force_desired_n") && e.contains("line"),
        "{e}"
    );
    let e = scenario_error(|t| {
        t.replace(
            "path = { m = 1.0, b = 440.0, k = 300.0 }",
            "path = { m = 1.0, b = -440.0, k = 300.0 }",
        )
    });
    let line = line_of("path = { m = 1.0");
    assert!(
        e.contains(&format!("bad.toml:{line}:")) && e.contains("controller.gains.path.b: -440 is not a damping >= 0"),
        "{e}"
    );
    let e = scenario_error(|t| t.replace("depth_m = 0.02 ", "depth_m = 0.08 "));
    assert!(
        e.contains("environment.surface.thickness_m") && e.contains("thicker than the crack is deep"),
        "{e}"
    );
    let e = scenario_error(|t| {
        t.replace(
            "segments = [[0.0, 40000.0], [3.0, 80000.0]]",
            "segments = [[0.0, 40000.0], [3.0, -80000.0]]",
        )
    });
    assert!(
        e.contains(&format!("bad.toml:{}:", line_of("segments =")))
            && e.contains("environment.contact.stiffness.segments[1]"),
        "{e}"
    );
    let e = scenario_error(|t| t.replace("origin_m = [0.60, -0.15, 0.75]", "origin_m = [3.60, -0.15, 0.75]"));
    assert!(
        e.contains("environment.placement.origin_m") && e.contains("a surface the arm can reach"),
        "{e}"
    );
    let e = scenario_error(|t| t.replace("physics_rate_hz = 10000.0", "physics_rate_hz = 2500.0"));
    assert!(
        e.contains("simulation.physics_rate_hz") && e.contains("integer multiple of the control rate"),
        "{e}"
    );
}

/// `run --set` gives the trace of a scenario file edited to the same values, byte for byte;
/// aliases and dotted paths are the names `sweep --grid` takes; bad input names the parameter.
#[test]
fn run_set_equals_an_edited_scenario_file() {
    let dir = scratch_dir("run-set");
    let text = std::fs::read_to_string(repo_root().join("assets/scenarios/paper-crack-integral.toml")).unwrap();
    let edited = text
        .replace(
            "law = { kind = \"proposed\", gamma = 0.3 }",
            "law = { kind = \"proposed\", gamma = 0.2 }",
        )
        .replace(
            "force = { m = 1.0, b = 440.0, k = 300.0 }",
            "force = { m = 1.0, b = 350.0, k = 300.0 }",
        )
        .replace("start_time_s = 0.0,", "start_time_s = 0.5,");
    for edit in ["gamma = 0.2 }", "b = 350.0", "start_time_s = 0.5"] {
        assert!(edited.contains(edit), "the edit {edit} applied");
    }
    let file = dir.join("edited.toml");
    std::fs::write(&file, edited).unwrap();
    let (a, b) = (dir.join("set.csv"), dir.join("file.csv"));
    let set = forcelab(&[
        "run",
        "builtin:paper-crack-integral",
        "--set",
        "controller.gamma=0.2",
        "--set",
        "controller.gains.force.b=350",
        "--set",
        "task.path.start_time_s=0.5",
        "--csv",
        a.to_str().unwrap(),
    ]);
    assert!(set.success, "{}", set.stderr);
    let from_file = forcelab(&["run", file.to_str().unwrap(), "--csv", b.to_str().unwrap()]);
    assert!(from_file.success, "{}", from_file.stderr);
    let (ta, tb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(ta == tb, "run --set and the edited file differ");
    let plain = forcelab(&["run", "builtin:paper-crack-integral", "--csv", b.to_str().unwrap()]);
    assert!(
        plain.success && std::fs::read(&b).unwrap() != ta,
        "the overrides changed the run"
    );
    for (arg, want) in [
        (
            "controller.gamma=-1",
            "parameter controller.gamma: -1 is not a per-sample integral gain >= 0",
        ),
        ("controller.gamma", "expected NAME=VALUE"),
        ("controller.gamma=abc", "expected a number after '='"),
        ("controller.gains.force.c=1", "unknown field `c`"),
    ] {
        let bad = forcelab(&["run", "builtin:paper-crack-integral", "--set", arg]);
        assert!(!bad.success && bad.stderr.contains(want), "--set {arg}: {}", bad.stderr);
    }
}

/// A run far larger than usual (3e8 physics steps: 0.3 s at 1 GHz) is refused with the
/// estimate and the option that allows it, instead of running for minutes without a word.
#[test]
fn a_huge_run_is_refused_with_its_size_unless_allowed() {
    let dir = forcelab_tests::scratch_dir("huge-run");
    let text = std::fs::read_to_string(forcelab_tests::asset("scenarios/paper-crack-integral.toml"))
        .unwrap()
        .replace("duration_s = 6.0", "duration_s = 0.3")
        .replace("physics_rate_hz = 10000.0", "physics_rate_hz = 1000000000.0");
    std::fs::write(dir.join("huge.toml"), text).unwrap();
    let out = std::process::Command::new(forcelab_tests::forcelab_bin())
        .arg("run")
        .arg(dir.join("huge.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("3.000e8 physics steps") && err.contains("--allow-large"),
        "{err}"
    );
    // The option is global and a normal run is unaffected by it.
    let ok = std::process::Command::new(forcelab_tests::forcelab_bin())
        .args(["run", "builtin:sweep-flat-wall", "--allow-large"])
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
}

/// `--help` of every command that takes parameter names lists each name of the one table
/// (`sim_core::fields`) with its unit and rule; a name the table does not have is refused by
/// `--set` with the same words a scenario file's error uses.
#[test]
fn help_lists_every_parameter_name_from_the_table() {
    use sim_core::fields::Tunable;
    for command in [
        &["run", "--help"][..],
        &["stability", "--help"],
        &["sweep", "--help"],
        &["tune", "--help"],
        &["gui", "--help"],
    ] {
        let r = forcelab(command);
        assert!(r.success, "{command:?}: {}", r.stderr);
        for t in Tunable::ALL {
            let line = format!("{} [{}]: {}", t.names().join(", "), t.unit(), t.rule().expected());
            assert!(r.stdout.contains(&line), "{command:?} lacks {line:?}:\n{}", r.stdout);
        }
    }
    let r = forcelab(&["run", "builtin:sweep-flat-wall", "--set", "controller.gains.force.b=-1"]);
    assert!(!r.success);
    assert!(
        r.stderr.contains("controller.gains.force.b") && r.stderr.contains("-1 is not a damping >= 0"),
        "{}",
        r.stderr
    );
}
