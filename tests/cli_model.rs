//! End-to-end tests of `forcelab model ...`: the binary against the shipped URDF and the
//! toolbox's published values, and its errors on bad input.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{forcelab, scratch_dir};
use serde_json::Value;

const QN: &str = "0,0.7853981633974483,3.141592653589793,0,0.7853981633974483,0";

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn dynamics_at_qn_matches_the_toolbox() {
    let run = forcelab(&["model", "dynamics", "assets/puma560.urdf", "--q", QN]);
    assert!(run.success, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    let s = &v[0];
    let g = floats(&s["gravity_torque"]);
    let expect = [0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0];
    for i in 0..6 {
        assert!((g[i] - expect[i]).abs() < 0.5e-4, "gravity {i}: {}", g[i]);
    }
    // rigid_tau at rest is gravity; the rigid mass matrix plus the rotor inertia is the toolbox's.
    let tau = floats(&s["rigid_tau"]);
    for i in 0..6 {
        assert!((tau[i] - g[i]).abs() < 1e-12);
    }
    let rotor = floats(&s["rotor_inertia"]);
    let m: Vec<Vec<f64>> = s["rigid_mass_matrix"].as_array().unwrap().iter().map(floats).collect();
    let diag = [3.6594, 4.4137, 0.9378, 0.1925, 0.1713, 0.1941];
    for i in 0..6 {
        assert!((m[i][i] + rotor[i] - diag[i]).abs() < 0.5e-4, "M[{i}][{i}]");
    }
    assert!((m[0][1] - (-0.4044)).abs() < 0.5e-4 && (m[1][2] - 0.3509).abs() < 0.5e-4);
}

#[test]
fn dynamics_reads_a_states_file_and_validates_it() {
    let dir = scratch_dir("states");
    let good = dir.join("states.json");
    std::fs::write(
        &good,
        r#"[{"q":[0,0,0,0,0,0]},{"q":[0.1,0.2,0.3,0.4,0.5,0.6],"qd":[1,1,1,1,1,1],"qdd":[0,1,0,1,0,1]}]"#,
    )
    .unwrap();
    let run = forcelab(&[
        "model",
        "dynamics",
        "assets/puma560.urdf",
        "--states",
        good.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    assert_eq!(v[1]["rigid_mass_matrix"].as_array().unwrap().len(), 6);

    let short = dir.join("short.json");
    std::fs::write(&short, r#"[{"q":[0,0,0]}]"#).unwrap();
    let run = forcelab(&[
        "model",
        "dynamics",
        "assets/puma560.urdf",
        "--states",
        short.to_str().unwrap(),
    ]);
    assert!(!run.success);
    assert!(
        run.stderr
            .contains("state 0: \"q\" has 3 values, the model has 6 joints"),
        "{}",
        run.stderr
    );

    let broken = dir.join("broken.json");
    std::fs::write(&broken, "[{\"q\":[0,0,0,0,0,0]},\n {\"q\": [0,0,0,0,0,x]}]").unwrap();
    let run = forcelab(&[
        "model",
        "dynamics",
        "assets/puma560.urdf",
        "--states",
        broken.to_str().unwrap(),
    ]);
    assert!(!run.success);
    assert!(
        run.stderr.contains("broken.json") && run.stderr.contains("line 2"),
        "{}",
        run.stderr
    );
}

#[test]
fn dynamics_argument_errors_are_clear() {
    let cases: [(&[&str], &str); 4] = [
        (&["model", "dynamics", "assets/puma560.urdf"], "give the state with --q"),
        (
            &["model", "dynamics", "assets/puma560.urdf", "--q", "0,0,0"],
            "--q: 3 values given, the model has 6 joints",
        ),
        (
            &["model", "dynamics", "assets/puma560.urdf", "--q", "0,0,a,0,0,0"],
            "--q: entry 3 'a' is not a number",
        ),
        (
            &["model", "dynamics", "no/such.urdf", "--q", QN],
            "no/such.urdf: cannot read the file",
        ),
    ];
    for (args, expect) in cases {
        let run = forcelab(args);
        assert!(!run.success, "{args:?} should fail");
        assert!(run.stderr.contains(expect), "{args:?}: {}", run.stderr);
    }
}

#[test]
fn inspect_lists_joints_links_and_rotor_data() {
    let run = forcelab(&["model", "inspect", "assets/puma560.urdf", "--json"]);
    assert!(run.success, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["dof"], 6);
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints[1]["name"], "joint2");
    assert!((joints[1]["lower_deg"].as_f64().unwrap() - (-45.0)).abs() < 1e-9);
    assert!((joints[1]["rotor_inertia_kg_m2"].as_f64().unwrap() - 2.32481).abs() < 1e-5);
    assert!((v["bodies"][1]["mass_kg"].as_f64().unwrap() - 17.4).abs() < 1e-12);

    let locked = forcelab(&[
        "model",
        "inspect",
        "assets/puma560.urdf",
        "--lock",
        "joint4=0",
        "--lock",
        "joint5=0",
        "--lock",
        "joint6=0",
    ]);
    assert!(locked.success, "{}", locked.stderr);
    assert!(locked.stdout.contains("3 moving joints"));
    assert!(locked.stdout.contains("tool_flange -> link3"));
}

#[test]
fn bad_urdf_errors_name_file_line_and_problem() {
    let dir = scratch_dir("bad-urdf");
    let text = std::fs::read_to_string(forcelab_tests::asset("puma560.urdf")).unwrap();
    let bad = text.replacen(r#"<parent link="link2"/>"#, r#"<parent link="link9"/>"#, 1);
    let path = dir.join("bad.urdf");
    std::fs::write(&path, bad).unwrap();
    let run = forcelab(&["model", "inspect", path.to_str().unwrap()]);
    assert!(!run.success);
    assert!(
        run.stderr.contains("bad.urdf:")
            && run
                .stderr
                .contains("joint 'joint3': parent link 'link9' does not exist"),
        "{}",
        run.stderr
    );
}

#[test]
fn bench_prints_the_three_timings() {
    let run = forcelab(&["model", "bench", "assets/puma560.urdf", "--iters", "5000"]);
    assert!(run.success, "{}", run.stderr);
    for key in ["rnea_ns ", "crba_ns ", "forward_dynamics_ns "] {
        let line = run
            .stdout
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("no {key} in {}", run.stdout));
        let v: f64 = line[key.len()..].trim().parse().unwrap();
        assert!(v > 0.0 && v.is_finite());
    }
}

#[test]
fn energy_of_the_free_arm_is_reported() {
    let run = forcelab(&[
        "model",
        "energy",
        "assets/puma560.urdf",
        "--seconds",
        "0.5",
        "--integrator",
        "rk4",
    ]);
    assert!(run.success, "{}", run.stderr);
    let line = run.stdout.lines().find(|l| l.starts_with("max_abs_error_j")).unwrap();
    let err: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(err < 1e-6, "{err}");
}

/// `forcelab scenario new` on the shipped PUMA (no download needed): the written scenario loads,
/// names the tool flange, and runs; a missing URDF and an unknown task are clear errors.
#[test]
fn scenario_new_writes_a_runnable_scenario_for_the_puma() {
    let dir = scratch_dir("scenario-new-puma");
    let out = dir.join("puma-crack.toml");
    let urdf = forcelab_tests::asset("puma560.urdf");
    let run = forcelab(&[
        "scenario",
        "new",
        "--urdf",
        urdf.to_str().unwrap(),
        "--task",
        "crack",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    assert!(run.stdout.contains("tool link tool_flange"), "{}", run.stdout);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.contains("kind = \"crack\"") && text.contains("checked when generated"),
        "{text}"
    );
    let again = forcelab(&["run", out.to_str().unwrap()]);
    assert!(again.success, "{}", again.stderr);
    let bad = forcelab(&[
        "scenario",
        "new",
        "--urdf",
        "nope.urdf",
        "--task",
        "crack",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!bad.success && bad.stderr.contains("nope.urdf"), "{}", bad.stderr);
    let task = forcelab(&[
        "scenario",
        "new",
        "--urdf",
        urdf.to_str().unwrap(),
        "--task",
        "wavy",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !task.success && task.stderr.contains("expected flat, crack, sinusoid or curved"),
        "{}",
        task.stderr
    );
}

/// A vendor file's inertia that breaks the triangle inequality (the UR5e's link 2 made so: its
/// small moment a fifth of what it is): `model inspect` loads the nearest physical inertia and
/// says so, in the table and the JSON; `--strict-inertia` refuses it, in `model` and in
/// `scenario new`; a run of a scenario on it prints the warning.
#[test]
fn an_unphysical_inertia_loads_with_a_warning_and_strict_refuses_it() {
    let dir = scratch_dir("model-inertia-repair");
    let text = std::fs::read_to_string(forcelab_tests::asset("ur5e.urdf")).unwrap();
    let broken = text.replace(
        r#"<inertia ixx="0.0145044" ixy="0" ixz="0" iyy="0.1285418875""#,
        r#"<inertia ixx="0.0145044" ixy="0" ixz="0" iyy="0.01""#,
    );
    assert_ne!(broken, text);
    let urdf = dir.join("vendor.urdf");
    std::fs::write(&urdf, &broken).unwrap();
    let u = urdf.to_str().unwrap();
    let inspect = forcelab(&["model", "inspect", u]);
    assert!(inspect.success, "{}", inspect.stderr);
    assert!(
        inspect.stdout.contains("warning: ")
            && inspect.stdout.contains("link 'link2'")
            && inspect.stdout.contains("loaded as"),
        "{}",
        inspect.stdout
    );
    let json = forcelab(&["model", "inspect", u, "--json"]);
    let v: Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(
        v["load_warnings"].as_array().unwrap().len(),
        1,
        "{}",
        v["load_warnings"]
    );
    let strict = forcelab(&["model", "inspect", u, "--strict-inertia"]);
    assert!(
        !strict.success && strict.stderr.contains("--strict-inertia") && strict.stderr.contains("link 'link2'"),
        "{}",
        strict.stderr
    );
    let out = dir.join("crack.toml");
    let new = forcelab(&[
        "scenario",
        "new",
        "--urdf",
        u,
        "--task",
        "crack",
        "--strict-inertia",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !new.success && new.stderr.contains("--strict-inertia"),
        "{}",
        new.stderr
    );
    // A scenario on the file runs, and says what was changed.
    let scenario = std::fs::read_to_string(forcelab_tests::asset("scenarios/ur5e-crack-integral.toml"))
        .unwrap()
        .replace(r#"urdf = "builtin:ur5e""#, &format!("urdf = {:?}", u))
        .replace("duration_s = 6.0", "duration_s = 0.5");
    let path = dir.join("run.toml");
    std::fs::write(&path, scenario).unwrap();
    let run = forcelab(&["run", path.to_str().unwrap()]);
    assert!(run.success, "{}", run.stderr);
    assert!(
        run.stderr.contains("warning: ") && run.stderr.contains("link 'link2'"),
        "{}",
        run.stderr
    );
}
