//! What a tuning is asked: the varied parameters and their boxes, the metrics of a run, the
//! objective, the requirements and how robust samples combine; each parsed from the command
//! line's text with an error that quotes it.

use anyhow::{Context, bail};
use sim_core::sim::Simulation;

/// One varied parameter: its name and range (searched on a log scale when `log`).
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// Parameter name (a dotted scenario path or an alias).
    pub name: String,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Search the logarithm.
    pub log: bool,
}

impl Vary {
    /// Parses `NAME=LOW:HIGH[:log]`.
    pub fn parse(spec: &str) -> anyhow::Result<Self> {
        let (name, range) = spec
            .split_once('=')
            .with_context(|| format!("--vary {spec}: expected NAME=LOW:HIGH[:log]"))?;
        let parts: Vec<&str> = range.split(':').collect();
        let log = match parts.get(2) {
            None => false,
            Some(&"log") => true,
            Some(other) => bail!("--vary {spec}: '{other}' after the range: expected nothing or log"),
        };
        let number = |s: &str| -> anyhow::Result<f64> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| format!("--vary {spec}: '{s}' is not a number"))
        };
        let (Some(lo), Some(hi)) = (parts.first(), parts.get(1)) else {
            bail!("--vary {spec}: expected NAME=LOW:HIGH[:log]");
        };
        let (lo, hi) = (number(lo)?, number(hi)?);
        if lo >= hi {
            bail!("--vary {spec}: LOW must be below HIGH");
        }
        if log && lo <= 0.0 {
            bail!("--vary {spec}: a log range needs LOW > 0");
        }
        Ok(Self {
            name: name.to_string(),
            lo,
            hi,
            log,
        })
    }

    /// The value at `u` in [0, 1] (clamped) of the range.
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    /// Where `value` lies in the range, 0..1.
    pub fn unit(&self, value: f64) -> f64 {
        if self.log {
            (value.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (value - self.lo) / (self.hi - self.lo)
        }
    }
}

/// A metric of one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// RMS force error while moving in contact, N.
    Rms,
    /// Largest |force error| while moving in contact, N.
    Max,
    /// Overshoot at the impact, %.
    Overshoot,
    /// Settling time after first contact, s.
    Settling,
    /// |steady-state error|, N.
    Steady,
    /// RMS distance of the ball from the intended path while moving, m.
    Path,
}

impl Metric {
    /// The names on the command line.
    pub const NAMES: [(&'static str, Metric); 6] = [
        ("rms", Metric::Rms),
        ("max", Metric::Max),
        ("overshoot", Metric::Overshoot),
        ("settling", Metric::Settling),
        ("steady", Metric::Steady),
        ("path", Metric::Path),
    ];

    fn parse(name: &str) -> anyhow::Result<Self> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name.trim())
            .map(|(_, m)| *m)
            .with_context(|| {
                format!(
                    "'{name}' is not a metric; expected one of {}",
                    Self::NAMES.map(|(n, _)| n).join(", ")
                )
            })
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::NAMES.iter().find(|(_, m)| *m == self).map_or("?", |(n, _)| n)
    }
}

/// The metrics of one run the tuner reads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunMetrics {
    /// Per [`Metric`] in [`Metric::NAMES`] order (None: undefined, e.g. never moving in contact).
    pub values: [Option<f64>; 6],
    /// Contact losses after first contact.
    pub contact_losses: usize,
}

impl RunMetrics {
    pub(super) fn of(sim: &Simulation) -> Self {
        let m = sim.metrics();
        let stops = sim.model.controller.stops();
        let speed = sim.params.control.path_speed_m_per_s;
        let path = &sim.data.controller.path;
        let moving: Vec<f64> = sim
            .data
            .trace
            .rows
            .iter()
            .filter(|r| r.touching && path.moving_at(speed, r.time_s, stops))
            .map(|r| r.path_distance_m)
            .collect();
        let path_rms =
            (!moving.is_empty()).then(|| (moving.iter().map(|d| d * d).sum::<f64>() / moving.len() as f64).sqrt());
        Self {
            contact_losses: m.contact_losses,
            values: [
                m.rms_error_moving_n,
                m.max_abs_error_moving_n,
                m.overshoot_percent,
                m.settling_time_s,
                Some(m.steady_state_error_n.abs()),
                path_rms,
            ],
        }
    }

    /// One metric.
    pub fn get(&self, metric: Metric) -> Option<f64> {
        let k = Metric::NAMES.iter().position(|(_, m)| *m == metric)?;
        self.values[k]
    }
}

/// The objective: a weighted sum of metrics, e.g. `rms` or `rms+0.02*overshoot`.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective(pub Vec<(f64, Metric)>);

impl Objective {
    /// Parses `TERM(+TERM)*` with `TERM = [WEIGHT*]METRIC`.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        let mut terms = Vec::new();
        for term in text.split('+') {
            let (w, name) = match term.split_once('*') {
                Some((w, name)) => (
                    w.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .with_context(|| format!("--objective {text}: '{w}' is not a positive weight"))?,
                    name,
                ),
                None => (1.0, term),
            };
            terms.push((w, Metric::parse(name).with_context(|| format!("--objective {text}"))?));
        }
        Ok(Self(terms))
    }

    /// Its value for one run (None when a metric is undefined).
    pub fn value(&self, m: &RunMetrics) -> Option<f64> {
        self.0.iter().map(|(w, metric)| m.get(*metric).map(|v| w * v)).sum()
    }

    /// As written.
    pub fn text(&self) -> String {
        self.0
            .iter()
            .map(|(w, m)| {
                if *w == 1.0 {
                    m.name().to_string()
                } else {
                    format!("{w}*{}", m.name())
                }
            })
            .collect::<Vec<_>>()
            .join("+")
    }
}

/// A requirement on a metric of every run: `overshoot<=30`, `rms<=0.5`, `settling>=0.1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Requirement {
    /// The metric.
    pub metric: Metric,
    /// At most (true) or at least (false).
    pub at_most: bool,
    /// The bound.
    pub value: f64,
}

impl Requirement {
    /// Parses `METRIC<=VALUE` or `METRIC>=VALUE`.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        let (name, value, at_most) = if let Some((n, v)) = text.split_once("<=") {
            (n, v, true)
        } else if let Some((n, v)) = text.split_once(">=") {
            (n, v, false)
        } else {
            bail!("--require {text}: expected METRIC<=VALUE or METRIC>=VALUE");
        };
        let value = value
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("--require {text}: '{value}' is not a number"))?;
        Ok(Self {
            metric: Metric::parse(name).with_context(|| format!("--require {text}"))?,
            at_most,
            value,
        })
    }

    /// How far a run misses it (0 when met; infinite when the metric is undefined).
    pub(super) fn violation(&self, m: &RunMetrics) -> f64 {
        match m.get(self.metric) {
            None => f64::INFINITY,
            Some(v) if self.at_most => (v - self.value).max(0.0),
            Some(v) => (self.value - v).max(0.0),
        }
    }

    /// As written.
    pub fn text(&self) -> String {
        format!(
            "{}{}{}",
            self.metric.name(),
            if self.at_most { "<=" } else { ">=" },
            self.value
        )
    }
}

/// How the robust samples' objectives are combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Aggregate {
    /// The worst sample.
    Worst,
    /// A quantile (0..1) of the samples.
    Quantile(f64),
}

impl Aggregate {
    /// Parses `worst` or `q90` (a percentile).
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        if text == "worst" {
            return Ok(Self::Worst);
        }
        let q = text
            .strip_prefix('q')
            .and_then(|p| p.parse::<f64>().ok())
            .filter(|p| (1.0..=100.0).contains(p))
            .with_context(|| format!("--aggregate {text}: expected worst or qNN (a percentile, 1-100)"))?;
        Ok(Self::Quantile(q / 100.0))
    }

    pub(super) fn apply(self, mut values: Vec<f64>) -> f64 {
        values.sort_by(f64::total_cmp);
        match self {
            Self::Worst => values.last().copied().unwrap_or(f64::INFINITY),
            Self::Quantile(q) => {
                let k = ((values.len() as f64 - 1.0) * q).round() as usize;
                values.get(k).copied().unwrap_or(f64::INFINITY)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vary_range_maps_to_the_unit_interval_and_back_linear_or_log() {
        let lin = Vary::parse("controller.gamma=0.1:0.5").unwrap();
        assert_eq!(
            (lin.name.as_str(), lin.lo, lin.hi, lin.log),
            ("controller.gamma", 0.1, 0.5, false)
        );
        assert!((lin.value(0.5) - 0.3).abs() < 1e-15);
        assert!((lin.unit(0.3) - 0.5).abs() < 1e-12);
        assert_eq!(lin.value(2.0), 0.5, "clamped");
        let log = Vary::parse("controller.gains.force.b=100:1000:log").unwrap();
        assert!((log.value(0.5) - (100.0f64 * 1000.0).sqrt()).abs() < 1e-9);
        assert!((log.unit(log.value(0.25)) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn bad_specs_are_refused_with_the_text_quoted() {
        for (spec, says) in [
            ("gamma", "expected NAME=LOW:HIGH[:log]"),
            ("gamma=0.5:0.1", "LOW must be below HIGH"),
            ("gamma=0:1:log", "a log range needs LOW > 0"),
            ("gamma=a:1", "'a' is not a number"),
            ("gamma=0:inf", "'inf' is not a number"),
            ("gamma=0:1:lin", "expected nothing or log"),
        ] {
            let e = format!("{:#}", Vary::parse(spec).unwrap_err());
            assert!(e.contains(spec) && e.contains(says), "{spec}: {e}");
        }
        let e = format!("{:#}", Objective::parse("2*rms+speed").unwrap_err());
        assert!(e.contains("'speed' is not a metric"), "{e}");
        let e = format!("{:#}", Objective::parse("-1*rms").unwrap_err());
        assert!(e.contains("not a positive weight"), "{e}");
        assert!(Requirement::parse("overshoot=30").is_err());
        assert!(Aggregate::parse("q0").is_err());
    }

    #[test]
    fn objectives_requirements_and_aggregates_read_as_written() {
        let o = Objective::parse("2*rms+max").unwrap();
        assert_eq!(o.0, vec![(2.0, Metric::Rms), (1.0, Metric::Max)]);
        let m = RunMetrics {
            values: [Some(0.5), Some(1.5), None, None, None, None],
            contact_losses: 0,
        };
        assert_eq!(o.value(&m), Some(2.5));
        assert_eq!(
            Objective::parse("overshoot").unwrap().value(&m),
            None,
            "undefined metric"
        );
        let r = Requirement::parse("overshoot<=30").unwrap();
        assert_eq!((r.metric, r.at_most, r.value), (Metric::Overshoot, true, 30.0));
        assert_eq!(Aggregate::parse("worst").unwrap().apply(vec![1.0, 3.0, 2.0]), 3.0);
        assert_eq!(Aggregate::parse("q50").unwrap().apply(vec![1.0, 3.0, 2.0]), 2.0);
    }
}
