//! The simulated route to the small-signal boundary: a nudged and an un-nudged copy of the
//! settled loop, and whether the gap between their forces grows. The short probe
//! ([`PROBE_S`]) bisects the bound; a long one ([`gap_growth`] over many seconds) is the check
//! of a reported bound that `forcelab stability --verify-s` runs (the loop's own boundary).

use super::super::step::{Encoders, step_with};
use super::{NUDGE_RAD_PER_S, PROBE_S, gamma_edge, settle_in_contact};
use crate::control::ForceLaw;
use crate::sim::{Params, SimData, SimError, SimModel};

/// How the gap between a nudged and an un-nudged copy of the settled loop changes over
/// `probe_s` with `gamma`: its largest value in the last fifth over its largest in the second
/// fifth (the first fifth holds the nudge's own transient). Above 1 the loop is unstable;
/// infinite when a copy diverges or loses contact. What both copies share (the sensor's noise,
/// drawn from the same seed in both, its bias, and what is left of the settling) cancels in
/// the gap, so only the nudge's response remains. Both read exact angles, as the linearisation
/// does (rounding to encoder counts has no small-signal response: a nudge below one count
/// would not be seen at all).
pub fn gap_growth(model: &SimModel, settled: &(Params, SimData), gamma: f64, probe_s: f64) -> f64 {
    gap_growth_and_peak(model, settled, gamma, probe_s).0
}

/// [`gap_growth`], the last fifth's peak gap, N, and the first fifth's (the nudge's own
/// response), N (infinite where a copy diverged or lost contact).
fn gap_growth_and_peak(model: &SimModel, settled: &(Params, SimData), gamma: f64, probe_s: f64) -> (f64, f64, f64) {
    let (p, at) = settled;
    let mut p = p.clone();
    p.control.law = ForceLaw::Proposed { gamma };
    let mut reference = at.clone();
    let mut nudged = at.clone();
    let n = model.dof();
    for qd in &mut nudged.state.qd[..n] {
        *qd += NUDGE_RAD_PER_S;
    }
    let steps = (probe_s * model.control_rate_hz()).round() as usize;
    let mut gap = Vec::with_capacity(steps);
    for _ in 0..steps {
        for d in [&mut nudged, &mut reference] {
            if step_with(model, &p, d, Encoders::Exact).is_err() || !d.last_reaction.in_contact() {
                return (f64::INFINITY, f64::INFINITY, f64::INFINITY);
            }
        }
        gap.push((nudged.last_control.force_n - reference.last_control.force_n).abs());
    }
    let fifth = steps / 5;
    let peak = |w: &[f64]| w.iter().copied().fold(0.0, f64::max);
    let first = peak(&gap[..fifth]);
    let early = peak(&gap[fifth..2 * fifth]);
    let late = peak(&gap[4 * fifth..]);
    let growth = if early > 0.0 {
        late / early
    } else if late > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    (growth, late, first)
}

/// True when the loop, settled in contact, grows away from `gamma` after a nudge (or
/// diverges, or loses contact) within [`PROBE_S`] ([`gap_growth`] above 1).
pub fn simulated_unstable(model: &SimModel, settled: &(Params, SimData), gamma: f64) -> bool {
    gap_growth(model, settled, gamma, PROBE_S) > 1.0
}

/// The largest gamma at which the settled loop stays small-signal stable in simulation.
pub fn simulated_gamma_bound(model: &SimModel, params: &Params) -> Result<Option<f64>, SimError> {
    let settled = settle_in_contact(model, params)?;
    gamma_edge(model, params, |gamma| Ok(simulated_unstable(model, &settled, gamma)))
}

/// Bisection steps of [`long_run_gamma_bound`]: its bracket starts at most 0.2x the bound
/// wide, so 8 steps leave it under 0.1 % of the bound.
pub const LONG_BISECTION_STEPS: usize = 8;

/// A long probe's gap has rung down when its last fifth's peak is below this fraction of its
/// second fifth's: a loop that only holds its disturbance (a limit cycle that saturated early:
/// a growth near 1) has not.
pub const RINGS_DOWN_BELOW: f64 = 0.5;
/// Or when the last fifth's peak is below this, N: the gap at rounding level (a loop that
/// decays fast reaches it within seconds, where late and early are both rounding and their
/// ratio means nothing).
pub const GAP_FLOOR_N: f64 = 1e-9;
/// Or below this fraction of the first fifth's peak (the nudge's own response): the gap fell
/// by six orders of magnitude to the rounding of a loop whose forces round at more than
/// [`GAP_FLOOR_N`] (the generated PUMA flat task at gamma 0.43: from 2.9e-2 N to about 1e-9 N
/// within 20 s, where it stays; its late-to-early ratio of rounding noise, 1.5 over 60 s, said
/// "does not ring down").
pub const GAP_FLOOR_RELATIVE: f64 = 1e-6;

/// Whether the loop rings down from the nudge over a long probe of `probe_s` at `gamma`
/// ([`RINGS_DOWN_BELOW`], [`GAP_FLOOR_N`], [`GAP_FLOOR_RELATIVE`]).
pub fn rings_down(model: &SimModel, settled: &(Params, SimData), gamma: f64, probe_s: f64) -> (bool, f64) {
    let (growth, late_peak_n, first_peak_n) = gap_growth_and_peak(model, settled, gamma, probe_s);
    let at_rounding = late_peak_n < GAP_FLOOR_N.max(GAP_FLOOR_RELATIVE * first_peak_n);
    (growth < RINGS_DOWN_BELOW || at_rounding, growth)
}

/// The loop's own boundary at a settled state near a reported `bound`, by long probes of
/// `probe_s` each (tens of seconds of simulation a bisection step) judged by [`rings_down`]:
/// bracketed from 0.9x and 1.1x the bound outwards (by 1.25x steps, at most 8), then bisected
/// [`LONG_BISECTION_STEPS`] times. Not from gamma = 0: at a small gamma the integral's own pole
/// (1 - gamma per sample) decays too slowly for a long probe to see it ring down, though it is
/// stable (at gamma 1e-4, by about half in 7 s). None where no bracket was found.
pub fn long_run_gamma_bound(model: &SimModel, settled: &(Params, SimData), bound: f64, probe_s: f64) -> Option<f64> {
    let down = |gamma: f64| rings_down(model, settled, gamma, probe_s).0;
    let (mut stable, mut unstable) = (0.9 * bound, 1.1 * bound);
    let mut moves = 0;
    if down(stable) {
        while down(unstable) {
            stable = unstable;
            unstable *= 1.25;
            moves += 1;
            if moves > 8 {
                return None;
            }
        }
    } else {
        unstable = stable;
        stable /= 1.25;
        while !down(stable) {
            unstable = stable;
            stable /= 1.25;
            moves += 1;
            if moves > 8 {
                return None;
            }
        }
    }
    for _ in 0..LONG_BISECTION_STEPS {
        let mid = 0.5 * (stable + unstable);
        if down(mid) { stable = mid } else { unstable = mid }
    }
    Some(0.5 * (stable + unstable))
}
