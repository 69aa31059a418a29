//! The shipped scenarios (`assets/scenarios/`), embedded so that every front end (the binary,
//! the Python package) runs them anywhere: `builtin:NAME` names one.

use std::path::Path;

use super::{LoadedScenario, ScenarioError, load_file, load_str};

/// (name, TOML text) of every shipped scenario.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-crack-integral",
        include_str!("../../../assets/scenarios/paper-crack-integral.toml"),
    ),
    (
        "paper-crack-no-integral",
        include_str!("../../../assets/scenarios/paper-crack-no-integral.toml"),
    ),
    (
        "paper-sinusoid",
        include_str!("../../../assets/scenarios/paper-sinusoid.toml"),
    ),
    (
        "conventional-impedance-crack",
        include_str!("../../../assets/scenarios/conventional-impedance-crack.toml"),
    ),
    (
        "puma-flat-surface",
        include_str!("../../../assets/scenarios/puma-flat-surface.toml"),
    ),
    (
        "puma-curved-sheet",
        include_str!("../../../assets/scenarios/puma-curved-sheet.toml"),
    ),
    (
        "puma-curved-sheet-limit-cycle",
        include_str!("../../../assets/scenarios/puma-curved-sheet-limit-cycle.toml"),
    ),
    (
        "sweep-flat-wall",
        include_str!("../../../assets/scenarios/sweep-flat-wall.toml"),
    ),
    (
        "ur5e-crack-integral",
        include_str!("../../../assets/scenarios/ur5e-crack-integral.toml"),
    ),
    (
        "ur5e-crack-no-integral",
        include_str!("../../../assets/scenarios/ur5e-crack-no-integral.toml"),
    ),
    (
        "ur5e-sinusoid",
        include_str!("../../../assets/scenarios/ur5e-sinusoid.toml"),
    ),
    (
        "panda-crack-integral",
        include_str!("../../../assets/scenarios/panda-crack-integral.toml"),
    ),
    (
        "panda-crack-no-integral",
        include_str!("../../../assets/scenarios/panda-crack-no-integral.toml"),
    ),
    (
        "panda-sinusoid",
        include_str!("../../../assets/scenarios/panda-sinusoid.toml"),
    ),
    (
        "puma-polish-door-panel",
        include_str!("../../../assets/scenarios/puma-polish-door-panel.toml"),
    ),
    (
        "puma-polish-turbine-blade",
        include_str!("../../../assets/scenarios/puma-polish-turbine-blade.toml"),
    ),
    (
        "puma-grind-weld-plate",
        include_str!("../../../assets/scenarios/puma-grind-weld-plate.toml"),
    ),
    (
        "panda-polish-door-panel",
        include_str!("../../../assets/scenarios/panda-polish-door-panel.toml"),
    ),
    (
        "panda-polish-turbine-blade",
        include_str!("../../../assets/scenarios/panda-polish-turbine-blade.toml"),
    ),
    (
        "panda-grind-weld-plate",
        include_str!("../../../assets/scenarios/panda-grind-weld-plate.toml"),
    ),
];

/// Loads a scenario file, or a shipped one by `builtin:NAME`.
pub fn load_source(source: &str) -> Result<LoadedScenario, ScenarioError> {
    if let Some(name) = source.strip_prefix("builtin:") {
        let Some((_, toml)) = BUILTIN.iter().find(|(n, _)| *n == name) else {
            return Err(ScenarioError::Parse {
                file: source.to_string(),
                message: format!(
                    "no built-in scenario '{name}'; the shipped ones are: {}",
                    BUILTIN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                ),
            });
        };
        return load_str(toml, source, Path::new("."));
    }
    load_file(Path::new(source))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file of assets/scenarios is shipped, and loads.
    #[test]
    fn every_scenario_file_is_built_in_and_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenarios");
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok()?.path().file_stem()?.to_str().map(String::from))
            .collect();
        files.sort();
        let mut names: Vec<String> = BUILTIN.iter().map(|(n, _)| (*n).to_string()).collect();
        names.sort();
        assert_eq!(files, names);
        for name in names {
            load_source(&format!("builtin:{name}")).unwrap();
        }
        let err = load_source("builtin:nope").unwrap_err().to_string();
        assert!(
            err.contains("no built-in scenario 'nope'") && err.contains("paper-crack-integral"),
            "{err}"
        );
    }
}
