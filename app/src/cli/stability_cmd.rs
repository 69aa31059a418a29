//! `forcelab stability`: the stability analysis of a scenario (`sim::stability_summary`) as
//! text or JSON: the gamma bounds (continuous, small-signal per case, bouncing), the force-axis
//! model, TDE's alpha against its bounds, the bounds along the path; with `--verify-s` the
//! small-signal bound checked by long simulated runs (docs/integral-gain.md).

use std::io::Write;
use std::path::Path;

use serde::Serialize;
use sim_core::sim::{Simulation, StabilitySummary};

use crate::scenarios::build;

#[derive(Serialize)]
struct StabilityReport<'a> {
    scenario: &'a str,
    summary: &'a StabilitySummary,
    /// With --verify-s: the long runs at the deciding case.
    #[serde(skip_serializing_if = "Option::is_none")]
    check: Option<sim_core::sim::small_signal::BoundCheck>,
}

/// Prints the stability analysis of a scenario; with `verify` = (seconds, own) also the check
/// of its small-signal bound by long runs (and the loop's own boundary by them).
pub fn stability(
    path: &Path,
    set: &[(String, f64)],
    json: bool,
    verify: Option<(f64, bool)>,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let sim = build(path, set)?;
    let summary = sim.stability();
    let check = match verify {
        Some((seconds, own)) => bound_check(&sim, &summary, seconds, own)?,
        None => None,
    };
    let report = StabilityReport {
        scenario: &sim.model.loaded.scenario.name,
        summary: &summary,
        check,
    };
    if json {
        serde_json::to_writer_pretty(&mut *out, &report)?;
        writeln!(out)?;
        return Ok(());
    }
    writeln!(out, "scenario {}", report.scenario)?;
    write_gamma_bounds(&summary, out)?;
    if let Some(c) = &report.check {
        write_check(c, out)?;
    } else if verify.is_some() {
        writeln!(out, "check by long runs: no finite small-signal bound to check")?;
    }
    write_force_axis_model(&summary, out)?;
    write_alpha_bounds(&summary, sim.model.plant.compliance.is_some(), out)?;
    write_along_path(&summary, out)
}

/// The long runs at the case that decides the small-signal bound (the lowest gamma_max).
fn bound_check(
    sim: &Simulation,
    s: &StabilitySummary,
    seconds: f64,
    own: bool,
) -> anyhow::Result<Option<sim_core::sim::small_signal::BoundCheck>> {
    if !(seconds > 0.0 && seconds.is_finite()) {
        anyhow::bail!("--verify-s {seconds}: expected a positive number of seconds");
    }
    let deciding = s
        .small_signal
        .iter()
        .filter(|c| c.gamma_max.is_some_and(f64::is_finite))
        .min_by(|a, b| a.gamma_max.unwrap_or(0.0).total_cmp(&b.gamma_max.unwrap_or(0.0)));
    let Some(case) = deciding else { return Ok(None) };
    sim_core::sim::small_signal::check_bound(&sim.model, &sim.params, case, seconds, own)
        .map_err(|e| anyhow::anyhow!("the check by long runs failed: at t = {:.4} s {}", e.time_s, e.what))
}

/// The check's lines.
fn write_check(c: &sim_core::sim::small_signal::BoundCheck, out: &mut impl Write) -> anyhow::Result<()> {
    let side = |g: f64, down: bool| {
        let growth = if !g.is_finite() {
            "a copy diverged or lost contact".to_string()
        } else if down && g >= sim_core::sim::small_signal::RINGS_DOWN_BELOW {
            "the gap fell to rounding level".to_string()
        } else {
            format!("the gap x{g:.3}")
        };
        format!("{growth} ({})", if down { "rings down" } else { "does NOT ring down" })
    };
    writeln!(
        out,
        "check by long runs ({} s two-copy probes at k_e = {} N/m, {:.4} m along the path): at 0.9x the bound {}; at 1.1x {}: {}",
        c.probe_s,
        c.stiffness_n_per_m,
        c.path_position_m,
        side(c.growth_below, c.rings_down_below),
        side(c.growth_above, c.rings_down_above),
        if c.confirms() {
            "the bound is the loop's own within 10 %"
        } else {
            "the bound is NOT the loop's own within 10 %"
        }
    )?;
    if let Some(own) = c.own {
        writeln!(
            out,
            "  the loop's own boundary by those runs: gamma < {own:.4}; the reported bound is {:.3}x it",
            c.bound / own
        )?;
    }
    Ok(())
}

/// The gamma bounds: continuous, small-signal (each case), bouncing.
fn write_gamma_bounds(s: &StabilitySummary, out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "force loop in contact (proposed law, per-sample integral, lambda = {} s): m = {}, b = {}, gamma = {}",
        s.dt_secs, s.m, s.b, s.gamma
    )?;
    writeln!(
        out,
        "continuous bound: gamma < lambda b / m = {:.4}",
        s.gamma_bound_continuous
    )?;
    match (&s.gamma_bound, &s.small_signal_error) {
        (Some(b), _) => writeln!(
            out,
            "small-signal bound (the whole loop standing in contact, {}, {} cases): gamma < {:.4} (set at k_e = {} N/m){}",
            if s.friction_direction_dependent {
                "by simulated two-copy probes: the drive friction differs by direction"
            } else {
                "linearised"
            },
            s.small_signal.len(),
            b.limit(),
            b.stiffness_n_per_m(),
            if b.allows(s.gamma) {
                "; gamma inside"
            } else {
                "; gamma OUTSIDE"
            }
        )?,
        (None, Some(e)) => writeln!(out, "small-signal bound: none ({e})")?,
        (None, None) => writeln!(out, "small-signal bound: none")?,
    }
    for c in &s.small_signal {
        writeln!(
            out,
            "  k_e = {} N/m, {:.4} m along the path: gamma < {}; spectral radius at gamma {:.6}",
            c.stiffness_n_per_m,
            c.path_position_m,
            c.gamma_max
                .map_or_else(|| "none (unstable)".into(), |g| format!("{g:.4}")),
            c.spectral_radius
        )?;
    }
    match s.bouncing {
        Some(b) => writeln!(
            out,
            "bouncing boundary (the scenario's approach, simulated over {} s): gamma < {}",
            b.window_s,
            b.gamma_max
                .map_or_else(|| "none (bounces for every gamma)".into(), |g| format!("{g:.4}"))
        )?,
        None => writeln!(out, "bouncing boundary: not found")?,
    }
    Ok(())
}

/// The force-axis model's polynomial, poles and discrete bound at each stiffness.
fn write_force_axis_model(s: &StabilitySummary, out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "force-axis model (one mass along the force axis; explanatory, it overestimates: docs/integral-gain.md) at the most critical of {} poses along the path: {:.4} m from the start",
        s.along_path.len(),
        s.path_position_m
    )?;
    for c in &s.per_stiffness {
        let p = c.continuous_polynomial;
        writeln!(out, "k_e = {} N/m:", c.stiffness_n_per_m)?;
        writeln!(
            out,
            "  characteristic polynomial  {} s^3 + {} s^2 + {} s + {}",
            p[0], p[1], p[2], p[3]
        )?;
        let poles: Vec<String> = c
            .continuous_poles
            .iter()
            .map(|z| format!("{:.3}{:+.3}i", z.re, z.im))
            .collect();
        writeln!(out, "  continuous poles (1/s)     {}", poles.join(", "))?;
        writeln!(
            out,
            "  force-axis model, discrete (implemented law with TDE) bound: gamma < {}; spectral radius at gamma: {:.6} ({})",
            c.gamma_bound_discrete
                .map_or_else(|| "none (unstable)".into(), |b| format!("{b:.4}")),
            c.spectral_radius,
            if c.spectral_radius < 1.0 { "stable" } else { "UNSTABLE" }
        )?;
    }
    Ok(())
}

/// TDE's alpha against its bounds (or the computed-torque inner loop).
fn write_alpha_bounds(s: &StabilitySummary, elastic_joints: bool, out: &mut impl Write) -> anyhow::Result<()> {
    match s.alpha {
        Some(a) => {
            let inside = if a < s.alpha_bound_at_start {
                "alpha inside"
            } else {
                "alpha OUTSIDE"
            };
            writeln!(
                out,
                "TDE: alpha = {a}; smallest 2 lambda_min(D_true) along the path = {:.4} kg m^2 ({inside}){}",
                s.alpha_bound_at_start,
                if elastic_joints {
                    "; elastic joints: D_true holds their drives' inertia, which TDE alone pushes above their resonance"
                } else {
                    ""
                }
            )?;
            writeln!(
                out,
                "     the whole loop linearised in contact (with any delay and filters): {}",
                s.alpha_range_small_signal.map_or_else(
                    || "no stable range around this alpha".into(),
                    |(lo, hi)| format!("stable for {lo:.4} < alpha < {hi:.4}")
                )
            )?;
            writeln!(
                out,
                "     along the force axis: effective inertia {:.4} kg, alpha seen in task space {:.4} kg",
                s.effective_inertia_kg,
                s.alpha_task_kg.unwrap_or(f64::NAN)
            )?;
            if let sim_core::stability::InnerModel::Tde { damping_n_s_per_m, .. } = s.inner_model {
                writeln!(
                    out,
                    "     joint friction linearised along the path, seen along the force axis: {damping_n_s_per_m:.1} N s/m"
                )?;
                writeln!(
                    out,
                    "     joint speeds of the path motion (rad/s): {:?}",
                    s.joint_path_speed_rad_per_s
                )?;
            }
        }
        None => writeln!(
            out,
            "inner loop: computed torque with the nominal model (no alpha bound)"
        )?,
    }
    Ok(())
}

/// The bounds at each pose along the path.
fn write_along_path(s: &StabilitySummary, out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "along the path (m: gamma bound, 2 lambda_min, friction damping N s/m):"
    )?;
    for p in &s.along_path {
        writeln!(
            out,
            "  {:.4}: {}, {:.4}, {:.1}",
            p.path_position_m,
            p.gamma_bound_discrete
                .map_or_else(|| "unstable".into(), |b| format!("{b:.4}")),
            p.alpha_bound,
            p.friction_damping_n_s_per_m
        )?;
    }
    Ok(())
}
