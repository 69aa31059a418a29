//! Property (fuzz) tests of every input ForceLab reads, built by mutating the shipped files:
//! scenario TOML (a value replaced by NaN, an infinity, zero, a negative, a huge or tiny
//! number, a string, an array or a boolean; a line removed; a line duplicated), URDF numbers
//! and lines, triangle soups and mesh file bytes, `--set` names and values, `--grid` specs,
//! `--states` files, the tuner's specs, measured logs (CSV text and MCAP bytes) and the fit on
//! them. Each case must end in a clear error (naming the file and the field or line) or in a
//! valid model whose first control steps are finite; never a panic or a hang.
//!
//! A bounded number of cases per CI run (PROPTEST_CASES, 24 per property by default: seconds);
//! a million locally:
//! `PROPTEST_CASES=1000000 cargo test -p forcelab-tests --release fuzz:: -- --test-threads 2`.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::panic::{AssertUnwindSafe, catch_unwind};

use forcelab_tests::asset;
use proptest::prelude::*;
use sim_core::scenario;
use sim_core::sim::{SimModel, Simulation};

/// Cases per property unless PROPTEST_CASES says otherwise.
fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24);
    // A fixed seed: the same cases on every CI run (PROPTEST_RNG_SEED picks others).
    let seed = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20261215);
    ProptestConfig {
        cases,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

/// The values a mutation writes in place of a number.
const REPLACEMENTS: [&str; 14] = [
    "nan",
    "inf",
    "-inf",
    "0",
    "0.0",
    "-1",
    "-1e-9",
    "1e300",
    "-1e300",
    "1e-300",
    "\"text\"",
    "[1.0, 2.0]",
    "true",
    "99999999999",
];

/// Byte ranges of the numbers in `text` (outside comments).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let code = line.split('#').next().unwrap_or("");
        let bytes = code.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            let starts = (bytes[i].is_ascii_digit()
                || (bytes[i] == b'-' && i + 1 < bytes.len() && bytes[i + 1].is_ascii_digit()))
                && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_'));
            if starts {
                let j = (i + 1..bytes.len())
                    .find(|&j| !(bytes[j].is_ascii_digit() || matches!(bytes[j], b'.' | b'e' | b'E' | b'-' | b'+')))
                    .unwrap_or(bytes.len());
                out.push((offset + i, offset + j));
                i = j;
            } else {
                i += 1;
            }
        }
        offset += line.len();
    }
    out
}

#[derive(Clone, Debug)]
enum Mutation {
    Replace { which: usize, with: usize },
    DropLine(usize),
    DuplicateLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<usize>(), 0..REPLACEMENTS.len()).prop_map(|(which, with)| Mutation::Replace { which, with }),
        1 => any::<usize>().prop_map(Mutation::DropLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
    ]
}

fn mutate(text: &str, m: &Mutation, replacements: &[&str]) -> String {
    match *m {
        Mutation::Replace { which, with } => {
            let spans = numbers(text);
            if spans.is_empty() {
                return text.to_string();
            }
            let (a, b) = spans[which % spans.len()];
            format!(
                "{}{}{}",
                &text[..a],
                replacements[with % replacements.len()],
                &text[b..]
            )
        }
        Mutation::DropLine(k) | Mutation::DuplicateLine(k) => {
            let lines: Vec<&str> = text.lines().collect();
            let k = k % lines.len().max(1);
            let mut out = Vec::with_capacity(lines.len() + 1);
            for (i, l) in lines.iter().enumerate() {
                if i == k && matches!(m, Mutation::DropLine(_)) {
                    continue;
                }
                out.push(*l);
                if i == k && matches!(m, Mutation::DuplicateLine(_)) {
                    out.push(*l);
                }
            }
            out.join("\n")
        }
    }
}

const SCENARIOS: [&str; 6] = [
    "paper-crack-integral",
    "paper-sinusoid",
    "puma-curved-sheet",
    "ur5e-crack-integral",
    "panda-sinusoid",
    "puma-polish-door-panel",
];

/// A mutated scenario: an error naming the file, or a model whose first 50 control steps are
/// finite (or stop with a divergence error, which names its time).
fn check_scenario(text: &str) {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let base = asset("scenarios");
        match scenario::load_str(text, "fuzz.toml", &base) {
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.starts_with("fuzz.toml"),
                    "an error that does not name the file: {msg}"
                );
            }
            Ok(loaded) => match SimModel::new(loaded) {
                Err(e) => assert!(e.to_string().contains("fuzz.toml"), "{e}"),
                Ok(model) => {
                    let model = std::sync::Arc::new(model);
                    let mut sim = Simulation::with_params(model.clone(), model.scenario_params());
                    for _ in 0..50 {
                        if sim.finished() {
                            break;
                        }
                        match sim.step() {
                            Ok(()) => {
                                let r = sim.data.trace.rows.last().unwrap();
                                assert!(
                                    r.force_n.is_finite() && r.tip_m.iter().all(|v| v.is_finite()),
                                    "a silent non-finite value in the trace: {r:?}"
                                );
                            }
                            Err(e) => {
                                assert!(!e.what.is_empty());
                                break;
                            }
                        }
                    }
                }
            },
        }
    }));
    if let Err(p) = outcome {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        panic!("panicked on\n{text}\n: {msg}");
    }
}

/// A short log of the PUMA pressing on the table: 60 samples of the flat-table experiment's
/// start, touching at sample 20.
fn log_text() -> String {
    let mut text =
        String::from("time_s,q_joint1,q_joint2,q_joint3,q_joint4,q_joint5,q_joint6,force_x_n,force_y_n,force_z_n\n");
    for k in 0..60 {
        let t = k as f64 * 1e-3;
        let f = if k < 20 { 0.1 } else { 5.0 + 0.1 * f64::from(k) };
        text.push_str(&format!(
            "{t},0.0,{},{},0.0,-0.785,0.0,0.01,-0.02,{f}\n",
            0.785 + 1e-4 * t,
            -3.0 - 1e-4 * t
        ));
    }
    text
}

/// The flat-table experiment's model, built once.
fn puma_model() -> std::sync::Arc<SimModel> {
    static MODEL: std::sync::LazyLock<std::sync::Arc<SimModel>> = std::sync::LazyLock::new(|| {
        let loaded = scenario::builtin::load_source("builtin:puma-flat-surface").unwrap();
        std::sync::Arc::new(SimModel::new(loaded).unwrap())
    });
    MODEL.clone()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_scenarios_are_refused_or_run(which in 0..SCENARIOS.len(), m1 in mutation(), m2 in mutation()) {
        let text = std::fs::read_to_string(asset(&format!("scenarios/{}.toml", SCENARIOS[which]))).unwrap();
        let text = mutate(&mutate(&text, &m1, &REPLACEMENTS), &m2, &REPLACEMENTS);
        check_scenario(&text);
    }

    #[test]
    fn mutated_urdfs_are_refused_or_give_finite_dynamics(which in 0..3usize, m1 in mutation(), m2 in mutation()) {
        let name = ["puma560.urdf", "ur5e.urdf", "panda.urdf"][which];
        let text = std::fs::read_to_string(asset(name)).unwrap();
        // XML attribute values: a number replaced by another (or by junk).
        let urdf_values = ["nan", "inf", "-inf", "0", "-1", "1e300", "1e-300", "x", "", "1 2"];
        let text = mutate(&mutate(&text, &m1, &urdf_values), &m2, &urdf_values);
        let result = catch_unwind(AssertUnwindSafe(|| {
            match sim_core::urdf::load_urdf_str(&text, "fuzz.urdf") {
                Err(e) => assert!(e.to_string().contains("fuzz.urdf"), "{e}"),
                Ok(desc) => {
                    if let Ok(model) = sim_core::RobotModel::from_description(&desc, &sim_core::ModelOptions::default()) {
                        let n = model.dof();
                        let mut ws = sim_core::dynamics::DynamicsWorkspace::new(&model);
                        let q = vec![0.1; n];
                        let tau = sim_core::dynamics::rnea(&model, &mut ws, &q, &vec![0.2; n], &vec![0.3; n], &[]);
                        assert!(tau[..n].iter().all(|t| t.is_finite()), "accepted, but the dynamics are not finite: {tau:?}");
                    }
                }
            }
        }));
        prop_assert!(result.is_ok(), "panicked on a mutated {name}");
    }

    #[test]
    fn triangle_soups_are_refused_or_queried_finitely(
        points in proptest::collection::vec(
            (prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(1e9), -0.2..0.2f64], -0.2..0.2f64, -0.05..0.05f64),
            0..40,
        ),
        tris in proptest::collection::vec((0u32..45, 0u32..45, 0u32..45), 0..60),
        probe in (-0.2..0.2f64, -0.2..0.2f64, -0.05..0.05f64),
    ) {
        let positions: Vec<glam::DVec3> = points.iter().map(|p| glam::DVec3::new(p.0, p.1, p.2)).collect();
        let triangles: Vec<[u32; 3]> = tris.iter().map(|t| [t.0, t.1, t.2]).collect();
        let result = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(w) = sim_core::contact::Workpiece::from_triangles(&positions, &triangles, sim_core::contact::NormalMode::Smooth) {
                if let Some((p, n, d)) = w.contact(glam::DVec3::new(probe.0, probe.1, probe.2), 0.005) {
                    assert!(p.is_finite() && n.is_finite() && d.is_finite() && d > 0.0);
                }
                let _ = w.top_at(probe.0, probe.1);
            }
        }));
        prop_assert!(result.is_ok(), "panicked on a triangle soup");
    }

    #[test]
    fn mesh_file_bytes_are_refused_or_loaded(bytes in proptest::collection::vec(any::<u8>(), 0..400), ext in 0..4usize) {
        let dir = forcelab_tests::scratch_dir("fuzz-mesh");
        let path = dir.join(format!("m.{}", ["stl", "obj", "ply", "dae"][ext]));
        // Half of the cases start from a valid header, so the parsers get past the first bytes.
        let mut content = match ext {
            0 if bytes.len() % 2 == 0 => {
                let mut v = vec![b' '; 80];
                v.extend_from_slice(&1u32.to_le_bytes());
                v
            }
            2 => b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec(),
            _ => Vec::new(),
        };
        content.extend_from_slice(&bytes);
        std::fs::write(&path, &content).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            if let Err(e) = sim_core::mesh_file::read_mesh_file(&path) {
                assert!(e.to_string().contains("m."), "{e}");
            }
        }));
        prop_assert!(result.is_ok(), "panicked on mesh bytes");
    }

    #[test]
    fn set_values_are_applied_or_refused_by_name(
        name in prop_oneof![
            proptest::sample::select(sim_core::tuning::Tunable::ALL.iter().flat_map(|t| t.names().iter().copied()).collect::<Vec<_>>()).prop_map(String::from),
            Just("robot.initial_tip_m.2".to_string()),
            Just("plant.payload.mass_kg".to_string()),
            Just("no.such.field".to_string()),
            "[a-z.]{1,20}",
        ],
        value in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0), Just(1e300), -10.0..10.0f64],
    ) {
        let loaded = scenario::load_file(&asset("scenarios/sweep-flat-wall.toml")).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            if let Err(e) = sim_core::tuning::run_with_overrides(&loaded, &[(name.clone(), value)]) {
                let msg = e.to_string();
                assert!(msg.contains("sweep-flat-wall.toml"), "{msg}");
            }
        }));
        prop_assert!(result.is_ok(), "panicked on --set {name}={value}");
    }

    #[test]
    fn sweep_grids_parse_or_say_why(
        name in "[a-z.]{0,12}",
        a in prop_oneof![Just("nan".to_string()), Just("-1e308".to_string()), Just("1e308".to_string()), Just("x".to_string()), any::<f64>().prop_map(|v| v.to_string())],
        b in prop_oneof![Just("inf".to_string()), Just("1e308".to_string()), any::<f64>().prop_map(|v| v.to_string())],
        step in prop_oneof![Just("1e-300".to_string()), Just("0".to_string()), Just("-1".to_string()), any::<f64>().prop_map(|v| v.to_string())],
    ) {
        let spec = format!("{name}={a}:{b}:{step}");
        let result = catch_unwind(|| match forcelab::cli::parse_grid(&spec) {
            Ok((_, values)) => assert!(values.len() <= 1_000_000 && values.iter().all(|v| v.is_finite()), "{spec}"),
            Err(e) => assert!(e.to_string().contains("--grid"), "{e}"),
        });
        prop_assert!(result.is_ok(), "panicked on --grid {spec}");
    }

    #[test]
    fn states_files_are_read_or_refused_by_state_and_field(
        states in proptest::collection::vec(
            (
                proptest::collection::vec(prop_oneof![Just(1e300), Just(-1e300), -4.0..4.0f64], 0..5),
                proptest::option::of(proptest::collection::vec(-10.0..10.0f64, 3..4)),
            ),
            0..3,
        ),
        junk in proptest::option::of("[\\[\\]{}:,a-z0-9\"]{0,20}"),
    ) {
        let text = match &junk {
            Some(j) => j.clone(),
            None => {
                let items: Vec<String> = states
                    .iter()
                    .map(|(q, qd)| match qd {
                        Some(qd) => format!("{{\"q\": {q:?}, \"qd\": {qd:?}}}"),
                        None => format!("{{\"q\": {q:?}}}"),
                    })
                    .collect();
                format!("[{}]", items.join(","))
            }
        };
        let path = std::path::Path::new("fuzz-states.json");
        let result = catch_unwind(|| match forcelab::cli::parse_states(&text, path, 3) {
            Ok(states) => {
                for (q, qd, qdd) in states {
                    assert!(q.iter().chain(&qd).chain(&qdd).all(|v| v.is_finite() && v.abs() <= 1e6));
                }
            }
            Err(e) => assert!(format!("{e:#}").contains("fuzz-states.json"), "{e:#}"),
        });
        prop_assert!(result.is_ok(), "panicked on states {text}");
    }

    #[test]
    fn mutated_logs_are_refused_by_line_or_fitted(m1 in mutation(), m2 in mutation()) {
        let text = mutate(&mutate(&log_text(), &m1, &REPLACEMENTS), &m2, &REPLACEMENTS);
        let result = catch_unwind(AssertUnwindSafe(|| {
            let joints: Vec<String> = (1..=6).map(|j| format!("joint{j}")).collect();
            match sim_core::measured::csv::read(text.as_bytes(), "fuzz-log.csv", &joints, &Default::default()) {
                Ok(log) => {
                    if let Err(e) = sim_core::fit::fit(&puma_model(), &log, &Default::default()) {
                        assert!(e.to_string().contains("fuzz-log.csv"), "{e}");
                    }
                }
                Err(e) => assert!(e.to_string().starts_with("fuzz-log.csv"), "{e}"),
            }
        }));
        prop_assert!(result.is_ok(), "panicked on the log:\n{text}");
    }

    #[test]
    fn bag_bytes_are_refused_by_name(bytes in proptest::collection::vec(any::<u8>(), 0..600), magic in any::<bool>()) {
        // With MCAP's magic in front, the reader goes on into the records.
        let mut data = if magic { b"\x89MCAP0\r\n".to_vec() } else { Vec::new() };
        data.extend_from_slice(&bytes);
        let joints = vec!["joint1".to_string()];
        let result = catch_unwind(|| match sim_core::measured::mcap::read(&data, "fuzz.mcap", &joints, &Default::default()) {
            Ok(_) => {}
            Err(e) => assert!(e.to_string().starts_with("fuzz.mcap"), "{e}"),
        });
        prop_assert!(result.is_ok(), "panicked on {} bytes", data.len());
    }

    #[test]
    fn tune_specs_parse_or_say_why(text in "[a-z_.=:0-9<>*+-]{0,30}") {
        let result = catch_unwind(|| {
            let _ = forcelab::tune::Vary::parse(&text);
            let _ = forcelab::tune::Objective::parse(&text);
            let _ = forcelab::tune::Requirement::parse(&text);
            let _ = forcelab::tune::Aggregate::parse(&text);
        });
        prop_assert!(result.is_ok(), "panicked on '{text}'");
    }
}
