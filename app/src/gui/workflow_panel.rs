//! The tuning session's workflow: the changes list with undo and redo, saving and opening a
//! session, "save as scenario", and the keyboard shortcuts with their help overlay (F1 or ?).

use super::panel::{Panel, PanelContext};
use std::path::{Path, PathBuf};

use anyhow::Context;
use egui::{Event, Key, KeyboardShortcut, Modifiers};

use super::plots::PlotLayout;
use super::session::{Action, Session};
use super::session_file::{SessionFile, read_session_file, tuned_scenario_text, write_session_file};
use super::session_log::ChangeKind;

/// The keyboard shortcuts, as the help overlay lists them.
pub const SHORTCUTS: [(&str, &str); 11] = [
    ("Space", "play / pause"),
    ("Right arrow", "one control step (pauses)"),
    ("R", "reset to t = 0 (keeps the tuned values)"),
    ("F", "frame the arm and the part in the 3-D view"),
    ("Ctrl+Z", "undo the last parameter change"),
    ("Ctrl+Shift+Z or Ctrl+Y", "redo"),
    ("Ctrl+S", "save the session (the path in Session)"),
    ("Ctrl+O", "open the session at that path"),
    ("Double-click a plot", "enlarge it / back to all plots"),
    ("Esc", "close this help, or back to all plots"),
    ("F1 or ?", "this help"),
];

/// The workflow panel's state.
pub struct WorkflowPanel {
    /// Where "save session" writes and "open session" reads.
    pub session_path: String,
    /// Where "save as scenario" writes.
    pub scenario_path: String,
    /// The help overlay is open.
    pub help_open: bool,
    /// What the last frame's buttons asked of the app (save, open, ...), for it to take.
    request: Option<Request>,
}

impl WorkflowPanel {
    /// Paths named after the scenario.
    pub fn new(scenario_name: &str) -> Self {
        Self {
            session_path: format!("{scenario_name}.session.toml"),
            scenario_path: format!("{scenario_name}-tuned.toml"),
            help_open: false,
            request: None,
        }
    }

    /// What the panel's buttons asked for in the last frame (once).
    pub fn take_request(&mut self) -> Option<Request> {
        self.request.take()
    }
}

/// What the user asked of the workflow panel this frame (the app does it: it owns the layout).
#[derive(Debug, PartialEq)]
pub enum Request {
    /// Save the session to the path.
    Save(PathBuf),
    /// Open the session at the path.
    Open(PathBuf),
}

/// The session with the plots' layout, as a file.
pub fn session_file(s: &Session, layout: &PlotLayout) -> anyhow::Result<SessionFile> {
    let mut file = s.to_file();
    file.layout = toml::Table::try_from(layout).context("the plots' layout")?;
    Ok(file)
}

/// Writes the session and the layout to `path`.
pub fn save_session(s: &Session, layout: &PlotLayout, path: &Path) -> anyhow::Result<()> {
    write_session_file(path, &session_file(s, layout)?)
}

/// Reads a session and its layout from `path`, replaying its runs.
pub fn open_session(path: &Path) -> anyhow::Result<(Session, PlotLayout)> {
    let file = read_session_file(path)?;
    let session =
        Session::from_file(&file).with_context(|| format!("{}: cannot reopen the session", path.display()))?;
    let layout = if file.layout.is_empty() {
        PlotLayout::default()
    } else {
        file.layout
            .try_into()
            .with_context(|| format!("{}: layout: not a plots layout", path.display()))?
    };
    Ok((session, layout))
}

impl WorkflowPanel {
    /// The keyboard shortcuts of the workflow (undo, redo, save, open, help).
    pub fn shortcuts(&mut self, ctx: &egui::Context, s: &mut Session) -> Option<Request> {
        let mut request = None;
        ctx.input_mut(|i| {
            // Ctrl+Z and Ctrl+Shift+Z told apart by the event's own modifiers (egui's shortcut
            // matching ignores an extra Shift, and the modifier state may have changed since).
            let mut undo = None;
            i.events.retain(|e| match e {
                Event::Key {
                    key: Key::Z,
                    pressed: true,
                    modifiers,
                    ..
                } if modifiers.command || modifiers.ctrl => {
                    undo = Some(!modifiers.shift);
                    false
                }
                _ => true,
            });
            if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Y)) {
                undo = Some(false);
            }
            match undo {
                Some(true) => s.queue(Action::Undo),
                Some(false) => s.queue(Action::Redo),
                None => {}
            }
            if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S)) {
                request = Some(Request::Save(PathBuf::from(&self.session_path)));
            }
            if i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::O)) {
                request = Some(Request::Open(PathBuf::from(&self.session_path)));
            }
        });
        if !ctx.egui_wants_keyboard_input() {
            let (f1, question, esc) = ctx.input(|i| {
                (
                    i.key_pressed(Key::F1),
                    i.events.iter().any(|e| matches!(e, egui::Event::Text(t) if t == "?")),
                    i.key_pressed(Key::Escape),
                )
            });
            if f1 || question {
                self.help_open = !self.help_open;
            } else if esc {
                self.help_open = false;
            }
        }
        request
    }

    /// The help overlay, when open.
    pub fn help_ui(&mut self, ctx: &egui::Context) {
        let mut open = self.help_open;
        egui::Window::new("Keyboard shortcuts")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| {
                egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                    for (keys, what) in SHORTCUTS {
                        ui.strong(keys);
                        ui.label(what);
                        ui.end_row();
                    }
                });
            });
        self.help_open &= open;
    }
}

impl Panel for WorkflowPanel {
    /// Undo and redo, the changes list, and the session's files.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let s = &mut *cx.session;
        let mut request = None;
        ui.heading("Changes");
        ui.horizontal(|ui| {
            if ui
                .add_enabled(s.log.can_undo(), egui::Button::new("undo"))
                .on_hover_text("Ctrl+Z")
                .clicked()
            {
                s.queue(Action::Undo);
            }
            if ui
                .add_enabled(s.log.can_redo(), egui::Button::new("redo"))
                .on_hover_text("Ctrl+Shift+Z")
                .clicked()
            {
                s.queue(Action::Redo);
            }
            if ui.button("?").on_hover_text("keyboard shortcuts (F1)").clicked() {
                self.help_open = !self.help_open;
            }
        });
        if s.log.changes.is_empty() {
            ui.weak("no parameter changed yet");
        }
        egui::ScrollArea::vertical()
            .id_salt("changes list")
            .max_height(120.0)
            .stick_to_bottom(true)
            .show(ui, |ui| {
                for c in &s.log.changes {
                    let from = c.from.map_or("-".to_string(), |f| format!("{f:.4}"));
                    let what = match c.kind {
                        ChangeKind::Set => "",
                        ChangeKind::Undo => " (undo)",
                        ChangeKind::Redo => " (redo)",
                    };
                    let line = format!("t = {:.3} s  {}: {from} -> {:.4}{what}", c.time_s, c.name, c.to);
                    if c.generation == s.generation {
                        ui.small(line);
                    } else {
                        ui.label(egui::RichText::new(line).small().weak());
                    }
                }
            });
        ui.separator();
        ui.heading("Session");
        ui.horizontal(|ui| {
            let label = ui.label("file");
            ui.add(egui::TextEdit::singleline(&mut self.session_path).desired_width(150.0))
                .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            if ui.button("save session").on_hover_text("Ctrl+S").clicked() {
                request = Some(Request::Save(PathBuf::from(&self.session_path)));
            }
            if ui.button("open session").on_hover_text("Ctrl+O").clicked() {
                request = Some(Request::Open(PathBuf::from(&self.session_path)));
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("scenario");
            ui.add(egui::TextEdit::singleline(&mut self.scenario_path).desired_width(150.0))
                .labelled_by(label.id);
            if ui
                .button("save as scenario")
                .on_hover_text("the scenario with the current values, commented with what changed")
                .clicked()
            {
                let path = PathBuf::from(&self.scenario_path);
                let result = tuned_scenario_text(s)
                    .and_then(|text| crate::export::write_atomic(&path, text.as_bytes()))
                    .map(|()| format!("wrote {}", path.display()));
                s.messages.push(result.unwrap_or_else(|e| format!("{e:#}")));
            }
        });
        self.request = request;
    }
}
