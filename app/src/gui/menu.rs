//! The window's menu bar: File > Open scenario..., Open log..., Close log. Each "Open" asks
//! for a path in a small window ("open scenario" / "open log", Enter, or "cancel") (the app has no native file dialog) and opens it as the file
//! field and a drop do: a scenario (or a URDF, for which one is generated) through
//! [`PlaybackPanel::open`], a log of the robot (`.csv`, `.mcap`, `.rrd`) beside the runs through
//! [`PlaybackPanel::open_log`], read with the Compare panel's log options.

use super::panels::PlaybackPanel;
use super::session::Session;

/// What the open window asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Opening {
    /// A scenario TOML (or builtin:NAME), or a URDF to generate one for.
    Scenario,
    /// A log of the robot.
    Log,
}

impl Opening {
    fn title(self) -> &'static str {
        match self {
            Self::Scenario => "Open scenario",
            Self::Log => "Open log",
        }
    }

    fn button(self) -> &'static str {
        match self {
            Self::Scenario => "open scenario",
            Self::Log => "open log",
        }
    }

    fn hint(self) -> &'static str {
        match self {
            Self::Scenario => "a scenario TOML, builtin:NAME, or a robot's URDF (a crack scenario is generated for it)",
            Self::Log => {
                "a log of the robot: a CSV, a ROS 2 bag (.mcap) or a ForceLab recording (.rrd), read with the Compare panel's log options"
            }
        }
    }
}

/// The menu bar's state: the open window, if one is up, and the path typed into it.
#[derive(Debug, Default)]
pub struct MenuBar {
    /// The open window: what it opens and the path so far.
    pub dialog: Option<(Opening, String)>,
}

impl MenuBar {
    /// The menu bar (in a top panel of its own) and the open window.
    pub fn menu_ui(&mut self, ui: &mut egui::Ui, playback: &mut PlaybackPanel, session: &mut Session) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open scenario...").clicked() {
                    self.dialog = Some((Opening::Scenario, String::new()));
                    ui.close();
                }
                if ui.button("Open log...").clicked() {
                    self.dialog = Some((Opening::Log, String::new()));
                    ui.close();
                }
                if ui
                    .add_enabled(session.measured.is_some(), egui::Button::new("Close log"))
                    .clicked()
                {
                    session.measured = None;
                    ui.close();
                }
            });
        });
        self.dialog_ui(ui.ctx(), playback, session);
    }

    /// The open window: a path field, "open" and "cancel".
    fn dialog_ui(&mut self, ctx: &egui::Context, playback: &mut PlaybackPanel, session: &mut Session) {
        let Some((opening, path)) = &mut self.dialog else {
            return;
        };
        let opening = *opening;
        let (mut open, mut cancel) = (false, false);
        egui::Window::new(opening.title())
            .collapsible(false)
            .resizable(false)
            .show(ctx, |ui| {
                ui.label(opening.hint());
                ui.horizontal(|ui| {
                    let label = ui.label("path");
                    let field = ui
                        .add(egui::TextEdit::singleline(path).desired_width(320.0))
                        .labelled_by(label.id);
                    open |= field.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                });
                ui.horizontal(|ui| {
                    open |= ui.button(opening.button()).clicked();
                    cancel = ui.button("cancel").clicked();
                });
            });
        if cancel {
            self.dialog = None;
        } else if open && !path.trim().is_empty() {
            let path = path.trim().to_string();
            self.dialog = None;
            match opening {
                Opening::Scenario => playback.open(ctx, session, &path),
                Opening::Log => playback.open_log(ctx, session, &path),
            }
        }
    }
}
