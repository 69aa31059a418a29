//! The one shape of a panel of the window: a plain struct drawn by [`Panel::ui`] with a
//! [`PanelContext`]. Below every panel's file (they all use it; it uses only the session).

use sim_core::sim::StabilitySummary;

use super::session::Session;

/// What every panel's `ui` is handed: the session (its runs and their parameters), and what
/// the frame knows besides it.
pub struct PanelContext<'a> {
    /// The session the panel reads and queues changes on.
    pub session: &'a mut Session,
    /// The latest stability analysis (the sliders' tooltips show its bounds).
    pub stability: Option<&'a StabilitySummary>,
    /// The playback scrubber's time, when the user is looking back (the plots' cursor).
    pub cursor_s: Option<f64>,
}

/// A panel of the window: its state in a plain struct, drawn by one method of one shape
/// (changes go to the session's queue, applied at the next step boundary).
pub trait Panel {
    /// Draws the panel into `ui`.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>);
}
