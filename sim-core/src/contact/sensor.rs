//! The wrist force sensor (a JR3-like six-axis sensor; forces only here): the true contact
//! force on the tool in the sensor's axes, plus an optional constant bias and seeded Gaussian
//! noise, through an optional first-order low-pass filter, sampled at the control rate or at its
//! own slower rate (the controller then reads the latest sample, held).

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::{EnvironmentError, require};
use crate::rng::SplitMix64;

/// Sensor settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Standard deviation of the white noise on each axis, N (default 0).
    #[serde(default)]
    pub noise_std_n: f64,
    /// Cut-off of the first-order low-pass filter, Hz (absent: no filter).
    #[serde(default)]
    pub cutoff_hz: Option<f64>,
    /// Constant bias on each axis of the sensor (an offset left after taring), N.
    #[serde(default)]
    pub bias_n: Option<[f64; 3]>,
    /// The sensor's own sample rate, Hz (absent: every control step). Between samples the
    /// controller reads the last one.
    #[serde(default)]
    pub sample_rate_hz: Option<f64>,
}

impl SensorParams {
    /// Checks both values; `prefix` names the fields in errors.
    pub fn validate(&self, prefix: &str) -> Result<(), EnvironmentError> {
        let rule = crate::fields::Tunable::SensorNoise.rule();
        require(
            rule.holds(self.noise_std_n),
            &format!("{prefix}.noise_std_n"),
            self.noise_std_n,
            &rule.expected(),
        )?;
        if let Some(fc) = self.cutoff_hz {
            require(
                fc.is_finite() && fc > 0.0,
                &format!("{prefix}.cutoff_hz"),
                fc,
                "a positive cut-off frequency",
            )?;
        }
        if let Some(b) = self.bias_n
            && let Some(bad) = b.iter().find(|v| !v.is_finite())
        {
            require(false, &format!("{prefix}.bias_n"), *bad, "a finite bias in N")?;
        }
        if let Some(r) = self.sample_rate_hz {
            require(
                r.is_finite() && r > 0.0,
                &format!("{prefix}.sample_rate_hz"),
                r,
                "a positive sample rate in Hz",
            )?;
        }
        Ok(())
    }
}

/// The sensor's running state (its noise stream and filter); its settings are handed in at
/// every sample, so that the noise level can change during a run.
#[derive(Clone, Debug)]
pub struct ForceSensor {
    rng: SplitMix64,
    filtered: Option<DVec3>,
    /// The last sample and the time since it (with a sample rate of its own).
    held: Option<DVec3>,
    since_sample_s: f64,
}

impl ForceSensor {
    /// The continuous state (the low-pass filter's output, the held sample), for linearising
    /// the loop: three values per part that is present.
    pub(crate) fn push_linear_state(&self, out: &mut Vec<f64>) {
        for v in [self.filtered, self.held].into_iter().flatten() {
            out.extend_from_slice(&v.to_array());
        }
    }

    /// Sets what [`Self::push_linear_state`] reads; returns the values used.
    pub(crate) fn set_linear_state(&mut self, x: &[f64]) -> usize {
        let mut used = 0;
        for slot in [&mut self.filtered, &mut self.held] {
            if let Some(v) = slot.as_mut() {
                *v = DVec3::new(x[used], x[used + 1], x[used + 2]);
                used += 3;
            }
        }
        used
    }

    /// A sensor with its own noise stream for `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64::new(seed ^ 0x5E45_0F0C_E5E4_5011),
            filtered: None,
            held: None,
            since_sample_s: 0.0,
        }
    }

    /// One sample: the force the environment exerts ON the tool (world axes) read by a sensor
    /// whose axes are `world_from_sensor`, after `dt_secs` since the last sample.
    pub fn sample(
        &mut self,
        params: &SensorParams,
        force_on_tool_world: DVec3,
        world_from_sensor: &DMat3,
        dt_secs: f64,
    ) -> DVec3 {
        let period = params.sample_rate_hz.map(|r| 1.0 / r);
        if let (Some(period), Some(held)) = (period, self.held) {
            self.since_sample_s += dt_secs;
            // A tolerance of a part in 1e9 keeps a rate that divides the control rate exact.
            if self.since_sample_s < period * (1.0 - 1e-9) {
                return held;
            }
            self.since_sample_s -= period;
        }
        let dt_secs = period.unwrap_or(dt_secs);
        let mut f = world_from_sensor.mul_transpose_vec3(force_on_tool_world);
        if let Some(b) = params.bias_n {
            f += DVec3::from_array(b);
        }
        if params.noise_std_n > 0.0 {
            let n = DVec3::new(
                self.rng.next_gaussian(),
                self.rng.next_gaussian(),
                self.rng.next_gaussian(),
            );
            f += n * params.noise_std_n;
        }
        if let Some(fc) = params.cutoff_hz {
            // Exact discretisation of dy/dt = (x - y) / tau for a held input.
            let alpha = 1.0 - (-dt_secs * std::f64::consts::TAU * fc).exp();
            let y = self.filtered.map_or(f, |y| y + (f - y) * alpha);
            self.filtered = Some(y);
            f = y;
        }
        if period.is_some() {
            self.held = Some(f);
        }
        f
    }
}
