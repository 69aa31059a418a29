//! The GUI driven headless with egui_kittest: sliders moved through AccessKit reach the
//! simulation at the next step, the scenario picker switches scenarios, playback and keyboard
//! work, and the gains panel and the whole window (with the wgpu 3-D viewport, on the software
//! adapter) match their snapshots (tolerances in `forcelab_tests`' one helper).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use forcelab::gui::app::{Automation, ForceLabApp};
use forcelab::gui::session::Session;
use forcelab_tests::assert_snapshot;
use sim_core::tuning::{Axis, Gain, Tunable};

fn session(name: &str) -> Session {
    let loaded = forcelab::scenarios::load(std::path::Path::new(&format!("builtin:{name}"))).unwrap();
    Session::new(loaded).unwrap()
}

/// A file dropped on the window (the window opens its path).
#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        Err("not read: the window opens the path".to_string())
    }
}

/// The whole window without the GPU viewport (fast, and deterministic on any adapter).
fn window(name: &str) -> Harness<'static, ForceLabApp> {
    let app = ForceLabApp::new(session(name), Automation::default(), false);
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut ForceLabApp| app.window_ui(ui), app)
}

#[test]
fn a_slider_moved_through_accesskit_reaches_the_controller_at_the_next_step() {
    let mut h = window("paper-crack-integral");
    h.run_steps(2);
    h.get_by_role_and_label(Role::Slider, "force b (N s/m)")
        .set_value_accesskit(250.0);
    h.get_by_role_and_label(Role::Slider, "gamma (per sample)")
        .set_value_accesskit(0.15);
    h.run_steps(2);
    let s = h.state().session();
    let sim = &s.main.sim;
    assert_eq!(sim.params.control.gains.force.b, 250.0);
    assert_eq!(Tunable::Gamma.value(sim), Some(0.15));
    assert_eq!(s.overrides.get(&Tunable::Gain(Axis::Force, Gain::B)), Some(&250.0));
    // Slider moves set Params fields: the one model built at start is still the run's.
    assert_eq!(s.model_builds, 1);
    assert!(std::sync::Arc::ptr_eq(&s.model, &sim.model));
}

/// A scenario's gains above a slider's default range (the PUMA experiments' m = 50, k = 11844)
/// are shown, not clamped into the run.
#[test]
fn showing_a_slider_never_changes_the_scenarios_value() {
    let mut h = window("puma-polish-door-panel");
    h.run_steps(3);
    let g = h.state().session().main.sim.params.control.gains.force;
    assert_eq!((g.m, g.b, g.k), (50.0, 1571.0, 11844.0));
    assert!(h.state().session().overrides.is_empty());
    // And the sliders show them (egui draws a value outside the range at the range's end).
    for (label, want) in [("force m (kg)", 50.0), ("force k (N/m)", 11844.0)] {
        let shown = h
            .get_by_role_and_label(Role::Slider, label)
            .accesskit_node()
            .numeric_value();
        assert_eq!(shown, Some(want), "{label}");
    }
}

#[test]
fn the_scenario_picker_switches_scenarios() {
    let mut h = window("paper-crack-integral");
    h.run_steps(2);
    h.get_by_role_and_label(Role::ComboBox, "scenario").click();
    h.run_steps(2);
    h.get_by_label("paper-sinusoid").click();
    // The scenario is read and its model built on a thread; the window keeps drawing.
    let t0 = std::time::Instant::now();
    while h.state().session().base.scenario.name != "paper-sinusoid" {
        assert!(t0.elapsed().as_secs() < 60, "{:?}", h.state().session().messages);
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
    assert_eq!(h.state().session().base.scenario.name, "paper-sinusoid");
    assert_eq!(h.state().session().main.sim.data.state.time_s, 0.0);
}

#[test]
fn play_step_reset_buttons_and_keys() {
    let mut h = window("paper-crack-integral");
    h.run_steps(1);
    h.get_by_label("step").click();
    h.run_steps(2);
    let t1 = h.state().session().main.sim.data.state.time_s;
    assert!((t1 - 0.001).abs() < 1e-9, "one control step: {t1}");
    h.key_press(egui::Key::ArrowRight);
    h.run_steps(2);
    assert!((h.state().session().main.sim.data.state.time_s - 0.002).abs() < 1e-9);
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(h.state().session().playing);
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(!h.state().session().playing);
    h.key_press(egui::Key::R);
    h.run_steps(2);
    assert_eq!(h.state().session().main.sim.data.state.time_s, 0.0);
}

#[test]
fn the_gains_panel_matches_its_snapshot() {
    let mut app = ForceLabApp::new(session("paper-crack-integral"), Automation::default(), false);
    let mut h = Harness::builder()
        .with_size(egui::vec2(320.0, 560.0))
        .wgpu()
        .build_ui(move |ui| app.gains_ui(ui));
    h.run_steps(2);
    let image = h.render().unwrap();
    assert_snapshot("gui-gains-panel", &image);
}

/// The whole window at 1280x720 with the GPU viewport (kittest's wgpu renderer) on the
/// session `make` builds.
fn gpu_window(make: impl FnOnce() -> Session + 'static) -> Harness<'static, ForceLabApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .wgpu()
        .build_eframe(|cc| {
            let rs = cc.wgpu_render_state.as_ref().expect("kittest's wgpu renderer");
            forcelab::gui::viewport::ViewportResources::install(rs, 1);
            ForceLabApp::new(make(), Automation::default(), true)
        })
}

#[test]
fn the_window_with_its_3d_viewport_matches_its_snapshot() {
    let mut h = gpu_window(|| {
        let mut s = session("paper-crack-integral");
        s.playing = true;
        // Two seconds in: in contact, with a path and arrows to see.
        while s.main.sim.data.state.time_s < 2.0 {
            s.advance(0.1, std::time::Duration::from_secs(60));
        }
        s.playing = false;
        s
    });
    h.run_steps(3);
    h.state_mut().stability.wait();
    h.run_steps(2);
    let image = h.render().unwrap();
    // The viewport sits in the middle: it must show the scene, not the background only.
    let mut colours: Vec<[u8; 4]> = (300..900)
        .flat_map(|x| (120..400).map(move |y| (x, y)))
        .map(|(x, y)| image.get_pixel(x, y).0)
        .collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 100,
        "the 3-D viewport looks empty ({} colours)",
        colours.len()
    );
    assert_snapshot("gui-window", &image);
}

#[test]
fn export_buttons_write_the_recording_and_the_csv() {
    let dir = forcelab_tests::scratch_dir("gui-export");
    let mut h = window("paper-crack-integral");
    h.state().session().playing = true;
    for _ in 0..20 {
        h.state().session().advance(0.05, std::time::Duration::from_secs(5));
    }
    h.state().session().playing = false;
    let rrd = dir.join("run.rrd");
    let csv = dir.join("run.csv");
    h.state_mut().export.rrd = rrd.to_string_lossy().into_owned();
    h.state_mut().export.csv = csv.to_string_lossy().into_owned();
    h.run_steps(1);
    h.get_by_label("save .rrd").click_accesskit();
    h.get_by_label("save CSV").click_accesskit();
    h.run_steps(2);
    let rows = h.state().session().main.sim.data.trace.rows.len();
    assert!(rows >= 999, "{rows}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), rows + 1, "header + one line per control step");
    let size = std::fs::metadata(&rrd).unwrap().len();
    assert!(size > 10_000, "{size} bytes");
    assert!(
        h.state().session().messages.iter().any(|m| m.contains("wrote")),
        "{:?}",
        h.state().session().messages
    );
}

#[test]
fn the_controller_selector_switches_the_force_law() {
    let mut h = window("paper-crack-integral");
    h.run_steps(2);
    h.get_by_role_and_label(Role::ComboBox, "controller").click();
    h.run_steps(2);
    h.get_by_label("conventional impedance").click();
    h.run_steps(3);
    let s = h.state().session();
    assert!(matches!(
        s.main.sim.params.control.law,
        sim_core::control::ForceLaw::Conventional
    ));
    assert_eq!(s.main.sim.data.state.time_s, 0.0);
    assert_eq!(s.base.scenario.name, "paper-crack-integral");
}

/// A URDF dropped on the window is turned into the paper's crack scenario for that arm on a
/// thread (`scenario new`'s rules): the window keeps drawing frames meanwhile, shows that it is
/// working, and switches to the generated scenario when it is ready.
#[test]
fn a_dropped_urdf_becomes_a_generated_scenario_while_the_window_stays_live() {
    let mut h = window("paper-crack-integral");
    h.run_steps(2);
    let urdf = forcelab_tests::asset("puma560.urdf");
    h.input_mut().dropped_files.push(std::sync::Arc::new(Dropped(urdf)));
    h.run_steps(1);
    assert!(h.state().playback.pending.is_some(), "no generation started");
    let t0 = std::time::Instant::now();
    let mut frames = 0;
    while h.state().session().base.scenario.name != "puma560-crack" {
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(180),
            "no scenario after 180 s: {:?}",
            h.state().session().messages
        );
        h.run_steps(1);
        frames += 1;
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(frames > 3, "the window drew {frames} frames while generating");
    assert!(h.state().playback.pending.is_none());
    assert_eq!(h.state().session().main.sim.data.state.time_s, 0.0);
}

/// The Tune panel: tick gamma beside its slider, press Tune; the search runs on a thread while
/// the window stays live; when it finishes the slider moves to the best point and the untuned
/// run stays as the branch overlay.
#[test]
fn the_tune_button_finds_gains_and_apply_moves_the_sliders() {
    let mut h = window("paper-crack-integral");
    h.run_steps(2);
    h.get_by_label("tune controller.law.gamma").click_accesskit();
    h.run_steps(1);
    h.state_mut().gains.tune.max_points = 12;
    h.get_by_role_and_label(Role::Button, "Tune").click_accesskit();
    h.run_steps(1);
    assert!(h.state().gains.tune.running(), "{:?}", h.state().gains.tune.error);
    let t0 = std::time::Instant::now();
    while h.state().gains.tune.running() {
        assert!(t0.elapsed().as_secs() < 120, "the search did not finish");
        std::thread::sleep(std::time::Duration::from_millis(50));
        h.run_steps(1);
    }
    let result = h.state().gains.tune.result.clone().expect("a result");
    assert_eq!(result.values.len(), 1);
    let (t, gamma) = result.values[0];
    assert_eq!(t, Tunable::Gamma);
    assert!(result.points <= 12 && result.objective <= result.start_objective.unwrap());
    // The sliders moved when the search finished.
    h.run_steps(3);
    assert_eq!(Tunable::Gamma.value(&h.state().session().main.sim), Some(gamma));
    assert!(
        h.state().session().branch.is_some(),
        "the untuned run stays as the overlay"
    );
}

/// The window at 1280x720 on the door panel before play (issue 31's defects): the top bar on
/// one row, no readout where the run has no value yet (a stale pointer time included), the
/// camera framing the arm and the part so that the part is a usable size in the view.
#[test]
fn the_door_panel_window_before_play_fits_1280x720() {
    let mut h = gpu_window(|| session("puma-polish-door-panel"));
    h.run_steps(3);
    h.state_mut().stability.wait();
    // A pointer left over a plot at 1.123 s, while the run is at 0 s.
    h.state_mut().plots.hover_time_s = Some(1.123);
    h.run_steps(1);
    let readouts: Vec<String> = h.state().plots.readouts.iter().map(|(_, r)| r.clone()).collect();
    assert!(!readouts.is_empty());
    assert!(
        readouts.iter().all(String::is_empty),
        "readouts before play: {readouts:?}"
    );
    // The top bar: the scenario picker and the last control of the row on one line.
    let first = h.get_by_role_and_label(Role::ComboBox, "scenario").rect();
    let last = h.get_by_label("max").rect();
    assert!(
        (first.center().y - last.center().y).abs() < 6.0,
        "the top bar wraps: scenario at y {} and max at y {}",
        first.center().y,
        last.center().y
    );
    // The part (the surface mesh) spans a fair share of the viewport's width.
    let (part_lo, part_hi) = {
        let s = h.state().session();
        let stat = s.main.sim.scene_static();
        let mut lo = glam::Vec3::splat(f32::MAX);
        let mut hi = glam::Vec3::splat(f32::MIN);
        for p in &stat.surface.positions {
            lo = lo.min(p.as_vec3());
            hi = hi.max(p.as_vec3());
        }
        (lo, hi)
    };
    let (w, hgt) = (660, 375);
    let share_of_width = |camera: forcelab::render::camera::OrbitCamera| {
        let xs: Vec<f32> = (0..8)
            .filter_map(|i| {
                let c = glam::Vec3::new(
                    if i & 1 == 0 { part_lo.x } else { part_hi.x },
                    if i & 2 == 0 { part_lo.y } else { part_hi.y },
                    if i & 4 == 0 { part_lo.z } else { part_hi.z },
                );
                camera.project_px(c, w, hgt).map(|(x, _)| x)
            })
            .collect();
        let span = xs.iter().copied().fold(f32::MIN, f32::max) - xs.iter().copied().fold(f32::MAX, f32::min);
        span / w as f32
    };
    let share = share_of_width(h.state().camera);
    // The bounding sphere's framing, what the window opened with before.
    let sphere = {
        let s = h.state().session();
        share_of_width(forcelab::render::default_camera(
            &s.main.sim.scene_static(),
            &s.main.sim.scene_frame(),
        ))
    };
    eprintln!(
        "the door panel spans {:.1} % of the viewport's width ({:.1} % with the sphere's framing)",
        100.0 * share,
        100.0 * sphere
    );
    assert!(
        share > 1.1 * sphere,
        "the part spans {:.1} % of the viewport's width",
        100.0 * share
    );
    let image = h.render().unwrap();
    assert_snapshot("gui-door-panel-start", &image);
}

/// Drops the log at `path` on the window and steps until it is open (it is read on a thread).
fn drop_log(h: &mut Harness<'_, ForceLabApp>, path: std::path::PathBuf) {
    h.input_mut().dropped_files.push(std::sync::Arc::new(Dropped(path)));
    h.run_steps(1);
    wait_for_log(h);
}

/// Steps until the log being read is open.
fn wait_for_log(h: &mut Harness<'_, ForceLabApp>) {
    let t0 = std::time::Instant::now();
    while h.state().session().measured.is_none() {
        assert!(t0.elapsed().as_secs() < 60, "{:?}", h.state().session().messages);
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.run_steps(1);
    }
}

/// A log of the robot dropped on the window (here the trace of the scenario's own run, written
/// by `forcelab run --csv`): read on a thread, drawn in the plots as " (log)" lines, the measured
/// arm as the 3-D view's ghost; the Compare panel aligns it by the contact onsets and closes it.
#[test]
fn a_dropped_log_is_drawn_beside_the_run_with_the_measured_arm_as_a_ghost() {
    let dir = forcelab_tests::scratch_dir("gui-log");
    let (csv, rrd) = (dir.join("crack.csv"), dir.join("crack.rrd"));
    let run = forcelab_tests::forcelab(&[
        "run",
        "builtin:paper-crack-integral",
        "--csv",
        csv.to_str().unwrap(),
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    // Tall enough for the whole left panel (its Compare section below the gains) to be on screen.
    let app = ForceLabApp::new(session("paper-crack-integral"), Automation::default(), false);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 2400.0))
        .build_ui_state(|ui, app: &mut ForceLabApp| app.window_ui(ui), app);
    h.run_steps(2);
    drop_log(&mut h, csv);
    // The run has not touched yet: the log starts at t = 0.
    assert_eq!(h.state().session().measured.as_ref().unwrap().lag_s, 0.0);
    h.get_by_label("log: crack.csv (6000 samples)");
    // Its lines in the plots, read out at the scrubber's time.
    h.state_mut().playback.cursor_s = Some(0.5);
    h.run_steps(2);
    let readouts = h.state().plots.readouts.clone();
    let force = readouts
        .iter()
        .find(|(s, _)| *s == forcelab::gui::signals::Signal::Force)
        .unwrap();
    assert!(force.1.contains("measured (log)"), "{}", force.1);
    assert!(
        !force.1.contains("desired (log)"),
        "a log has no desired force: {}",
        force.1
    );
    // Run past the contact; the log is this run, so the ghost is the arm and align finds no lag.
    {
        let mut s = h.state().session();
        while s.main.sim.data.state.time_s < 1.5 {
            s.main.step();
        }
        // The history frame at about 1 s, and the log at that frame's time: the same angles.
        let frame = s.main.frame_at(1.0).unwrap();
        let ghost = s.measured.as_ref().unwrap().world_from_body_at(frame.time_s).unwrap();
        let arm = &frame.world_from_body;
        assert_eq!(ghost.len(), arm.len());
        for (g, a) in ghost.iter().zip(arm) {
            assert!((g.translation - a.translation).length() < 1e-9, "{g:?} {a:?}");
        }
        // Its clock moved by hand a quarter second off, for "align" to find it again.
        s.measured.as_mut().unwrap().set_lag(0.25);
    }
    h.state_mut().playback.cursor_s = None;
    h.run_steps(2);
    h.get_by_label("align").click();
    h.run_steps(2);
    let lag = h.state().session().measured.as_ref().unwrap().lag_s;
    assert!(lag.abs() < 1e-3, "lag {lag} s: {:?}", h.state().session().messages);
    h.get_by_label("close log").click();
    h.run_steps(2);
    assert!(h.state().session().measured.is_none());
    // The run's recording is the same log: dropped, it opens with the same samples.
    drop_log(&mut h, rrd);
    h.get_by_label("log: crack.rrd (6000 samples)");
}

/// File > Open log... opens a log as the file field and a drop do (its path typed into the open
/// window), and File > Close log closes it; Close log is greyed out while no log is open.
#[test]
fn the_file_menu_opens_and_closes_a_log() {
    let dir = forcelab_tests::scratch_dir("gui-menu");
    let csv = dir.join("crack.csv");
    let run = forcelab_tests::forcelab(&["run", "builtin:paper-crack-integral", "--csv", csv.to_str().unwrap()]);
    assert!(run.success, "{}", run.stderr);
    let app = ForceLabApp::new(session("paper-crack-integral"), Automation::default(), false);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 1000.0))
        .build_ui_state(|ui, app: &mut ForceLabApp| app.window_ui(ui), app);
    h.run_steps(2);
    h.get_by_label("File").click();
    h.run_steps(2);
    {
        use egui_kittest::kittest::NodeT as _;
        assert!(
            h.get_by_label("Close log").accesskit_node().is_disabled(),
            "no log is open"
        );
    }
    h.get_by_label("Open log...").click();
    h.run_steps(2);
    h.get_by_label("cancel");
    h.state_mut().menu.dialog.as_mut().unwrap().1 = csv.display().to_string();
    h.run_steps(1);
    h.get_by_label("open log").click();
    h.run_steps(1);
    assert!(h.state().menu.dialog.is_none());
    wait_for_log(&mut h);
    h.run_steps(2);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Close log").click();
    h.run_steps(2);
    assert!(h.state().session().measured.is_none());
}

/// The Compare panel's log options are the CLI's `--map` and `--wrench-frame`: a log whose time
/// column is named `stamp` opens with the map `time_s=stamp` typed in, and without it (or with a
/// map entry that is not CHANNEL=COLUMN) it is refused with the reason among the messages.
#[test]
fn the_log_options_map_a_logs_columns_as_the_cli_does() {
    let dir = forcelab_tests::scratch_dir("gui-log-map");
    let csv = dir.join("crack.csv");
    let run = forcelab_tests::forcelab(&["run", "builtin:paper-crack-integral", "--csv", csv.to_str().unwrap()]);
    assert!(run.success, "{}", run.stderr);
    let text = std::fs::read_to_string(&csv).unwrap();
    let stamped = dir.join("stamped.csv");
    std::fs::write(&stamped, text.replacen("time_s,", "stamp,", 1)).unwrap();
    let app = ForceLabApp::new(session("paper-crack-integral"), Automation::default(), false);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 2400.0))
        .build_ui_state(|ui, app: &mut ForceLabApp| app.window_ui(ui), app);
    h.run_steps(2);
    let drop = |h: &mut Harness<'_, ForceLabApp>, messages_before: usize| {
        h.input_mut()
            .dropped_files
            .push(std::sync::Arc::new(Dropped(stamped.clone())));
        h.run_steps(1);
        let t0 = std::time::Instant::now();
        while h.state().session().measured.is_none() && h.state().session().messages.len() == messages_before {
            assert!(t0.elapsed().as_secs() < 60);
            std::thread::sleep(std::time::Duration::from_millis(20));
            h.run_steps(1);
        }
    };
    let before = h.state().session().messages.len();
    drop(&mut h, before);
    assert!(h.state().session().measured.is_none());
    let last = h.state().session().messages.last().cloned().unwrap_or_default();
    assert!(last.contains("time_s"), "{last}");
    h.state().session().log_options.map = "time_s".into();
    let before = h.state().session().messages.len();
    drop(&mut h, before);
    let last = h.state().session().messages.last().cloned().unwrap_or_default();
    assert!(
        last.contains("not opened: log column map: \"time_s\": expected CHANNEL=COLUMN"),
        "{last}"
    );
    h.state().session().log_options.map = "time_s=stamp".into();
    let before = h.state().session().messages.len();
    drop(&mut h, before);
    let m = h.state().session().measured.as_ref().map(|m| m.log.len());
    assert_eq!(m, Some(6000), "{:?}", h.state().session().messages);
    h.get_by_label("how to read the next log");
}
