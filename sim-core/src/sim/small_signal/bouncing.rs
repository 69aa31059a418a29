//! The large-signal (bouncing) boundary: the scenario's own approach, simulated, bisected on
//! gamma.

use super::super::step::step_unexplained as step;
use super::gamma_edge;
use crate::control::ForceLaw;
use crate::sim::{Params, SimData, SimError, SimModel};

/// How long after first contact a loss of contact counts as bouncing, s (later losses are
/// tracking failures, e.g. on a receding slope without the integral).
pub const IMPACT_WINDOW_S: f64 = 0.5;

/// True when the scenario's own approach with `gamma` bounces: within [`IMPACT_WINDOW_S`]
/// after first contact the detector loses contact again, or the run diverges. The path is held
/// (speed 0), so that only the impact is judged, not tracking along the path. The run stops
/// there, or at `window_s` if the tool has not touched by then.
pub fn bounces(model: &SimModel, params: &Params, gamma: f64, window_s: f64) -> bool {
    let mut p = params.clone();
    p.control.law = ForceLaw::Proposed { gamma };
    p.control.path_speed_m_per_s = 0.0;
    let mut d = SimData::new(model);
    let rate = model.control_rate_hz();
    let steps = (window_s * rate).round() as u64;
    let mut touched_at: Option<u64> = None;
    let impact_steps = (IMPACT_WINDOW_S * rate).round() as u64;
    for k in 0..steps {
        if step(model, &p, &mut d).is_err() {
            return true;
        }
        let c = d.last_control.in_contact;
        match touched_at {
            Some(_) if !c => return true,
            Some(t) if k >= t + impact_steps => return false,
            None if c => touched_at = Some(k),
            _ => {}
        }
        d.trace.clear();
    }
    false
}

/// The largest gamma whose approach (the scenario's start, its approach speed) does not bounce
/// (first contact looked for within `window_s`): the large-signal boundary.
pub fn bouncing_gamma_bound(model: &SimModel, params: &Params, window_s: f64) -> Result<Option<f64>, SimError> {
    gamma_edge(model, params, |gamma| Ok(bounces(model, params, gamma, window_s)))
}
