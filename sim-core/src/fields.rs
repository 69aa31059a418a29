//! The ONE table of the parameters a user tunes by name: each [`Tunable`] with its names (the
//! scenario's dotted TOML path first, then the aliases), its label, unit, slider range and
//! validity [`Rule`]. Everything that reads or checks such a value derives from it: the
//! scenario file's validation (`scenario/validate.rs`, `contact`'s stiffness and sensor checks),
//! `--set` and `sweep --grid` (`tuning::resolve`), the GUI's sliders (label, unit, range) and
//! the CLI's `--help` list of names ([`names_help`]). How a value is read from and written to a
//! run's `Params` is `tuning`'s (above the simulation); this module sits below everything that
//! checks a field.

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

/// What values a field takes: finite and positive, or finite and at least zero; `what` names
/// the quantity in messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// Finite and > 0.
    Positive(&'static str),
    /// Finite and >= 0.
    NonNegative(&'static str),
}

impl Rule {
    /// Whether `value` obeys the rule.
    pub fn holds(self, value: f64) -> bool {
        value.is_finite()
            && match self {
                Rule::Positive(_) => value > 0.0,
                Rule::NonNegative(_) => value >= 0.0,
            }
    }

    /// What is expected, as an error says it: "a positive force in N", "a damping >= 0".
    pub fn expected(self) -> String {
        match self {
            Rule::Positive(what) => format!("a positive {what}"),
            Rule::NonNegative(what) => format!("a {what} >= 0"),
        }
    }

    /// `Ok`, or the message for a value that breaks the rule ("-1 is not a damping >= 0").
    pub fn check(self, value: f64) -> Result<(), String> {
        if self.holds(value) {
            Ok(())
        } else {
            Err(format!("{value} is not {}", self.expected()))
        }
    }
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
    /// Its name: the scenario's dotted TOML path (for the stiffness, the short name that
    /// makes it constant).
    pub fn path(self) -> &'static str {
        self.names()[0]
    }

    /// Every name it answers to: [`Self::path`] first, then the aliases.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Tunable::Gain(axis, gain) => match (axis, gain) {
                (Axis::Force, Gain::M) => &["controller.gains.force.m"],
                (Axis::Force, Gain::B) => &["controller.gains.force.b"],
                (Axis::Force, Gain::K) => &["controller.gains.force.k"],
                (Axis::Lateral, Gain::M) => &["controller.gains.lateral.m"],
                (Axis::Lateral, Gain::B) => &["controller.gains.lateral.b"],
                (Axis::Lateral, Gain::K) => &["controller.gains.lateral.k"],
                (Axis::Path, Gain::M) => &["controller.gains.path.m"],
                (Axis::Path, Gain::B) => &["controller.gains.path.b"],
                (Axis::Path, Gain::K) => &["controller.gains.path.k"],
            },
            Tunable::Gamma => &["controller.law.gamma", "controller.gamma"],
            Tunable::Alpha => &["controller.inner_loop.alpha", "controller.alpha"],
            Tunable::ForceDesired => &["task.force_desired_n", "task.force_desired"],
            Tunable::Stiffness => &["environment.stiffness", "environment.contact.stiffness"],
            Tunable::SensorNoise => &["sensor.noise_std_n"],
            Tunable::PathSpeed => &["task.path.speed_m_per_s"],
            Tunable::ControlRate => &["controller.control_rate_hz"],
        }
    }

    /// The tunable called `name` (its path or an alias).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.names().contains(&name))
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

    /// The slider's range (a value outside it can still be valid, see [`Self::validate`];
    /// the stability bounds are separate).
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

    /// The validity rule of the field (the same for every name, the scenario file, `--set` and
    /// the sliders).
    pub fn rule(self) -> Rule {
        match self {
            Tunable::Gain(_, Gain::M) => Rule::Positive("target inertia"),
            Tunable::Gain(_, Gain::B) => Rule::NonNegative("damping"),
            Tunable::Gain(_, Gain::K) => Rule::NonNegative("stiffness"),
            Tunable::Gamma => Rule::NonNegative("per-sample integral gain"),
            Tunable::Alpha => Rule::Positive("inertia in kg m^2"),
            Tunable::ForceDesired => Rule::Positive("force in N"),
            Tunable::Stiffness => Rule::Positive("stiffness in N/m"),
            Tunable::SensorNoise => Rule::NonNegative("standard deviation"),
            Tunable::PathSpeed => Rule::NonNegative("speed in m/s"),
            Tunable::ControlRate => Rule::Positive("rate in Hz"),
        }
    }

    /// Checks a value with the field's [`Rule`] (the same words as a scenario file's error).
    pub fn validate(self, value: f64) -> Result<(), TuningError> {
        self.rule().check(value).map_err(|message| TuningError::Invalid {
            name: self.path(),
            message,
        })
    }
}

/// Why a value was not applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TuningError {
    /// The value is not valid for the parameter.
    #[error("{name}: {message}")]
    Invalid {
        /// The parameter's name.
        name: &'static str,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The parameter does not exist for this controller (gamma with the conventional law, alpha
    /// with computed torque).
    #[error("{name} does not apply to this controller ({why})")]
    NotApplicable {
        /// The parameter's name.
        name: &'static str,
        /// Why.
        why: &'static str,
    },
}

/// The names `--set`, `sweep --grid` and `tune --vary` take, for `--help`: each tunable's name,
/// aliases, unit and validity, one per line, then how any other scenario field is named.
pub fn names_help() -> String {
    let mut text = String::from("Parameter names (a run parameter is set on the built run):\n");
    for t in Tunable::ALL {
        let names = t.names().join(", ");
        text.push_str(&format!("  {names} [{}]: {}\n", t.unit(), t.rule().expected()));
    }
    text.push_str(
        "Any other scenario field by its dotted TOML path (an array element by index, a switch by 0 or 1, e.g. robot.initial_tip_m.2, plant.drive_friction) rebuilds the scenario with it.",
    );
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_belongs_to_one_tunable_and_every_rule_speaks_its_unit() {
        let mut seen = std::collections::BTreeSet::new();
        for t in Tunable::ALL {
            for name in t.names() {
                assert!(seen.insert(*name), "{name} twice");
                assert_eq!(Tunable::from_name(name), Some(t));
            }
            let (lo, hi) = t.range();
            assert!(t.rule().holds(hi) && lo <= hi, "{t:?}");
            assert!(!t.rule().holds(-1.0) && !t.rule().holds(f64::NAN), "{t:?}");
        }
        assert_eq!(
            Rule::Positive("force in N").check(0.0).unwrap_err(),
            "0 is not a positive force in N"
        );
        assert_eq!(
            Rule::NonNegative("damping").check(-1.0).unwrap_err(),
            "-1 is not a damping >= 0"
        );
        let help = names_help();
        assert!(
            help.contains("controller.law.gamma, controller.gamma [per sample]: a per-sample integral gain >= 0"),
            "{help}"
        );
        assert_eq!(help.lines().count(), Tunable::ALL.len() + 2);
    }
}
