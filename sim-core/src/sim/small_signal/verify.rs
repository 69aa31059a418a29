//! The check of a reported bound by long simulated runs: at the case that decides it (the
//! stiffness and the stop along the path), two-copy probes ([`super::gap_growth`]) of many
//! seconds at 0.9x and 1.1x the bound (the first must ring down, the second must not), and
//! optionally the loop's own boundary bisected with such probes, to set the bound against.

use serde::Serialize;

use super::{
    BoundMethod, LoopCase, PATH_STOPS, PROBED_BOUND_S, RINGS_DOWN_BELOW, long_run_gamma_bound, rings_down,
    settled_along_path, spectral_radius_at,
};
use crate::sim::{Params, SimError, SimModel};

/// What long runs say of a reported bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundCheck {
    /// The deciding case's stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// Its stop along the path, m from the start.
    pub path_position_m: f64,
    /// The reported bound checked.
    pub bound: f64,
    /// How long each probe ran, s.
    pub probe_s: f64,
    /// The gap's growth ([`gap_growth`]) at 0.9x the bound (null in JSON where a copy diverged
    /// or lost contact).
    pub growth_below: f64,
    /// Whether it rang down there ([`rings_down`]).
    pub rings_down_below: bool,
    /// The growth at 1.1x the bound.
    pub growth_above: f64,
    /// Whether it rang down there (it must not).
    pub rings_down_above: bool,
    /// The loop's own boundary by long probes, bracketed about the bound and bisected (None:
    /// not asked for, or no bracket within 1.25^8 of the bound).
    pub own: Option<f64>,
}

impl BoundCheck {
    /// Both sides as the bound says: rings down at 0.9x, not at 1.1x.
    pub fn confirms(&self) -> bool {
        self.rings_down_below && !self.rings_down_above
    }
}

/// Checks `case` (a case of [`super::loop_cases`] with its bound) by long probes of `probe_s`:
/// at 0.9x and 1.1x its bound, and with `bisect` the loop's own boundary there.
pub fn check_bound(
    model: &SimModel,
    params: &Params,
    case: &LoopCase,
    probe_s: f64,
    bisect: bool,
) -> Result<Option<BoundCheck>, SimError> {
    let Some(bound) = case.gamma_max.filter(|g| g.is_finite()) else {
        return Ok(None);
    };
    let k_e = case.stiffness_n_per_m;
    let settled = settled_along_path(model, params, k_e, PATH_STOPS)?
        .into_iter()
        .min_by(|a, b| {
            (a.0 - case.path_position_m)
                .abs()
                .total_cmp(&(b.0 - case.path_position_m).abs())
        })
        .map(|(_, p, d)| (p, d));
    let Some(settled) = settled else {
        return Ok(None);
    };
    let own = if bisect {
        long_run_gamma_bound(model, &settled, bound, probe_s)
    } else {
        None
    };
    let (rings_down_below, growth_below) = rings_down(model, &settled, 0.9 * bound, probe_s);
    let (rings_down_above, growth_above) = rings_down(model, &settled, 1.1 * bound, probe_s);
    Ok(Some(BoundCheck {
        stiffness_n_per_m: k_e,
        path_position_m: case.path_position_m,
        bound,
        probe_s,
        growth_below,
        rings_down_below,
        growth_above,
        rings_down_above,
        own,
    }))
}

/// The loop's growth at `gamma` over `stiffnesses` and `stops` stops along the path, the worst
/// case's: the linearised spectral radius per control period, or where the model's
/// [`BoundMethod`] is the probe, the probe's over [`PROBED_BOUND_S`]. Below 1 at every
/// case, the loop is stable at `gamma` by the same rule the reported bound is bisected with
/// (for the probe: its growth over [`RINGS_DOWN_BELOW`], at least 1 where it does not ring down
/// and below 1 where it does):
/// the tuner's margin (stable at gamma / margin) and the bound never disagree.
pub fn worst_growth_at(
    model: &SimModel,
    params: &Params,
    stiffnesses: &[f64],
    stops: usize,
    gamma: f64,
) -> Result<f64, SimError> {
    let method = BoundMethod::for_model(model);
    let mut worst = 0.0_f64;
    for &k_e in stiffnesses {
        for (_, p, at) in settled_along_path(model, params, k_e, stops)? {
            let growth = match method {
                BoundMethod::Linearised => spectral_radius_at(model, &p, &at, gamma)?,
                // The probe's verdict as a growth: 1 at the rings-down threshold.
                BoundMethod::SimulatedProbe => {
                    let (down, growth) = rings_down(model, &(p, at), gamma, PROBED_BOUND_S);
                    let scaled = growth / RINGS_DOWN_BELOW;
                    if down { scaled.min(0.999) } else { scaled.max(1.0) }
                }
            };
            worst = worst.max(growth);
        }
    }
    Ok(worst)
}
