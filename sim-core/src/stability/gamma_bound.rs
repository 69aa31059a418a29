//! [`GammaBound`]: the one rule for "the bound on gamma over a set of environment
//! stiffnesses". Every stiffness must be stable: a stiffness at which the force loop is
//! unstable even without the integral makes the whole set unstable for every gamma (it is
//! never skipped, and never read as a bound of 0 by accident); otherwise the bound is the
//! smallest one.

use serde::Serialize;

/// The bound on the per-sample gamma over a set of stiffnesses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GammaBound {
    /// Stable for `0 <= gamma < gamma_max` at every stiffness; `stiffness_n_per_m` sets it.
    Bounded {
        /// The smallest bound, per sample.
        gamma_max: f64,
        /// The stiffness that sets it, N/m.
        stiffness_n_per_m: f64,
    },
    /// At this stiffness the loop is unstable even with gamma = 0.
    UnstableWithoutIntegral {
        /// The stiffness, N/m.
        stiffness_n_per_m: f64,
    },
}

impl GammaBound {
    /// Combines per-stiffness bounds `(k_e, bound)` (None: unstable without the integral).
    /// None when there are no stiffnesses.
    pub fn over(cases: impl IntoIterator<Item = (f64, Option<f64>)>) -> Option<Self> {
        let mut out: Option<Self> = None;
        for (k, bound) in cases {
            let this = match bound {
                Some(gamma_max) => Self::Bounded {
                    gamma_max,
                    stiffness_n_per_m: k,
                },
                None => Self::UnstableWithoutIntegral { stiffness_n_per_m: k },
            };
            if out.is_none_or(|o| this.limit() < o.limit()) {
                out = Some(this);
            }
        }
        out
    }

    /// The largest stable gamma is below this: 0 when none is stable. Orders bounds (the
    /// tighter, the smaller).
    pub fn limit(&self) -> f64 {
        match *self {
            Self::Bounded { gamma_max, .. } => gamma_max,
            Self::UnstableWithoutIntegral { .. } => 0.0,
        }
    }

    /// The bound, where there is one.
    pub fn gamma_max(&self) -> Option<f64> {
        match *self {
            Self::Bounded { gamma_max, .. } => Some(gamma_max),
            Self::UnstableWithoutIntegral { .. } => None,
        }
    }

    /// Whether `gamma` is stable at every stiffness.
    pub fn allows(&self, gamma: f64) -> bool {
        match *self {
            Self::Bounded { gamma_max, .. } => gamma < gamma_max,
            Self::UnstableWithoutIntegral { .. } => false,
        }
    }

    /// The stiffness that decides, N/m.
    pub fn stiffness_n_per_m(&self) -> f64 {
        match *self {
            Self::Bounded { stiffness_n_per_m, .. } | Self::UnstableWithoutIntegral { stiffness_n_per_m } => {
                stiffness_n_per_m
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unstable_stiffness_is_never_skipped() {
        let b = GammaBound::over([(4e4, Some(0.8)), (8e4, None), (2e4, Some(0.9))]).unwrap();
        assert_eq!(b, GammaBound::UnstableWithoutIntegral { stiffness_n_per_m: 8e4 });
        assert!(!b.allows(0.0) && b.gamma_max().is_none() && b.limit() == 0.0);
        let b = GammaBound::over([(4e4, Some(0.8)), (8e4, Some(0.6))]).unwrap();
        assert_eq!(b.gamma_max(), Some(0.6));
        assert_eq!(b.stiffness_n_per_m(), 8e4);
        assert!(b.allows(0.59) && !b.allows(0.6));
        assert_eq!(GammaBound::over([]), None);
    }
}
