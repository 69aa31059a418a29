//! `forcelab fit` on a log with contact losses: the hidden-values truth of `cli_fit` run with an
//! integral gain that makes the tool bounce along the table (18 contact losses). Both stages
//! recover the contact and the sensor as from the steady log; the losses give the bias more
//! samples away from the surface.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{forcelab, scratch_dir};

use super::cli_fit::{fit_json, run_csv, scenarios};

#[test]
fn a_log_with_contact_losses_is_fitted_as_a_steady_one() {
    let dir = scratch_dir("fit-losses");
    let (prior, truth) = scenarios(&dir);
    let text = std::fs::read_to_string(&truth).unwrap();
    let law = r#"law = { kind = "proposed", gamma = 0.001 }"#;
    assert!(text.contains(law));
    let bouncing = dir.join("bouncing.toml");
    std::fs::write(
        &bouncing,
        text.replace(law, r#"law = { kind = "proposed", gamma = 0.08 }"#),
    )
    .unwrap();
    let run = forcelab(&["run", bouncing.to_str().unwrap(), "--json"]);
    assert!(run.success, "{}", run.stderr);
    let metrics: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    let losses = metrics["metrics"]["contact_losses"].as_u64().unwrap();
    assert!(losses >= 10, "{losses} contact losses: {}", metrics["metrics"]);
    let log = dir.join("bouncing.csv");
    run_csv(&bouncing, &log);
    for extra in [&["--equation-error-only"][..], &[]] {
        let report = fit_json(&log, &prior, extra);
        let value = |name: &str| {
            let p = report["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .find(|p| p["name"] == name)
                .unwrap();
            assert_eq!(p["identifiable"], true, "{p}");
            p["value"].as_f64().unwrap()
        };
        for (name, truth, tolerance) in [
            ("environment.contact.stiffness", 33_000.0, 330.0),
            ("environment.contact.damping_n_s_per_m", 150.0, 1.5),
            ("surface_offset_m", 0.0008, 8e-6),
            ("sensor.bias_n.0", 0.3, 0.003),
            ("sensor.bias_n.1", -0.2, 0.002),
            ("sensor.bias_n.2", 0.25, 0.012),
        ] {
            let v = value(name);
            assert!((v - truth).abs() <= tolerance, "{extra:?} {name} = {v}, truth {truth}");
        }
        assert!(
            report["residual"]["samples_free"].as_u64().unwrap() > 1000,
            "{}",
            report["residual"]
        );
    }
}
