//! The tool tip's recent path, sampled at a fixed rate: what renders, the recording's frames and
//! the GUI draw behind the tool.

use glam::DVec3;
use sim_core::scene::SceneFrame;

/// The tip's recent path, sampled at a fixed rate.
pub struct TipPath {
    points: std::collections::VecDeque<DVec3>,
    forces: std::collections::VecDeque<f64>,
    period_s: f64,
    next_s: f64,
    keep: usize,
}

impl TipPath {
    /// Keeps `seconds` of path sampled at `rate_hz`.
    pub fn new(seconds: f64, rate_hz: f64) -> Self {
        Self {
            points: Default::default(),
            forces: Default::default(),
            period_s: 1.0 / rate_hz,
            next_s: 0.0,
            keep: (seconds.max(0.0) * rate_hz).ceil() as usize + 1,
        }
    }

    /// Whether a sample is due at `time_s`.
    pub fn due(&self, time_s: f64) -> bool {
        time_s + 1e-12 >= self.next_s
    }

    /// Adds the frame's tip if a sample is due.
    pub fn push(&mut self, frame: &SceneFrame) {
        if !self.due(frame.time_s) {
            return;
        }
        self.next_s = frame.time_s + self.period_s;
        self.points.push_back(frame.tip_world_m);
        self.forces.push_back(frame.force_n);
        while self.points.len() > self.keep {
            self.points.pop_front();
            self.forces.pop_front();
        }
    }

    /// The contact force at each point, N (0 where not touching), oldest first.
    pub fn forces(&mut self) -> &[f64] {
        self.forces.make_contiguous()
    }

    /// The points, oldest first.
    pub fn points(&mut self) -> &[DVec3] {
        self.points.make_contiguous()
    }
}
