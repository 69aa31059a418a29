//! A cache of the analysis's costly, gamma-independent parts for one model: the loop settled
//! in contact at each stiffness and stop along the path with the bound found there, and the
//! bouncing boundary. Where the bound is probed by simulation (the PUMA's drives) those take
//! seconds, and a user dragging the gamma slider, or the environment's stiffness (the map's
//! stiffnesses are constant ones), asks again for the same ones: only the spectral radius at
//! the new gamma is recomputed, one linearisation a case.
//!
//! The key is everything the cached result depends on: the parameters (their `Debug` text,
//! every field, each `f64` written to round trip) with the stiffness made the case's constant
//! one and gamma made the one the loop settles with (`min(gamma, SETTLE_GAMMA)`): the bound's
//! search sets gamma itself, so the settled state and the bound do not depend on it otherwise.
//! The model is not in the key: a cache serves one model (the GUI keeps one beside it).

use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::SETTLE_GAMMA;
use crate::control::ForceLaw;
use crate::sim::{Params, SimData};

/// The most keys kept; past it the cache starts again (each entry holds a few settled states).
pub const MAX_ENTRIES: usize = 512;

/// One stiffness's settled stops: (m along the path, the standing parameters, the settled
/// loop, the bound on gamma found there).
pub type SettledCases = Vec<(f64, Params, SimData, Option<f64>)>;

/// The cache (shared between threads; see the module docs for what it keys on).
#[derive(Default)]
pub struct BoundCache {
    cases: Mutex<HashMap<String, SettledCases>>,
    bouncing: Mutex<HashMap<String, Option<f64>>>,
    hits: AtomicUsize,
}

/// The key of the cases at constant stiffness `k_e` and `stops` stops.
pub fn cases_key(params: &Params, k_e: f64, stops: usize) -> String {
    let mut p = params.with_constant_stiffness(k_e);
    p.control.law = ForceLaw::Proposed {
        gamma: params.control.gamma().min(SETTLE_GAMMA),
    };
    format!("{stops}|{p:?}")
}

/// The key of the bouncing boundary (its bisection sets gamma: none is kept) over `window_s`.
pub fn bouncing_key(params: &Params, window_s: f64) -> String {
    let mut p = params.clone();
    p.control.law = ForceLaw::Proposed { gamma: 0.0 };
    format!("{window_s:?}|{p:?}")
}

impl BoundCache {
    /// How many lookups found their entry.
    pub fn hits(&self) -> usize {
        self.hits.load(Ordering::Relaxed)
    }

    /// The cached cases under `key`, if any.
    pub fn cases(&self, key: &str) -> Option<SettledCases> {
        let found = lock(&self.cases).get(key).cloned();
        if found.is_some() {
            self.hits.fetch_add(1, Ordering::Relaxed);
        }
        found
    }

    /// Keeps `cases` under `key`.
    pub fn keep_cases(&self, key: String, cases: SettledCases) {
        let mut map = lock(&self.cases);
        if map.len() >= MAX_ENTRIES {
            map.clear();
        }
        map.insert(key, cases);
    }

    /// The bouncing boundary under `key`, or `compute`'s (kept when it succeeds).
    pub fn bouncing<E>(&self, key: String, compute: impl FnOnce() -> Result<Option<f64>, E>) -> Result<Option<f64>, E> {
        if let Some(found) = lock(&self.bouncing).get(&key).copied() {
            self.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(found);
        }
        let value = compute()?;
        let mut map = lock(&self.bouncing);
        if map.len() >= MAX_ENTRIES {
            map.clear();
        }
        map.insert(key, value);
        Ok(value)
    }
}

/// The map behind a mutex, also after a thread panicked while holding it (a cache entry is
/// written whole by one `insert`, so what a panicking holder left is still consistent).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[cfg(test)]
mod tests {
    use super::super::{PATH_STOPS, loop_cases, loop_cases_cached};
    use super::*;
    use crate::scenario::load_str;

    fn sweep() -> crate::sim::Simulation {
        let text = include_str!("../../../../assets/scenarios/sweep-flat-wall.toml");
        let base = load_str(text, "sweep.toml", std::path::Path::new(".")).unwrap();
        crate::tuning::run_with_overrides(&base, &[]).unwrap()
    }

    fn with_gamma(p: &Params, gamma: f64) -> Params {
        let mut q = p.clone();
        q.control.law = ForceLaw::Proposed { gamma };
        q
    }

    /// A gamma that changes alone is served from the cache, and what it serves is what the
    /// uncached analysis computes at that gamma (bounds and spectral radii, bit for bit); a
    /// changed gain, or a gamma under the settling one (the loop settles with it), is not.
    #[test]
    fn a_cached_analysis_is_the_uncached_one() {
        let sim = sweep();
        let (m, p) = (&sim.model, &sim.params);
        let k = [40_000.0, 80_000.0];
        let cache = BoundCache::default();
        let first = loop_cases_cached(m, &with_gamma(p, 0.2), &k, PATH_STOPS, Some(&cache)).unwrap();
        assert_eq!(cache.hits(), 0);
        assert_eq!(first, loop_cases(m, &with_gamma(p, 0.2), &k, PATH_STOPS).unwrap());
        let at_03 = with_gamma(p, 0.3);
        let again = loop_cases_cached(m, &at_03, &k, PATH_STOPS, Some(&cache)).unwrap();
        assert_eq!(cache.hits(), 2, "one hit a stiffness");
        assert_eq!(again, loop_cases(m, &at_03, &k, PATH_STOPS).unwrap());
        assert_ne!(again[0].spectral_radius, first[0].spectral_radius);
        assert_eq!(again[0].gamma_max, first[0].gamma_max);

        let mut gains = at_03.clone();
        gains.control.gains.force.b *= 1.5;
        let other = loop_cases_cached(m, &gains, &k[..1], PATH_STOPS, Some(&cache)).unwrap();
        assert_eq!(cache.hits(), 2, "a changed gain is a new key");
        assert_ne!(other[0].gamma_max, first[0].gamma_max);
        assert_ne!(cases_key(p, 4e4, 3), cases_key(&with_gamma(p, 0.01), 4e4, 3));
        assert_eq!(
            cases_key(&with_gamma(p, 0.03), 4e4, 3),
            cases_key(&with_gamma(p, 0.5), 4e4, 3)
        );
    }

    /// The bouncing boundary is kept once found and not computed again.
    #[test]
    fn the_bouncing_boundary_is_computed_once() {
        let sim = sweep();
        let cache = BoundCache::default();
        let key = bouncing_key(&sim.params, 1.0);
        let mut calls = 0;
        for _ in 0..3 {
            let got: Result<_, ()> = cache.bouncing(key.clone(), || {
                calls += 1;
                Ok(Some(0.25))
            });
            assert_eq!(got, Ok(Some(0.25)));
        }
        assert_eq!((calls, cache.hits()), (1, 2));
        assert_eq!(key, bouncing_key(&with_gamma(&sim.params, 0.4), 1.0));
    }
}
