//! Zero-phase filtering and differentiation of measured signals: a first-order low-pass run
//! forward then backward (no lag), and central differences on the sample times.

/// `x` low-passed at `cutoff_hz` forward then backward over the samples at `time_s` (a
/// first-order section each way: a second-order magnitude, zero phase).
pub fn zero_phase_lowpass(time_s: &[f64], x: &[f64], cutoff_hz: f64) -> Vec<f64> {
    let n = x.len().min(time_s.len());
    if n == 0 {
        return Vec::new();
    }
    let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz);
    let gain = |dt: f64| dt / (tau + dt);
    let mut y = x[..n].to_vec();
    for k in 1..n {
        y[k] = y[k - 1] + gain(time_s[k] - time_s[k - 1]) * (y[k] - y[k - 1]);
    }
    for k in (0..n - 1).rev() {
        y[k] = y[k + 1] + gain(time_s[k + 1] - time_s[k]) * (y[k] - y[k + 1]);
    }
    y
}

/// The derivative of `x` over `time_s`: central differences inside, one-sided at the ends.
pub fn derivative(time_s: &[f64], x: &[f64]) -> Vec<f64> {
    let n = x.len().min(time_s.len());
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            if a == b {
                0.0
            } else {
                (x[b] - x[a]) / (time_s[b] - time_s[a])
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_sine_passes_without_lag_and_its_derivative_is_the_cosine() {
        let t: Vec<f64> = (0..4000).map(|k| k as f64 * 1e-3).collect();
        let x: Vec<f64> = t.iter().map(|t| (2.0 * std::f64::consts::PI * t).sin()).collect();
        let y = zero_phase_lowpass(&t, &x, 50.0);
        let d = derivative(&t, &y);
        for k in 500..3500 {
            assert!((y[k] - x[k]).abs() < 1e-3, "value at {k}: {} vs {}", y[k], x[k]);
            let expected = 2.0 * std::f64::consts::PI * (2.0 * std::f64::consts::PI * t[k]).cos();
            assert!((d[k] - expected).abs() < 1e-2, "rate at {k}: {} vs {expected}", d[k]);
        }
    }
}
