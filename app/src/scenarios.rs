//! The shipped scenarios, embedded so the binary runs anywhere: `builtin:NAME` names one.

use std::path::Path;

use sim_core::scenario::{self, LoadedScenario};
use sim_core::sim::Simulation;

/// (name, TOML text) of every shipped scenario.
pub use sim_core::scenario::builtin::BUILTIN;

/// Loads a scenario file, or a shipped one by `builtin:NAME`.
pub fn load(path: &Path) -> anyhow::Result<LoadedScenario> {
    let text = path.to_string_lossy();
    if text.starts_with("builtin:") {
        return Ok(scenario::builtin::load_source(&text)?);
    }
    // A path that is not UTF-8 is read as it is.
    Ok(scenario::load_file(path)?)
}

/// Loads and builds a scenario (file path, or `builtin:NAME` for a shipped one) with
/// parameters set by name (`--set`); refuses one larger than [`MAX_PHYSICS_STEPS`] unless
/// `--allow-large` was given.
pub fn build(path: &Path, set: &[(String, f64)]) -> anyhow::Result<Simulation> {
    let loaded = load(path)?;
    let sim = sim_core::tuning::run_with_overrides(&loaded, set)?;
    check_size(&sim)?;
    // What the URDF loader changed or left out (a repaired inertia, an ignored mimic).
    for w in &sim.model.plant.model.load_warnings {
        eprintln!("warning: {w}");
    }
    Ok(sim)
}

/// The most physics steps a run may take without `--allow-large` (about a minute of wall time
/// on one core of this project's machines: 0.5-1.7 us a step).
pub const MAX_PHYSICS_STEPS: u64 = 50_000_000;

static ALLOW_LARGE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// `--allow-large`: lifts [`MAX_PHYSICS_STEPS`] (and the sweep's and tuner's point limits).
pub fn set_allow_large(allow: bool) {
    ALLOW_LARGE.store(allow, std::sync::atomic::Ordering::SeqCst);
}

/// Whether `--allow-large` was given.
pub fn allow_large() -> bool {
    ALLOW_LARGE.load(std::sync::atomic::Ordering::SeqCst)
}

/// Refuses a run over [`MAX_PHYSICS_STEPS`] with the estimate and the way to allow it.
pub fn check_size(sim: &Simulation) -> anyhow::Result<()> {
    let m = &sim.model;
    let steps = m.control_steps_total * u64::from(m.substeps);
    if steps > MAX_PHYSICS_STEPS && !allow_large() {
        let s = &m.loaded.scenario;
        anyhow::bail!(
            "{}: {steps:.3e} physics steps ({} s at {} Hz) is more than the {MAX_PHYSICS_STEPS:.0e} a run takes without --allow-large (about {:.0} s of wall time at 1 us a step); lower simulation.physics_rate_hz or duration_s, or pass --allow-large",
            m.loaded.source_name,
            s.duration_s,
            s.simulation.physics_rate_hz,
            steps as f64 * 1e-6
        );
    }
    Ok(())
}
