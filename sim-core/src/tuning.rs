//! Setting the parameters a user tunes on a run, and the ONE route from parameters given by
//! name to a run ([`build_run`]). The table of the names, units, ranges and validity rules is
//! [`crate::fields`] (re-exported here); this module reads and writes each [`Tunable`] on a
//! run's [`Params`] (no scenario is re-serialised). The control rate is the one tunable that is
//! part of the model ([`Applied::NeedsRestart`]): a caller rebuilds the model with it. Any other
//! scenario field can still be overridden before a run is built
//! ([`crate::scenario::with_overrides`]); [`resolve`] says which way a name goes.

pub use crate::fields::{Axis, Gain, Rule, Tunable, TuningError, names_help};

use crate::contact::StiffnessSchedule;
use crate::control::{ForceLaw, InnerLoop};
use std::sync::Arc;

use crate::scenario::{LoadedScenario, ScenarioError};
use crate::sim::{Params, SimModel, Simulation};

/// How a new value took effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// From the next control step on.
    Live,
    /// Only by rebuilding the scenario with the override and starting again.
    NeedsRestart,
}

/// How a parameter name given by a user is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resolved {
    /// A [`Params`] field, set on a built run.
    Param(Tunable),
    /// A field of the model (the control rate, or any other scenario path): the scenario is
    /// rebuilt with it.
    Model,
}

/// Which way `name` goes: a tunable's name or alias is a [`Params`] field (except the control
/// rate, part of the model); anything else is a scenario path for the model.
pub fn resolve(name: &str) -> Resolved {
    match Tunable::from_name(name) {
        Some(t) if t != Tunable::ControlRate => Resolved::Param(t),
        _ => Resolved::Model,
    }
}

/// Parameters given by name, as `--set` and `--grid` give them.
pub type NamedValues = Vec<(String, f64)>;

/// Splits parameters given by name into run parameters (names [`resolve`] sends to
/// [`Params`]) and model fields, each in the order given.
pub fn split_overrides(overrides: &[(String, f64)]) -> (NamedValues, NamedValues) {
    overrides
        .iter()
        .cloned()
        .partition(|(name, _)| matches!(resolve(name), Resolved::Param(_)))
}

impl Tunable {
    /// Whether it exists for these parameters' controller (gamma needs the proposed law, alpha
    /// the TDE inner loop).
    pub fn applies_to(self, params: &Params) -> bool {
        match self {
            Tunable::Gamma => matches!(params.control.law, ForceLaw::Proposed { .. }),
            Tunable::Alpha => matches!(params.control.inner_loop, InnerLoop::Tde { .. }),
            _ => true,
        }
    }

    /// The value in `params` (None where it does not apply, and for the control rate, which
    /// is the model's). For a stiffness that varies in time or along the surface: the value at
    /// `time_s` at the surface's origin.
    pub fn get(self, params: &Params, time_s: f64) -> Option<f64> {
        let c = &params.control;
        Some(match self {
            Tunable::Gain(axis, gain) => {
                let g = match axis {
                    Axis::Force => &c.gains.force,
                    Axis::Lateral => &c.gains.lateral,
                    Axis::Path => &c.gains.path,
                };
                match gain {
                    Gain::M => g.m,
                    Gain::B => g.b,
                    Gain::K => g.k,
                }
            }
            Tunable::Gamma => match c.law {
                ForceLaw::Proposed { gamma } => gamma,
                ForceLaw::Conventional => return None,
            },
            Tunable::Alpha => c.alpha()?,
            Tunable::ForceDesired => c.force_desired_n,
            Tunable::Stiffness => params.stiffness.stiffness_at(time_s, 0.0),
            Tunable::SensorNoise => params.sensor_noise_std_n,
            Tunable::PathSpeed => c.path_speed_m_per_s,
            Tunable::ControlRate => return None,
        })
    }

    /// The value in effect in a run (the control rate: the model's).
    pub fn value(self, sim: &Simulation) -> Option<f64> {
        match self {
            Tunable::ControlRate => Some(sim.model.control_rate_hz()),
            _ => self.get(&sim.params, sim.time_s()),
        }
    }

    /// Writes `value` into `params` (between control steps). The control rate is not a
    /// parameter: it is validated and answered with [`Applied::NeedsRestart`].
    pub fn set(self, params: &mut Params, value: f64) -> Result<Applied, TuningError> {
        self.validate(value)?;
        let c = &mut params.control;
        match self {
            Tunable::Gain(axis, gain) => {
                let g = match axis {
                    Axis::Force => &mut c.gains.force,
                    Axis::Lateral => &mut c.gains.lateral,
                    Axis::Path => &mut c.gains.path,
                };
                *match gain {
                    Gain::M => &mut g.m,
                    Gain::B => &mut g.b,
                    Gain::K => &mut g.k,
                } = value;
            }
            Tunable::Gamma => match &mut c.law {
                ForceLaw::Proposed { gamma } => *gamma = value,
                ForceLaw::Conventional => {
                    return Err(TuningError::NotApplicable {
                        name: self.path(),
                        why: "the conventional law has no integral",
                    });
                }
            },
            Tunable::Alpha => match &mut c.inner_loop {
                InnerLoop::Tde { alpha } => *alpha = value,
                InnerLoop::ComputedTorque | InnerLoop::NominalTde => {
                    return Err(TuningError::NotApplicable {
                        name: self.path(),
                        why: "only TDE with Dbar = alpha I has an alpha",
                    });
                }
            },
            Tunable::ForceDesired => c.force_desired_n = value,
            Tunable::Stiffness => {
                params.stiffness = StiffnessSchedule::Constant {
                    stiffness_n_per_m: value,
                };
            }
            Tunable::SensorNoise => params.sensor_noise_std_n = value,
            Tunable::PathSpeed => c.path_speed_m_per_s = value,
            Tunable::ControlRate => return Ok(Applied::NeedsRestart),
        }
        Ok(Applied::Live)
    }
}

/// The ONE route from a scenario and parameters given by name (`forcelab run --set`,
/// `sweep --grid`, `gui --set`, the tuner's candidates, the analyses' stiffness cases) to a run:
/// each tunable's name or alias sets its [`Params`] field; any other name (the control rate, a
/// scenario path) rebuilds the model with the changed scenario first. Errors name the
/// scenario's file and the parameter.
pub fn build_run(
    loaded: &LoadedScenario,
    overrides: &[(String, f64)],
) -> Result<(Arc<SimModel>, Params), ScenarioError> {
    let (model, live) = build_model(loaded, overrides)?;
    let mut params = model.scenario_params();
    apply_overrides(&mut params, &live, &loaded.source_name)?;
    Ok((model, params))
}

/// The model half of [`build_run`]: the model with the model fields among `overrides` (the
/// control rate, a payload, any scenario path) written into the scenario, and the run
/// parameters left for each run to set (a caller that shares one model among many runs: the
/// tuner's samples, a sweep's plan).
pub fn build_model(
    loaded: &LoadedScenario,
    overrides: &[(String, f64)],
) -> Result<(Arc<SimModel>, NamedValues), ScenarioError> {
    let (live, model_level) = split_overrides(overrides);
    let model = if model_level.is_empty() {
        SimModel::new(loaded.clone())?
    } else {
        SimModel::new(crate::scenario::with_overrides(loaded, &model_level)?)?
    };
    Ok((Arc::new(model), live))
}

/// A run at t = 0 from [`build_run`].
pub fn run_with_overrides(loaded: &LoadedScenario, overrides: &[(String, f64)]) -> Result<Simulation, ScenarioError> {
    let (model, params) = build_run(loaded, overrides)?;
    Ok(Simulation::with_params(model, params))
}

/// Sets each named parameter in `params` (names that [`resolve`] sends to the model are an
/// error here: they need a rebuilt model); errors name `file` and the parameter.
pub fn apply_overrides(params: &mut Params, overrides: &[(String, f64)], file: &str) -> Result<(), ScenarioError> {
    for (name, value) in overrides {
        let invalid = |message: String| ScenarioError::Parameter {
            file: file.to_string(),
            field: name.clone(),
            message,
        };
        let Resolved::Param(tunable) = resolve(name) else {
            return Err(invalid(
                "is part of the model, not a run parameter: rebuild the scenario with it".into(),
            ));
        };
        tunable.set(params, *value).map_err(|e| match e {
            TuningError::Invalid { message, .. } => invalid(message),
            other => invalid(other.to_string()),
        })?;
    }
    Ok(())
}

impl Tunable {
    /// Sets a parameter between steps. A new path speed re-anchors the path where the
    /// reference is now, so that it does not jump; the control rate is part of the model, so
    /// it returns [`Applied::NeedsRestart`] and changes nothing here.
    pub fn set_on(self, sim: &mut Simulation, value: f64) -> Result<Applied, TuningError> {
        let old_speed = sim.params.control.path_speed_m_per_s;
        let applied = self.set(&mut sim.params, value)?;
        if self == Tunable::PathSpeed {
            sim.data
                .controller
                .path
                .reanchor(old_speed, sim.data.state.time_s, sim.model.controller.stops());
        }
        Ok(applied)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{load_str, with_overrides};

    fn sim(text: &str) -> Simulation {
        Simulation::new(load_str(text, "t.toml", std::path::Path::new(".")).unwrap()).unwrap()
    }

    const CRACK: &str = include_str!("../../assets/scenarios/paper-crack-integral.toml");

    /// Each tunable's path is a scenario field: a model rebuilt from the edited TOML text (the
    /// route that existed before Params) has the value that setting the field gives.
    #[test]
    fn every_path_is_a_scenario_parameter_and_values_round_trip() {
        let base = sim(CRACK);
        for t in Tunable::ALL {
            let v = t.value(&base).unwrap();
            let (lo, hi) = t.range();
            // The control rate must divide the physics rate (10 kHz here).
            let new = if t == Tunable::ControlRate {
                2000.0
            } else {
                (0.5 * (v + hi)).clamp(lo, hi)
            };
            let toml_path = match t {
                Tunable::Stiffness => "environment.contact.stiffness.stiffness_n_per_m".to_string(),
                _ => t
                    .names()
                    .iter()
                    .find(|n| crate::scenario::locate(CRACK, n).is_some())
                    .unwrap_or(&t.path())
                    .to_string(),
            };
            let mut text_loaded = base.loaded().clone();
            if t == Tunable::Stiffness {
                // The crack's stiffness is a schedule; the tunable makes it constant.
                text_loaded.text = text_loaded.text.replace(
                    "kind = \"piecewise_time\"\nsegments = [[0.0, 40000.0], [3.0, 80000.0]]",
                    "kind = \"constant\"\nstiffness_n_per_m = 1.0\n#",
                );
                assert_ne!(text_loaded.text, base.loaded().text);
            }
            let loaded = with_overrides(&text_loaded, &[(toml_path.clone(), new)])
                .unwrap_or_else(|e| panic!("{toml_path}: {e}"));
            let rebuilt = Simulation::new(loaded).unwrap();
            assert!((t.value(&rebuilt).unwrap() - new).abs() < 1e-9, "{}", t.path());
            // Setting the field gives the same value, live.
            let mut live = sim(CRACK);
            let applied = t.set_on(&mut live, new).unwrap();
            assert_eq!(applied == Applied::NeedsRestart, t == Tunable::ControlRate);
            if applied == Applied::Live {
                assert!((t.value(&live).unwrap() - new).abs() < 1e-9, "{}", t.path());
                assert_eq!(live.params, rebuilt.params, "{}", t.path());
            }
        }
    }

    #[test]
    fn every_name_and_alias_resolves_to_one_tunable() {
        let mut seen = std::collections::BTreeSet::new();
        for t in Tunable::ALL {
            for name in t.names() {
                assert!(seen.insert(*name), "{name} named twice");
                assert_eq!(Tunable::from_name(name), Some(t));
            }
        }
        assert_eq!(resolve("controller.gamma"), Resolved::Param(Tunable::Gamma));
        assert_eq!(
            resolve("environment.contact.stiffness"),
            Resolved::Param(Tunable::Stiffness)
        );
        assert_eq!(resolve("controller.control_rate_hz"), Resolved::Model);
        assert_eq!(resolve("plant.payload.mass_kg"), Resolved::Model);
    }

    /// Setting a parameter by name on a built run gives a bit-identical trace to a run
    /// built from the scenario text with that value (the model-rebuild route).
    #[test]
    fn overrides_on_params_equal_a_rebuilt_scenario_bit_for_bit() {
        let base = sim(CRACK);
        let names = [
            ("controller.gamma", 0.2),
            ("controller.gains.force.b", 300.0),
            ("task.force_desired", 25.0),
        ];
        let overrides: Vec<(String, f64)> = names.iter().map(|(n, v)| ((*n).to_string(), *v)).collect();
        let mut fast = crate::tuning::run_with_overrides(base.loaded(), &overrides).unwrap();
        let toml: Vec<(String, f64)> = [
            ("controller.law.gamma", 0.2),
            ("controller.gains.force.b", 300.0),
            ("task.force_desired_n", 25.0),
        ]
        .iter()
        .map(|(n, v)| ((*n).to_string(), *v))
        .collect();
        let mut slow = Simulation::new(with_overrides(base.loaded(), &toml).unwrap()).unwrap();
        for _ in 0..1500 {
            fast.step().unwrap();
            slow.step().unwrap();
        }
        assert_eq!(fast.data.trace, slow.data.trace);
        // A model-level name goes through a rebuilt model.
        let rate =
            crate::tuning::run_with_overrides(base.loaded(), &[("controller.control_rate_hz".into(), 2000.0)]).unwrap();
        assert_eq!(rate.model.controller.dt_secs, 1.0 / 2000.0);
        let e = crate::tuning::run_with_overrides(base.loaded(), &[("controller.gamma".into(), -0.5)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.toml: parameter controller.gamma: -0.5 is not a per-sample integral gain >= 0"
        );
    }

    #[test]
    fn live_gain_change_equals_a_run_that_had_the_gain_from_that_step() {
        // Changing b at t = 1 s by name must give the same trace as a clone whose params were
        // edited directly at the same step.
        let mut a = sim(CRACK);
        while a.time_s() < 1.0 {
            a.step().unwrap();
        }
        let mut b = a.clone();
        assert!(std::sync::Arc::ptr_eq(&a.model, &b.model), "a clone shares the model");
        Tunable::Gain(Axis::Force, Gain::B).set_on(&mut a, 300.0).unwrap();
        b.params.control.gains.force.b = 300.0;
        for _ in 0..500 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_eq!(a.data.state.q, b.data.state.q);
        // And it changed the run compared with not tuning.
        let mut c = sim(CRACK);
        while c.time_s() < a.time_s() - 1e-9 {
            c.step().unwrap();
        }
        assert_ne!(a.data.state.q, c.data.state.q);
    }

    #[test]
    fn bad_values_and_inapplicable_parameters_are_errors() {
        let mut s = sim(CRACK);
        let e = Tunable::Gamma.set_on(&mut s, -1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "controller.law.gamma: -1 is not a per-sample integral gain >= 0"
        );
        assert!(Tunable::Stiffness.set_on(&mut s, f64::NAN).is_err());
        assert!(Tunable::Gain(Axis::Force, Gain::M).set_on(&mut s, 0.0).is_err());
        let conventional = include_str!("../../assets/scenarios/conventional-impedance-crack.toml");
        let mut c = sim(conventional);
        assert!(!Tunable::Gamma.applies_to(&c.params));
        assert_eq!(Tunable::Gamma.value(&c), None);
        let e = Tunable::Gamma.set_on(&mut c, 0.3).unwrap_err();
        assert!(matches!(e, TuningError::NotApplicable { .. }), "{e}");
    }

    #[test]
    fn path_speed_change_does_not_jump_the_reference() {
        let mut s = sim(CRACK);
        while s.time_s() < 2.0 {
            s.step().unwrap();
        }
        let t = s.time_s();
        let speed = |s: &Simulation| s.params.control.path_speed_m_per_s;
        let before = s.data.controller.path.at(speed(&s), t).0;
        Tunable::PathSpeed.set_on(&mut s, 0.01).unwrap();
        let after = s.data.controller.path.at(speed(&s), t).0;
        assert!((before - after).abs() < 1e-12);
        let later = s.data.controller.path.at(speed(&s), t + 1.0).0;
        assert!((later - after - 0.01).abs() < 1e-9);
    }
}
