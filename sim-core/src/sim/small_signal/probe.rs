//! The simulated route to the small-signal boundary: a nudged and an un-nudged copy of the
//! settled loop, and whether the gap between their forces grows.

use super::super::step::{Encoders, step_with};
use super::{NUDGE_RAD_PER_S, PROBE_S, gamma_edge, settle_in_contact};
use crate::control::ForceLaw;
use crate::sim::{Params, SimData, SimError, SimModel};

/// True when the loop, settled in contact, grows away from `gamma` after a nudge (or
/// diverges, or loses contact) within [`PROBE_S`]. Two copies run from the settled state, one
/// with every joint rate nudged; what is watched is the gap between their measured forces, so
/// that what both share (the sensor's noise, drawn from the same seed in both, its bias, and
/// what is left of the settling) cancels and only the nudge's response remains. Both read exact
/// angles, as the linearisation does (rounding to encoder counts has no small-signal response:
/// a nudge below one count would not be seen at all).
pub fn simulated_unstable(model: &SimModel, settled: &(Params, SimData), gamma: f64) -> bool {
    let (p, at) = settled;
    let mut p = p.clone();
    p.control.law = ForceLaw::Proposed { gamma };
    let mut reference = at.clone();
    let mut nudged = at.clone();
    let n = model.dof();
    for qd in &mut nudged.state.qd[..n] {
        *qd += NUDGE_RAD_PER_S;
    }
    let steps = (PROBE_S * model.control_rate_hz()).round() as usize;
    let mut gap = Vec::with_capacity(steps);
    for _ in 0..steps {
        for d in [&mut nudged, &mut reference] {
            if step_with(model, &p, d, Encoders::Exact).is_err() || !d.last_reaction.in_contact() {
                return true;
            }
        }
        gap.push((nudged.last_control.force_n - reference.last_control.force_n).abs());
    }
    // The largest gap in the second fifth against the last fifth (the first fifth holds the
    // nudge's own transient).
    let fifth = steps / 5;
    let peak = |w: &[f64]| w.iter().copied().fold(0.0, f64::max);
    peak(&gap[4 * fifth..]) > peak(&gap[fifth..2 * fifth])
}

/// The largest gamma at which the settled loop stays small-signal stable in simulation.
pub fn simulated_gamma_bound(model: &SimModel, params: &Params) -> Result<Option<f64>, SimError> {
    let settled = settle_in_contact(model, params)?;
    gamma_edge(model, params, |gamma| Ok(simulated_unstable(model, &settled, gamma)))
}
