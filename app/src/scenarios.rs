//! The shipped scenarios, embedded so the binary runs anywhere: `builtin:NAME` names one.

use std::path::Path;

use sim_core::scenario::{self, LoadedScenario};
use sim_core::sim::Simulation;

/// (name, TOML text) of every shipped scenario.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-crack-integral",
        include_str!("../../assets/scenarios/paper-crack-integral.toml"),
    ),
    (
        "paper-crack-no-integral",
        include_str!("../../assets/scenarios/paper-crack-no-integral.toml"),
    ),
    (
        "paper-sinusoid",
        include_str!("../../assets/scenarios/paper-sinusoid.toml"),
    ),
    (
        "conventional-impedance-crack",
        include_str!("../../assets/scenarios/conventional-impedance-crack.toml"),
    ),
    (
        "puma-flat-surface",
        include_str!("../../assets/scenarios/puma-flat-surface.toml"),
    ),
    (
        "puma-curved-sheet",
        include_str!("../../assets/scenarios/puma-curved-sheet.toml"),
    ),
    (
        "puma-curved-sheet-limit-cycle",
        include_str!("../../assets/scenarios/puma-curved-sheet-limit-cycle.toml"),
    ),
    (
        "sweep-flat-wall",
        include_str!("../../assets/scenarios/sweep-flat-wall.toml"),
    ),
    (
        "ur5e-crack-integral",
        include_str!("../../assets/scenarios/ur5e-crack-integral.toml"),
    ),
    (
        "ur5e-crack-no-integral",
        include_str!("../../assets/scenarios/ur5e-crack-no-integral.toml"),
    ),
    (
        "ur5e-sinusoid",
        include_str!("../../assets/scenarios/ur5e-sinusoid.toml"),
    ),
    (
        "panda-crack-integral",
        include_str!("../../assets/scenarios/panda-crack-integral.toml"),
    ),
    (
        "panda-crack-no-integral",
        include_str!("../../assets/scenarios/panda-crack-no-integral.toml"),
    ),
    (
        "panda-sinusoid",
        include_str!("../../assets/scenarios/panda-sinusoid.toml"),
    ),
    (
        "puma-polish-door-panel",
        include_str!("../../assets/scenarios/puma-polish-door-panel.toml"),
    ),
    (
        "puma-polish-turbine-blade",
        include_str!("../../assets/scenarios/puma-polish-turbine-blade.toml"),
    ),
    (
        "puma-grind-weld-plate",
        include_str!("../../assets/scenarios/puma-grind-weld-plate.toml"),
    ),
    (
        "panda-polish-door-panel",
        include_str!("../../assets/scenarios/panda-polish-door-panel.toml"),
    ),
    (
        "panda-polish-turbine-blade",
        include_str!("../../assets/scenarios/panda-polish-turbine-blade.toml"),
    ),
    (
        "panda-grind-weld-plate",
        include_str!("../../assets/scenarios/panda-grind-weld-plate.toml"),
    ),
];

/// Loads a scenario file, or a shipped one by `builtin:NAME`.
pub fn load(path: &Path) -> anyhow::Result<LoadedScenario> {
    let text = path.to_string_lossy();
    if let Some(name) = text.strip_prefix("builtin:") {
        let Some((_, toml)) = BUILTIN.iter().find(|(n, _)| *n == name) else {
            anyhow::bail!(
                "no built-in scenario '{name}'; the shipped ones are: {}",
                BUILTIN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            );
        };
        return Ok(scenario::load_str(toml, &format!("builtin:{name}"), Path::new("."))?);
    }
    Ok(scenario::load_file(path)?)
}

/// Loads and builds a scenario (file path, or `builtin:NAME` for a shipped one) with
/// parameters set by name (`--set`).
pub fn build(path: &Path, set: &[(String, f64)]) -> anyhow::Result<Simulation> {
    let loaded = load(path)?;
    Ok(Simulation::with_overrides(&loaded, set)?)
}
