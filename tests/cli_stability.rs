//! `forcelab stability --verify-s`: the reported small-signal bound against long simulated runs
//! at the case that decides it. docs/integral-gain.md has the table over every shipped scenario
//! and six generated ones.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::forcelab;

/// The check's JSON for a scenario: (bound, own, rings down at 0.9x, rings down at 1.1x, the
/// method of the deciding case).
fn check(scenario: &str, seconds: &str) -> (f64, f64, bool, bool, String) {
    let r = forcelab(&["stability", scenario, "--verify-s", seconds, "--own", "--json"]);
    assert!(r.success, "{}", r.stderr);
    let json: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let c = &json["check"];
    let method = json["summary"]["small_signal"][0]["method"]
        .as_str()
        .unwrap()
        .to_string();
    (
        c["bound"].as_f64().unwrap(),
        c["own"].as_f64().expect("the loop's own boundary"),
        c["rings_down_below"].as_bool().unwrap(),
        c["rings_down_above"].as_bool().unwrap(),
        method,
    )
}

/// On the PUMA flat table (the drives' Coulomb friction differs by direction) the reported
/// bound is the probed one, and 12-s runs from the settled loop ring down at 0.9x it and do not
/// at 1.1x; the loop's own boundary by those runs is within 10 % (measured 0.0949 against
/// 0.0949; the linearised bound, reported before 2026-12-22, was 0.1230). On the sweep arm
/// (symmetric friction) the bound stays the linearised one and the same holds (0.4842 against
/// 0.4831).
#[test]
fn the_reported_bound_is_the_loops_own_by_long_runs() {
    for (scenario, method) in [
        ("builtin:puma-flat-surface", "simulated_probe"),
        ("builtin:sweep-flat-wall", "linearised"),
    ] {
        let (bound, own, below, above, m) = check(scenario, "12");
        println!("{scenario}: bound {bound:.4}, own {own:.4} ({m})");
        assert_eq!(m, method, "{scenario}");
        assert!(
            below && !above,
            "{scenario}: rings down at 0.9x {below}, at 1.1x {above}"
        );
        assert!((bound / own - 1.0).abs() <= 0.1, "{scenario}: bound {bound}, own {own}");
    }
    let r = forcelab(&["stability", "builtin:sweep-flat-wall", "--verify-s=-1"]);
    assert!(
        !r.success
            && r.stderr
                .contains("--verify-s -1: expected a positive number of seconds"),
        "{}",
        r.stderr
    );
}

/// A loop that rings down to its own rounding is called so, also where its forces round at more
/// than 1e-9 N: on the PUMA's generated flat task (no drive friction: the linearised bound) at
/// 0.9x the bound the gap falls from 2.9e-2 N to about 1e-9 N within 20 s and stays there, and a
/// 60-s check read that rounding's late-to-early ratio (1.5) as "does not ring down" until the
/// floor was made relative to the nudge's own response (1e-6 of it).
#[test]
fn a_gap_at_rounding_level_rings_down_over_a_long_check() {
    let dir = forcelab_tests::scratch_dir("stability-rounding");
    let scenario = dir.join("puma-flat.toml");
    let urdf = forcelab_tests::asset("puma560.urdf");
    let made = forcelab(&[
        "scenario",
        "new",
        "--urdf",
        urdf.to_str().unwrap(),
        "--task",
        "flat",
        "--out",
        scenario.to_str().unwrap(),
    ]);
    assert!(made.success, "{}", made.stderr);
    let r = forcelab(&["stability", scenario.to_str().unwrap(), "--verify-s", "60", "--json"]);
    assert!(r.success, "{}", r.stderr);
    let json: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let c = &json["check"];
    assert_eq!(json["summary"]["small_signal"][0]["method"], "linearised");
    // The ratio itself is rounding noise's (above the 0.5 threshold), the verdict the floor's.
    assert!(c["growth_below"].as_f64().unwrap() > 0.5, "{c}");
    assert_eq!(
        (c["rings_down_below"].as_bool(), c["rings_down_above"].as_bool()),
        (Some(true), Some(false)),
        "{c}"
    );
}
