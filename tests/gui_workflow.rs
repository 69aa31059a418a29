//! The tuning workflow in the GUI, driven with egui_kittest: the plots (hover readout linked
//! across plots, enlarge by double-click, lines switched off in the legend, signals chosen),
//! undo and redo from the keyboard, a session saved and opened again to the same state, and
//! the help overlay.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui::{Key, Modifiers, PointerButton};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use forcelab::gui::app::{Automation, ForceLabApp};
use forcelab::gui::plots::Signal;
use forcelab::gui::session::{Action, Session};
use sim_core::tuning::{Axis, Gain, Tunable};

/// The window (no GPU viewport) on the crack, `seconds` into the run.
fn window_at(seconds: f64) -> Harness<'static, ForceLabApp> {
    let loaded = forcelab::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap();
    let mut s = Session::new(loaded).unwrap();
    s.playing = true;
    while s.main.sim.time_s() < seconds {
        s.advance(0.1, std::time::Duration::from_secs(60));
    }
    s.playing = false;
    let app = ForceLabApp::new(s, Automation::default(), false);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut ForceLabApp| app.window_ui(ui), app);
    h.run_steps(2);
    h
}

/// A point inside the first plot: under its header's "enlarge" button.
fn inside_first_plot(h: &Harness<'_, ForceLabApp>) -> egui::Pos2 {
    let button = h.get_all_by_label("enlarge").next().unwrap().rect();
    egui::pos2(button.left() - 150.0, button.bottom() + 90.0)
}

#[test]
fn hovering_a_plot_reads_every_line_at_that_time_in_every_plot() {
    let mut h = window_at(2.0);
    h.hover_at(inside_first_plot(&h));
    h.run_steps(3);
    let t = h.state().plots.hover_time_s.expect("the pointer's time");
    assert!(t > 0.0 && t < 2.0, "{t}");
    let readouts: Vec<String> = h.state().plots.readouts.iter().map(|(_, r)| r.clone()).collect();
    assert_eq!(readouts.len(), 3, "one readout per plot");
    let has = |a: &str, b: &str| readouts.iter().any(|r| r.contains(a) && r.contains(b));
    assert!(has("desired", "measured"), "the force plot's readout: {readouts:?}");
    assert!(
        has("error", "integral gamma S"),
        "linked: the error plot reads the same time: {readouts:?}"
    );
    assert!(has("real wall", "tip"), "and the position plot: {readouts:?}");
    assert!(
        readouts.iter().all(|r| r.starts_with(&format!("t = {t:.3} s:"))),
        "{readouts:?}"
    );
    h.remove_cursor();
    h.run_steps(2);
    assert_eq!(h.state().plots.hover_time_s, None);
}

#[test]
fn a_double_click_enlarges_a_plot_and_the_legend_switches_lines() {
    let mut h = window_at(1.0);
    let pos = inside_first_plot(&h);
    h.hover_at(pos);
    h.run_steps(1);
    // Both clicks in one frame (kittest's queue hands over one event a step, and its steps are
    // further apart than egui's double-click delay).
    for pressed in [true, false, true, false] {
        h.input_mut().events.push(egui::Event::PointerButton {
            pos,
            button: PointerButton::Primary,
            pressed,
            modifiers: Modifiers::NONE,
        });
    }
    h.run_steps(3);
    assert_eq!(h.state().plots.layout.enlarged, Some(Signal::Force));
    assert_eq!(
        h.get_all_by_label("all plots").count(),
        1,
        "one plot, with the way back"
    );
    h.key_press(Key::Escape);
    h.run_steps(4);
    assert_eq!(h.state().plots.layout.enlarged, None);
    // The legend is the header: a click hides a line, a second shows it again.
    h.get_by_label("-- measured").click();
    h.run_steps(4);
    assert!(h.state().plots.layout.hidden.contains("force/measured"));
    h.get_by_label("-- measured").click();
    h.run_steps(4);
    assert!(h.state().plots.layout.hidden.is_empty());
    // Signals are the user's choice: joint torques, one line per joint.
    h.get_by_label("joint torques").click();
    h.run_steps(4);
    assert!(h.state().plots.layout.shown.contains(&Signal::Torques));
    assert!(
        h.query_by_label("-- tau3").is_some(),
        "a line per joint of the 3-DOF arm"
    );
    assert!(h.query_by_label("-- tau4").is_none());
}

#[test]
fn undo_and_redo_from_the_keyboard_and_the_help_overlay() {
    let mut h = window_at(0.5);
    let b = Tunable::Gain(Axis::Force, Gain::B);
    h.state().session().queue(Action::Set(b, 300.0));
    h.run_steps(2);
    assert_eq!(b.value(&h.state().session().main.sim), Some(300.0));
    assert!(
        h.query_by_label_contains("controller.gains.force.b: 440.0000 -> 300.0000")
            .is_some(),
        "the changes list shows it with its time"
    );
    // One queued event per step (modifiers, press, release, modifiers), then the step that
    // applies the queued undo.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(6);
    assert_eq!(b.value(&h.state().session().main.sim), Some(440.0));
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run_steps(6);
    assert_eq!(b.value(&h.state().session().main.sim), Some(300.0));
    h.get_by_label("undo").click_accesskit();
    h.run_steps(5);
    assert_eq!(b.value(&h.state().session().main.sim), Some(440.0));
    assert!(h.query_by_label("Keyboard shortcuts").is_none());
    h.key_press(Key::F1);
    h.run_steps(4);
    assert!(h.query_by_label("Keyboard shortcuts").is_some(), "F1 opens the help");
    assert!(h.query_by_label("Ctrl+Z").is_some());
    h.key_press(Key::Escape);
    h.run_steps(4);
    assert!(h.query_by_label("Keyboard shortcuts").is_none(), "Esc closes it");
}

#[test]
fn a_saved_session_opens_again_to_the_same_state() {
    let dir = forcelab_tests::scratch_dir("gui-session");
    let path = dir.join("tuning.session.toml");
    let mut h = window_at(0.5);
    h.state().session().queue(Action::Set(Tunable::Gamma, 0.2));
    h.state().session().queue(Action::Branch);
    h.run_steps(1);
    {
        let app = h.state();
        let mut s = app.session();
        s.playing = true;
        s.advance(0.1, std::time::Duration::from_secs(60));
        s.playing = false;
    }
    h.state_mut().plots.layout.enlarged = Some(Signal::Error);
    h.state_mut().workflow.session_path = path.display().to_string();
    h.run_steps(1);
    h.get_by_label("save session").click_accesskit();
    h.run_steps(2);
    assert!(path.exists(), "{:?}", h.state().session().messages);
    let (trace, branch, overrides) = {
        let s = h.state().session();
        (
            s.main.sim.data.trace.clone(),
            s.branch.as_ref().unwrap().sim.data.trace.clone(),
            s.overrides.clone(),
        )
    };
    // Change everything, then open the session again.
    h.state().session().queue(Action::Set(Tunable::Gamma, 0.05));
    h.state().session().queue(Action::Reset);
    h.state_mut().plots.layout.enlarged = None;
    h.run_steps(2);
    h.get_by_label("open session").click_accesskit();
    h.run_steps(2);
    let s = h.state().session();
    assert!(
        s.messages.last().unwrap().contains("opened the session"),
        "{:?}",
        s.messages
    );
    assert_eq!(s.main.sim.data.trace, trace, "the main run, bit for bit");
    assert_eq!(s.branch.as_ref().unwrap().sim.data.trace, branch, "the branch too");
    assert_eq!(s.overrides, overrides);
    drop(s);
    assert_eq!(h.state().plots.layout.enlarged, Some(Signal::Error), "the layout");
    std::fs::copy(&path, dir.join("kept.session.toml")).unwrap();
    // A file that is not a session says so, and changes nothing.
    std::fs::write(&path, "format = 7\n").unwrap();
    h.get_by_label("open session").click_accesskit();
    h.run_steps(2);
    let s = h.state().session();
    assert!(
        s.messages.last().unwrap().contains("not a ForceLab session file"),
        "{:?}",
        s.messages
    );
    assert_eq!(s.main.sim.data.trace, trace);
}
