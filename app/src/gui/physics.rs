//! The physics thread of the window, as in MuJoCo's `simulate`: the session lives behind a
//! mutex, this thread advances it in wall-clock time (at 1x the simulation keeps real time
//! whatever the frame rate), and the UI locks it only while it builds a frame. Queued actions
//! are still applied at a step boundary (here, by this thread). The kittest harness and the
//! prefill run without it ([`super::session::Session::advance`] from the frame), so that their
//! results do not depend on timing.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::session::Session;

/// The session shared by the UI and the physics thread.
pub type SharedSession = Arc<Mutex<Session>>;

/// Locks the session. A poisoned lock means a panic on the other thread while it held the
/// session; the session itself is still consistent at a step boundary, so carry on.
pub fn lock(shared: &SharedSession) -> MutexGuard<'_, Session> {
    shared.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Wall time the thread steps per lock: short, so the UI never waits long for the session.
const CHUNK: Duration = Duration::from_millis(2);
/// When the simulation falls this far behind the wall clock (simulated seconds), the debt is
/// dropped: a slow scenario runs as fast as it can instead of in bursts.
const MAX_DEBT_S: f64 = 0.25;
/// The window over which the achieved speed is measured.
const SPEED_WINDOW: Duration = Duration::from_millis(500);

/// Where simulated time was anchored to the wall clock.
#[derive(Clone, Copy)]
struct Anchor {
    wall: Instant,
    sim_s: f64,
    speed: f64,
    generation: u64,
}

/// The clock that maps wall time to simulated time while playing.
#[derive(Default)]
pub struct RealTimeClock {
    anchor: Option<Anchor>,
    samples: VecDeque<(Instant, f64)>,
}

impl RealTimeClock {
    /// Applies the queued actions, then (while playing) steps towards the simulated time that
    /// the wall clock asks for, for at most `budget`. Returns true when it is behind (more
    /// work is due at once).
    pub fn advance(&mut self, s: &mut Session, now: Instant, budget: Duration) -> bool {
        s.apply_pending();
        let t = s.main.sim.time_s();
        if !s.playing || s.main.done() {
            s.playing &= !s.main.done();
            self.anchor = None;
            self.samples.clear();
            s.achieved_speed = 0.0;
            return false;
        }
        let anchor = match self.anchor {
            Some(a) if a.generation == s.generation && a.speed == s.speed && a.sim_s <= t => a,
            _ => Anchor {
                wall: now,
                sim_s: t,
                speed: s.speed,
                generation: s.generation,
            },
        };
        let mut target = if s.max_speed {
            f64::INFINITY
        } else {
            anchor.sim_s + anchor.speed * now.duration_since(anchor.wall).as_secs_f64()
        };
        self.anchor = Some(anchor);
        if target - t > MAX_DEBT_S * anchor.speed.max(1.0) && target.is_finite() {
            // Behind: re-anchor here, so the debt does not grow without bound.
            self.anchor = Some(Anchor {
                wall: now,
                sim_s: t,
                ..anchor
            });
            target = t + MAX_DEBT_S;
        }
        let behind = s.step_toward(target, budget);
        let t_now = s.main.sim.time_s();
        self.samples.push_back((now, t_now));
        while self
            .samples
            .front()
            .is_some_and(|(w, _)| now.duration_since(*w) > SPEED_WINDOW)
        {
            self.samples.pop_front();
        }
        if let Some((w0, t0)) = self.samples.front() {
            let wall = now.duration_since(*w0).as_secs_f64();
            if wall > 0.05 {
                s.achieved_speed = (t_now - t0) / wall;
            }
        }
        behind
    }
}

/// The thread; stopped and joined when dropped.
pub struct PhysicsThread {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl PhysicsThread {
    /// Starts advancing `shared`; `repaint` is called (at most every 15 ms) when the simulation
    /// moved, so the window shows it without user input.
    pub fn spawn(shared: SharedSession, repaint: impl Fn() + Send + 'static) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let stop_t = Arc::clone(&stop);
        let handle = std::thread::Builder::new()
            .name("forcelab physics".into())
            .spawn(move || {
                let mut clock = RealTimeClock::default();
                let mut last_repaint = Instant::now();
                while !stop_t.load(Ordering::Relaxed) {
                    let (behind, playing, moved) = {
                        let mut s = lock(&shared);
                        let before = (s.main.sim.control_steps_done(), s.generation, s.pending().len());
                        let behind = clock.advance(&mut s, Instant::now(), CHUNK);
                        let after = (s.main.sim.control_steps_done(), s.generation, s.pending().len());
                        (behind, s.playing, before != after)
                    };
                    if moved && last_repaint.elapsed() >= Duration::from_millis(15) {
                        repaint();
                        last_repaint = Instant::now();
                    }
                    if behind {
                        // Let the UI take the lock between chunks.
                        std::thread::yield_now();
                    } else {
                        std::thread::sleep(Duration::from_millis(if playing { 1 } else { 4 }));
                    }
                }
            })?;
        Ok(Self {
            stop,
            handle: Some(handle),
        })
    }
}

impl Drop for PhysicsThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            // A panic on the physics thread was already reported by the panic hook.
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gui::session::tests::session;

    /// Simulated time follows the wall clock given to it, whatever the spacing of the calls
    /// (a slow UI holding the lock for 200 ms), and stops at the end.
    #[test]
    fn the_clock_keeps_real_time_whatever_the_call_spacing() {
        let mut s = session();
        s.playing = true;
        let mut clock = RealTimeClock::default();
        let t0 = Instant::now();
        clock.advance(&mut s, t0, Duration::from_secs(5));
        let mut now = t0;
        for gap_ms in [10u64, 200, 16, 100, 50] {
            now += Duration::from_millis(gap_ms);
            while clock.advance(&mut s, now, Duration::from_secs(5)) {}
            let want = now.duration_since(t0).as_secs_f64();
            assert!(
                (s.main.sim.time_s() - want).abs() < 1.5e-3,
                "after a {gap_ms} ms gap: {} vs {want}",
                s.main.sim.time_s()
            );
        }
        s.speed = 10.0;
        let t1 = t0 + Duration::from_millis(376);
        clock.advance(&mut s, t1, Duration::from_secs(5));
        let at = s.main.sim.time_s();
        while clock.advance(&mut s, t1 + Duration::from_millis(20), Duration::from_secs(5)) {}
        assert!(
            (s.main.sim.time_s() - at - 0.2).abs() < 1.5e-3,
            "10x: {}",
            s.main.sim.time_s() - at
        );
        s.max_speed = true;
        clock.advance(&mut s, t1 + Duration::from_millis(21), Duration::from_millis(1));
        assert!(
            s.main.sim.time_s() > at + 0.2,
            "as fast as possible steps for the budget"
        );
    }

    #[test]
    fn the_thread_plays_and_applies_queued_actions() {
        let shared: SharedSession = Arc::new(Mutex::new(session()));
        let repaints = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let r = Arc::clone(&repaints);
        let thread = PhysicsThread::spawn(Arc::clone(&shared), move || {
            r.fetch_add(1, Ordering::Relaxed);
        })
        .unwrap();
        lock(&shared).queue(super::super::session::Action::Set(
            sim_core::tuning::Tunable::Gamma,
            0.1,
        ));
        lock(&shared).playing = true;
        let t0 = Instant::now();
        while lock(&shared).main.sim.time_s() < 0.2 {
            assert!(t0.elapsed() < Duration::from_secs(30), "the thread does not advance");
            std::thread::sleep(Duration::from_millis(5));
        }
        drop(thread);
        let s = lock(&shared);
        assert_eq!(sim_core::tuning::Tunable::Gamma.value(&s.main.sim), Some(0.1));
        assert!(repaints.load(Ordering::Relaxed) > 0, "the window is asked to repaint");
    }
}
