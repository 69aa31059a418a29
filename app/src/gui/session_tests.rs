//! The session's tests: queued actions, playing, comparison and branch, law switches.
use super::super::session_log::ChangeKind;
use super::*;
use sim_core::tuning::{Axis, Gain};

/// The crack scenario's session at t = 0 (also for the physics thread's tests).
pub(crate) fn session() -> Session {
    let loaded = crate::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap();
    Session::new(loaded).unwrap()
}

#[test]
fn queued_gains_reach_the_controller_only_at_the_step_boundary() {
    let mut s = session();
    let b = Tunable::Gain(Axis::Force, Gain::B);
    s.queue(Action::Set(b, 250.0));
    assert_eq!(b.value(&s.main.sim), Some(440.0), "not applied before the boundary");
    assert_eq!(s.shown_value(b), Some(250.0), "the UI shows the queued value");
    s.advance(0.0, Duration::from_millis(5));
    assert_eq!(b.value(&s.main.sim), Some(250.0));
    assert!(s.pending().is_empty());
}

#[test]
fn playing_advances_by_speed_and_budget_and_reset_replays_the_tuning() {
    let mut s = session();
    s.playing = true;
    s.speed = 2.0;
    s.advance(0.05, Duration::from_secs(5));
    assert!(
        (s.main.sim.data.state.time_s - 0.1).abs() < 1.5e-3,
        "{}",
        s.main.sim.data.state.time_s
    );
    assert!(s.main.history.len() >= 6);
    s.queue(Action::Set(Tunable::Gamma, 0.1));
    s.queue(Action::Reset);
    s.advance(0.0, Duration::from_millis(1));
    assert_eq!(s.main.sim.data.state.time_s, 0.0);
    assert_eq!(
        Tunable::Gamma.value(&s.main.sim),
        Some(0.1),
        "a reset keeps the tuned gamma"
    );
    // A tiny budget still makes progress but stops early.
    s.advance(0.1, Duration::ZERO);
    assert!(s.main.sim.data.state.time_s > 0.0 && s.main.sim.data.state.time_s < 0.1);
}

#[test]
fn compare_runs_in_lockstep_and_branch_keeps_the_old_gains() {
    let mut s = session();
    s.queue(Action::Compare(Some(Law::Conventional)));
    s.playing = true;
    s.advance(0.1, Duration::from_secs(5));
    let (_, cmp) = s.compare.as_ref().unwrap();
    assert_eq!(cmp.sim.data.state.time_s, s.main.sim.data.state.time_s);
    assert!(matches!(
        cmp.sim.params.control.law,
        sim_core::control::ForceLaw::Conventional
    ));
    s.queue(Action::Branch);
    s.queue(Action::Set(Tunable::Gamma, 0.0));
    s.advance(0.1, Duration::from_secs(5));
    let branch = s.branch.as_ref().unwrap();
    assert_eq!(Tunable::Gamma.value(&branch.sim), Some(0.3));
    assert_eq!(Tunable::Gamma.value(&s.main.sim), Some(0.0));
    assert_eq!(branch.sim.data.state.time_s, s.main.sim.data.state.time_s);
}

/// Before Params, switching the force law loaded a re-serialised scenario and dropped
/// every tuned value; a slider move rebuilt nothing only by luck of the code path.
#[test]
fn switching_the_law_keeps_every_tuned_value_and_sliders_never_rebuild_the_model() {
    let mut s = session();
    let b = Tunable::Gain(Axis::Force, Gain::B);
    let model = Arc::clone(&s.model);
    for (t, v) in [
        (b, 300.0),
        (Tunable::Gamma, 0.25),
        (Tunable::Stiffness, 6e4),
        (Tunable::Alpha, 1.5),
    ] {
        s.queue(Action::Set(t, v));
    }
    s.playing = true;
    s.advance(0.05, Duration::from_secs(5));
    assert_eq!(s.model_builds, 1, "slider moves build no model");
    assert!(
        Arc::ptr_eq(&model, &s.main.sim.model),
        "the run still uses the first model"
    );
    s.queue(Action::SetLaw(Law::Conventional));
    s.advance(0.0, Duration::ZERO);
    assert_eq!(s.law, Law::Conventional);
    assert_eq!(s.main.sim.params.control.law, sim_core::control::ForceLaw::Conventional);
    assert_eq!(b.value(&s.main.sim), Some(300.0));
    assert_eq!(Tunable::Stiffness.value(&s.main.sim), Some(6e4));
    assert_eq!(Tunable::Alpha.value(&s.main.sim), Some(1.5));
    assert_eq!(s.main.sim.time_s(), 0.0, "a law switch starts again");
    // Back to the integral: the tuned gamma returns, not the scenario's 0.3.
    s.queue(Action::SetLaw(Law::Integral));
    s.queue(Action::SetLaw(Law::NoIntegral));
    s.queue(Action::SetLaw(Law::Integral));
    s.advance(0.0, Duration::ZERO);
    assert_eq!(Tunable::Gamma.value(&s.main.sim), Some(0.25));
    assert_eq!(b.value(&s.main.sim), Some(300.0));
    assert_eq!(s.model_builds, 1, "law switches build no model");
    assert!(Arc::ptr_eq(&model, &s.main.sim.model));
    // The control rate is the model's: changing it builds one, and keeps the tuned values.
    s.queue(Action::Set(Tunable::ControlRate, 2000.0));
    s.advance(0.0, Duration::ZERO);
    assert_eq!(s.model_builds, 2);
    assert_eq!(s.main.sim.model.controller.dt_secs, 1.0 / 2000.0);
    assert_eq!(b.value(&s.main.sim), Some(300.0));
}

/// `gui --set` takes the names of `run --set`: a run parameter becomes a tuned value, a
/// model field rebuilds the scenario; the trace equals `Simulation::with_overrides`'.
#[test]
fn set_overrides_give_the_trace_of_run_set() {
    let mut s = session();
    let set = vec![
        ("controller.law.gamma".to_string(), 0.2),
        ("controller.gains.force.b".to_string(), 350.0),
        ("task.path.start_time_s".to_string(), 0.5),
    ];
    s.set_overrides(&set).unwrap();
    assert_eq!(s.overrides.get(&Tunable::Gamma), Some(&0.2));
    assert_eq!(s.base.scenario.task.path.start_time_s, 0.5);
    let mut run = sim_core::tuning::run_with_overrides(
        &crate::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap(),
        &set,
    )
    .unwrap();
    s.playing = true;
    while s.main.sim.time_s() < 0.8 {
        s.advance(0.1, Duration::from_secs(5));
    }
    while run.time_s() < s.main.sim.time_s() {
        run.step().unwrap();
    }
    assert_eq!(run.data.trace, s.main.sim.data.trace);
    assert!(s.set_overrides(&[("controller.gamma".into(), -1.0)]).is_err());
}

#[test]
fn a_rejected_value_is_a_message_not_a_crash() {
    let mut s = session();
    s.queue(Action::Set(Tunable::Stiffness, -5.0));
    s.advance(0.0, Duration::ZERO);
    assert!(
        s.messages.last().unwrap().contains("environment.stiffness"),
        "{:?}",
        s.messages
    );
}

#[test]
fn divergence_stops_with_when_and_why() {
    let mut s = session();
    // gamma far beyond its bound makes the force loop unstable.
    s.queue(Action::Set(Tunable::Gamma, 2.0));
    s.queue(Action::Set(Tunable::Gain(Axis::Force, Gain::B), 10.0));
    s.playing = true;
    for _ in 0..200 {
        s.advance(0.1, Duration::from_secs(5));
    }
    assert!(!s.playing);
    let e = s.main.error.as_deref().unwrap_or("");
    assert!(e.contains("t ="), "{e}");
}

#[test]
fn undo_and_redo_restore_the_values_and_every_change_is_listed_with_its_time() {
    let mut s = session();
    let b = Tunable::Gain(Axis::Force, Gain::B);
    s.playing = true;
    s.advance(0.1, Duration::from_secs(5));
    s.queue(Action::Set(b, 300.0));
    s.advance(0.1, Duration::from_secs(5));
    s.queue(Action::Set(Tunable::Gamma, 0.1));
    s.advance(0.0, Duration::ZERO);
    assert!(s.log.can_undo() && !s.log.can_redo());
    s.queue(Action::Undo);
    s.advance(0.0, Duration::ZERO);
    assert_eq!(
        Tunable::Gamma.value(&s.main.sim),
        Some(0.3),
        "gamma back to the scenario's"
    );
    s.queue(Action::Undo);
    s.advance(0.0, Duration::ZERO);
    assert_eq!(b.value(&s.main.sim), Some(440.0));
    assert!(!s.log.can_undo() && s.log.can_redo());
    s.queue(Action::Redo);
    s.advance(0.0, Duration::ZERO);
    assert_eq!(b.value(&s.main.sim), Some(300.0));
    let kinds: Vec<(String, ChangeKind)> = s.log.changes.iter().map(|c| (c.name.clone(), c.kind)).collect();
    assert_eq!(
        kinds,
        [
            ("controller.gains.force.b".to_string(), ChangeKind::Set),
            ("controller.law.gamma".to_string(), ChangeKind::Set),
            ("controller.law.gamma".to_string(), ChangeKind::Undo),
            ("controller.gains.force.b".to_string(), ChangeKind::Undo),
            ("controller.gains.force.b".to_string(), ChangeKind::Redo),
        ]
    );
    assert!(
        (s.log.changes[0].time_s - 0.1).abs() < 1.5e-3,
        "{}",
        s.log.changes[0].time_s
    );
    assert!((s.log.changes[1].time_s - 0.2).abs() < 1.5e-3);
    // A new change after an undo drops what could be redone.
    s.queue(Action::Undo);
    s.queue(Action::Set(Tunable::Gamma, 0.2));
    s.advance(0.0, Duration::ZERO);
    assert!(!s.log.can_redo());
}

/// A saved session reopens to the same state: the same traces bit for bit (main and branch),
/// the same tuned values, controller, comparison and changes list.
#[test]
fn a_saved_session_reopens_to_the_same_runs() {
    let mut s = session();
    s.queue(Action::Compare(Some(Law::Conventional)));
    s.queue(Action::Set(Tunable::Stiffness, 5e4));
    s.playing = true;
    s.advance(0.1, Duration::from_secs(5));
    s.queue(Action::Set(Tunable::Gamma, 0.2));
    s.advance(0.1, Duration::from_secs(5));
    s.queue(Action::Branch);
    s.queue(Action::Set(Tunable::Gain(Axis::Force, Gain::B), 300.0));
    s.advance(0.1, Duration::from_secs(5));
    s.queue(Action::Undo);
    s.advance(0.05, Duration::from_secs(5));
    let text = toml::to_string(&s.to_file()).unwrap();
    let file: super::super::session_file::SessionFile = toml::from_str(&text).unwrap();
    let r = Session::from_file(&file).unwrap();
    assert_eq!(r.main.sim.data.trace, s.main.sim.data.trace);
    assert_eq!(
        r.branch.as_ref().unwrap().sim.data.trace,
        s.branch.as_ref().unwrap().sim.data.trace
    );
    assert_eq!(
        r.compare.as_ref().unwrap().1.sim.data.trace,
        s.compare.as_ref().unwrap().1.sim.data.trace
    );
    assert_eq!(r.overrides, s.overrides);
    assert_eq!(r.law, s.law);
    assert_eq!(r.log.changes, s.log.changes);
    assert!(!r.playing, "a reopened session is paused");
    // A broken file says what is wrong.
    let mut bad = file.clone();
    bad.events[0].replayed = super::super::session_log::Replayed::Set {
        name: "no.such.gain".into(),
        value: 1.0,
    };
    let e = format!("{:#}", Session::from_file(&bad).err().unwrap());
    assert!(e.contains("unknown parameter \"no.such.gain\""), "{e}");
}

#[test]
fn save_as_scenario_writes_the_tuned_values_and_says_what_changed() {
    let mut s = session();
    s.queue(Action::Set(Tunable::Gamma, 0.2));
    s.queue(Action::Set(Tunable::Gain(Axis::Force, Gain::B), 300.0));
    s.advance(0.0, Duration::ZERO);
    let text = super::super::session_file::tuned_scenario_text(&s).unwrap();
    assert!(text.contains("#   controller.law.gamma: 0.3 -> 0.2"), "{text}");
    assert!(text.contains("#   controller.gains.force.b: 440 -> 300"), "{text}");
    let loaded = sim_core::scenario::load_str(&text, "tuned.toml", &s.base.base_dir).unwrap();
    let sim = Simulation::new(loaded).unwrap();
    assert_eq!(Tunable::Gamma.value(&sim), Some(0.2));
    assert_eq!(Tunable::Gain(Axis::Force, Gain::B).value(&sim), Some(300.0));
}

/// A scenario on a URDF whose inertia the loader repaired (the UR5e's link 2 made unphysical):
/// the session says so among its messages, as the CLI prints it.
#[test]
fn a_repaired_inertia_is_among_the_messages() {
    let dir = std::env::temp_dir().join(format!("forcelab-gui-inertia-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = include_str!("../../../assets/ur5e.urdf").replace(
        r#"<inertia ixx="0.0145044" ixy="0" ixz="0" iyy="0.1285418875""#,
        r#"<inertia ixx="0.0145044" ixy="0" ixz="0" iyy="0.01""#,
    );
    std::fs::write(dir.join("vendor.urdf"), urdf).unwrap();
    let text = include_str!("../../../assets/scenarios/ur5e-crack-integral.toml")
        .replace(r#"urdf = "builtin:ur5e""#, r#"urdf = "vendor.urdf""#);
    let loaded = sim_core::scenario::load_str(&text, "vendor.toml", &dir).unwrap();
    let s = Session::new(loaded).unwrap();
    assert!(
        s.messages
            .iter()
            .any(|m| m.starts_with("warning: ") && m.contains("link 'link2'")),
        "{:?}",
        s.messages
    );
    // A shipped arm has none.
    assert!(session().messages.is_empty());
}
