//! Parameters a user tunes while a simulation runs (the GUI's sliders): each has a scenario
//! parameter path (the same names `forcelab sweep --grid` takes), a unit, a sensible range, its
//! current value, and a way to apply a new value at a control-step boundary. Most apply live;
//! the control rate changes the controller's sample time and the TDE's delay, so it needs a
//! restart from t = 0 (the caller rebuilds the scenario with the override).

use crate::contact::StiffnessSchedule;
use crate::control::{ForceLaw, InnerLoop};
use crate::sim::Simulation;

/// A task axis of the impedance gains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Axis {
    /// The force direction.
    Force,
    /// The lateral direction.
    Lateral,
    /// The path direction.
    Path,
}

/// Which impedance gain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Gain {
    /// Target inertia m.
    M,
    /// Target damping b.
    B,
    /// Target stiffness k.
    K,
}

/// A tunable parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Tunable {
    /// An impedance gain of one axis.
    Gain(Axis, Gain),
    /// The per-sample integral gain gamma (proposed law only).
    Gamma,
    /// The TDE's constant inertia estimate alpha (TDE inner loop only).
    Alpha,
    /// The desired contact force f_d, N.
    ForceDesired,
    /// The environment stiffness k_e, N/m (made constant in time and space).
    Stiffness,
    /// The force sensor's noise, N (standard deviation).
    SensorNoise,
    /// The reference's speed along the path, m/s.
    PathSpeed,
    /// The control rate, Hz (needs a restart).
    ControlRate,
}

/// How a new value took effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// From the next control step on.
    Live,
    /// Only by rebuilding the scenario with the override and starting again.
    NeedsRestart,
}

/// Why a value was not applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TuningError {
    /// The value is outside the parameter's range.
    #[error("{name} = {value}: expected {min}..{max} {unit}")]
    OutOfRange {
        /// The parameter path.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Lowest accepted.
        min: f64,
        /// Highest accepted.
        max: f64,
        /// Unit.
        unit: &'static str,
    },
    /// The parameter does not exist for this controller (gamma with the conventional law, alpha
    /// with computed torque).
    #[error("{name} does not apply to this controller ({why})")]
    NotApplicable {
        /// The parameter path.
        name: &'static str,
        /// Why.
        why: &'static str,
    },
}

impl Tunable {
    /// Every tunable, in the order the GUI lists them.
    pub const ALL: [Tunable; 16] = [
        Tunable::Gain(Axis::Force, Gain::M),
        Tunable::Gain(Axis::Force, Gain::B),
        Tunable::Gain(Axis::Force, Gain::K),
        Tunable::Gain(Axis::Lateral, Gain::M),
        Tunable::Gain(Axis::Lateral, Gain::B),
        Tunable::Gain(Axis::Lateral, Gain::K),
        Tunable::Gain(Axis::Path, Gain::M),
        Tunable::Gain(Axis::Path, Gain::B),
        Tunable::Gain(Axis::Path, Gain::K),
        Tunable::Gamma,
        Tunable::Alpha,
        Tunable::ForceDesired,
        Tunable::Stiffness,
        Tunable::SensorNoise,
        Tunable::PathSpeed,
        Tunable::ControlRate,
    ];

    /// The scenario parameter path (as `with_overrides` and `forcelab sweep --grid` take it).
    pub fn path(self) -> &'static str {
        match self {
            Tunable::Gain(axis, gain) => match (axis, gain) {
                (Axis::Force, Gain::M) => "controller.gains.force.m",
                (Axis::Force, Gain::B) => "controller.gains.force.b",
                (Axis::Force, Gain::K) => "controller.gains.force.k",
                (Axis::Lateral, Gain::M) => "controller.gains.lateral.m",
                (Axis::Lateral, Gain::B) => "controller.gains.lateral.b",
                (Axis::Lateral, Gain::K) => "controller.gains.lateral.k",
                (Axis::Path, Gain::M) => "controller.gains.path.m",
                (Axis::Path, Gain::B) => "controller.gains.path.b",
                (Axis::Path, Gain::K) => "controller.gains.path.k",
            },
            Tunable::Gamma => "controller.law.gamma",
            Tunable::Alpha => "controller.inner_loop.alpha",
            Tunable::ForceDesired => "task.force_desired_n",
            Tunable::Stiffness => "environment.stiffness",
            Tunable::SensorNoise => "sensor.noise_std_n",
            Tunable::PathSpeed => "task.path.speed_m_per_s",
            Tunable::ControlRate => "controller.control_rate_hz",
        }
    }

    /// A short label with the symbol the paper uses.
    pub fn label(self) -> &'static str {
        match self {
            Tunable::Gain(_, Gain::M) => "m",
            Tunable::Gain(_, Gain::B) => "b",
            Tunable::Gain(_, Gain::K) => "k",
            Tunable::Gamma => "gamma",
            Tunable::Alpha => "alpha",
            Tunable::ForceDesired => "f_d",
            Tunable::Stiffness => "k_e",
            Tunable::SensorNoise => "sensor noise",
            Tunable::PathSpeed => "path speed",
            Tunable::ControlRate => "control rate",
        }
    }

    /// The unit.
    pub fn unit(self) -> &'static str {
        match self {
            Tunable::Gain(_, Gain::M) => "kg",
            Tunable::Gain(_, Gain::B) => "N s/m",
            Tunable::Gain(_, Gain::K) => "N/m",
            Tunable::Gamma => "per sample",
            Tunable::Alpha => "kg m^2",
            Tunable::ForceDesired => "N",
            Tunable::Stiffness => "N/m",
            Tunable::SensorNoise => "N",
            Tunable::PathSpeed => "m/s",
            Tunable::ControlRate => "Hz",
        }
    }

    /// The accepted range (the slider's range; the stability bounds are separate).
    pub fn range(self) -> (f64, f64) {
        match self {
            Tunable::Gain(_, Gain::M) => (0.05, 20.0),
            Tunable::Gain(_, Gain::B) => (0.0, 2000.0),
            Tunable::Gain(_, Gain::K) => (0.0, 5000.0),
            Tunable::Gamma => (0.0, 2.0),
            Tunable::Alpha => (0.05, 20.0),
            Tunable::ForceDesired => (0.0, 100.0),
            Tunable::Stiffness => (1000.0, 500_000.0),
            Tunable::SensorNoise => (0.0, 5.0),
            Tunable::PathSpeed => (0.0, 0.2),
            Tunable::ControlRate => (100.0, 5000.0),
        }
    }

    /// Whether it exists for the simulation's controller (gamma needs the proposed law, alpha
    /// the TDE inner loop).
    pub fn applies_to(self, sim: &Simulation) -> bool {
        let c = sim.controller.config();
        match self {
            Tunable::Gamma => matches!(c.law, ForceLaw::Proposed { .. }),
            Tunable::Alpha => matches!(c.inner_loop, InnerLoop::Tde { .. }),
            _ => true,
        }
    }

    /// The value in effect now (None where it does not apply). For a stiffness that varies
    /// in time or along the surface: the value at the current time at the surface's origin.
    pub fn value(self, sim: &Simulation) -> Option<f64> {
        let c = sim.controller.config();
        let r = sim.controller.reference();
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
            Tunable::Alpha => match c.inner_loop {
                InnerLoop::Tde { alpha } => alpha,
                InnerLoop::ComputedTorque => return None,
            },
            Tunable::ForceDesired => r.force_desired_n,
            Tunable::Stiffness => sim.environment.params.stiffness.stiffness_at(sim.state.time_s, 0.0),
            Tunable::SensorNoise => sim.sensor_params().noise_std_n,
            Tunable::PathSpeed => r.path_speed_m_per_s,
            Tunable::ControlRate => c.control_rate_hz,
        })
    }

    /// Applies `value` (call between control steps).
    pub fn apply(self, sim: &mut Simulation, value: f64) -> Result<Applied, TuningError> {
        let (min, max) = self.range();
        if !(value.is_finite() && (min..=max).contains(&value)) {
            return Err(TuningError::OutOfRange {
                name: self.path(),
                value,
                min,
                max,
                unit: self.unit(),
            });
        }
        let mut config = sim.controller.config().clone();
        match self {
            Tunable::Gain(axis, gain) => {
                let g = match axis {
                    Axis::Force => &mut config.gains.force,
                    Axis::Lateral => &mut config.gains.lateral,
                    Axis::Path => &mut config.gains.path,
                };
                *match gain {
                    Gain::M => &mut g.m,
                    Gain::B => &mut g.b,
                    Gain::K => &mut g.k,
                } = value;
            }
            Tunable::Gamma => match &mut config.law {
                ForceLaw::Proposed { gamma } => *gamma = value,
                ForceLaw::Conventional => {
                    return Err(TuningError::NotApplicable {
                        name: self.path(),
                        why: "the conventional law has no integral",
                    });
                }
            },
            Tunable::Alpha => match &mut config.inner_loop {
                InnerLoop::Tde { alpha } => *alpha = value,
                InnerLoop::ComputedTorque => {
                    return Err(TuningError::NotApplicable {
                        name: self.path(),
                        why: "computed torque has no TDE",
                    });
                }
            },
            Tunable::ForceDesired => {
                sim.controller.reference_mut().force_desired_n = value;
                return Ok(Applied::Live);
            }
            Tunable::Stiffness => {
                sim.environment.params.stiffness = StiffnessSchedule::Constant {
                    stiffness_n_per_m: value,
                };
                return Ok(Applied::Live);
            }
            Tunable::SensorNoise => {
                sim.set_sensor_noise(value);
                return Ok(Applied::Live);
            }
            Tunable::PathSpeed => {
                // Re-anchor the path where the reference is now, so that it does not jump.
                let t = sim.state.time_s;
                let r = sim.controller.reference_mut();
                let (s_now, _, _) = r.path_at(t);
                let travelled = s_now - r.path_start_m;
                let start_time = r.path_start_time_s.max(t);
                r.path_length_m = (r.path_length_m - travelled).max(0.0);
                r.path_start_m = s_now;
                r.path_start_time_s = start_time;
                r.path_speed_m_per_s = value;
                return Ok(Applied::Live);
            }
            Tunable::ControlRate => return Ok(Applied::NeedsRestart),
        }
        sim.controller.set_config(config);
        Ok(Applied::Live)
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
            // The same path rebuilds the scenario with the new value...
            let loaded = with_overrides(&base.loaded, &[(t.path().to_string(), new)])
                .unwrap_or_else(|e| panic!("{}: {e}", t.path()));
            let rebuilt = Simulation::new(loaded).unwrap();
            assert!((t.value(&rebuilt).unwrap() - new).abs() < 1e-9, "{}", t.path());
            // ...and applying it live gives the same value.
            let mut live = sim(CRACK);
            let applied = t.apply(&mut live, new).unwrap();
            assert_eq!(applied == Applied::NeedsRestart, t == Tunable::ControlRate);
            if applied == Applied::Live {
                assert!((t.value(&live).unwrap() - new).abs() < 1e-9, "{}", t.path());
            }
        }
    }

    #[test]
    fn live_gain_change_equals_a_rebuilt_run_from_that_step() {
        // Changing b at t = 1 s live must give the same trace as a run that had the new b in
        // its controller from the same state: compare with a clone changed at the same step.
        let mut a = sim(CRACK);
        while a.state.time_s < 1.0 {
            a.step().unwrap();
        }
        let mut b = a.clone();
        Tunable::Gain(Axis::Force, Gain::B).apply(&mut a, 300.0).unwrap();
        let mut config = b.controller.config().clone();
        config.gains.force.b = 300.0;
        b.controller.set_config(config);
        for _ in 0..500 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_eq!(a.state.q, b.state.q);
        // And it changed the run compared with not tuning.
        let mut c = sim(CRACK);
        while c.state.time_s < a.state.time_s - 1e-9 {
            c.step().unwrap();
        }
        assert_ne!(a.state.q, c.state.q);
    }

    #[test]
    fn bad_values_and_inapplicable_parameters_are_errors() {
        let mut s = sim(CRACK);
        let e = Tunable::Gamma.apply(&mut s, -1.0).unwrap_err();
        assert!(e.to_string().contains("controller.law.gamma = -1"), "{e}");
        assert!(Tunable::Stiffness.apply(&mut s, f64::NAN).is_err());
        let conventional = include_str!("../../assets/scenarios/conventional-impedance-crack.toml");
        let mut c = sim(conventional);
        assert!(!Tunable::Gamma.applies_to(&c));
        assert_eq!(Tunable::Gamma.value(&c), None);
        let e = Tunable::Gamma.apply(&mut c, 0.3).unwrap_err();
        assert!(matches!(e, TuningError::NotApplicable { .. }), "{e}");
    }

    #[test]
    fn path_speed_change_does_not_jump_the_reference() {
        let mut s = sim(CRACK);
        while s.state.time_s < 2.0 {
            s.step().unwrap();
        }
        let t = s.state.time_s;
        let before = s.controller.reference().path_at(t).0;
        Tunable::PathSpeed.apply(&mut s, 0.01).unwrap();
        let after = s.controller.reference().path_at(t).0;
        assert!((before - after).abs() < 1e-12);
        let later = s.controller.reference().path_at(t + 1.0).0;
        assert!((later - after - 0.01).abs() < 1e-9);
    }
}
