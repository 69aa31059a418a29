//! The export panel: the main run's recording (.rrd), its trace (CSV) and a screenshot (PNG),
//! each to a path the user edits.

use super::panel::{Panel, PanelContext};
use std::path::PathBuf;

use super::automation::request_screenshot;
use super::session::Session;

/// Export paths (edited in the export panel).
pub struct ExportState {
    /// Recording path.
    pub rrd: String,
    /// CSV path.
    pub csv: String,
    /// Screenshot path.
    pub png: String,
}

impl ExportState {
    fn save_rrd(&self, session: &Session) -> anyhow::Result<String> {
        let path = PathBuf::from(&self.rrd);
        let run = &session.main;
        let mut recorder = crate::record::Recorder::create(
            &path,
            crate::record::RrdCompression::Off,
            &run.sim,
            super::session::HISTORY_RATE_HZ,
            false,
        )?;
        for f in &run.history {
            recorder.push_frame(f);
        }
        recorder.finish(&run.sim)?;
        Ok(format!("wrote {}", path.display()))
    }
}

impl Panel for ExportState {
    /// Export buttons.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let session = &mut *cx.session;
        ui.heading("Export");
        let mut result: Option<anyhow::Result<String>> = None;
        ui.horizontal(|ui| {
            let label = ui.label("recording");
            ui.add(egui::TextEdit::singleline(&mut self.rrd).desired_width(150.0))
                .labelled_by(label.id);
            if ui.button("save .rrd").clicked() {
                result = Some(self.save_rrd(session));
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("trace CSV");
            ui.add(egui::TextEdit::singleline(&mut self.csv).desired_width(150.0))
                .labelled_by(label.id);
            if ui.button("save CSV").clicked() {
                let path = PathBuf::from(&self.csv);
                result = Some(
                    crate::export::write_csv(&session.main.sim, &path).map(|()| format!("wrote {}", path.display())),
                );
            }
        });
        ui.horizontal(|ui| {
            let label = ui.label("screenshot");
            ui.add(egui::TextEdit::singleline(&mut self.png).desired_width(150.0))
                .labelled_by(label.id);
            if ui.button("save PNG").clicked() {
                let path = PathBuf::from(&self.png);
                request_screenshot(ui.ctx(), path.clone(), None);
                result = Some(Ok(format!("screenshot requested: {}", path.display())));
            }
        });
        if let Some(r) = result {
            session.messages.push(match r {
                Ok(s) => s,
                Err(e) => format!("{e:#}"),
            });
        }
        for m in session.messages.iter().rev().take(4) {
            ui.weak(m);
        }
    }
}
