//! How the GUI reads the next log it opens: `forcelab fit` and `compare`'s `--map`,
//! `--wrench-frame`, `--joint-topic` and `--wrench-topic`, as text fields of the Compare panel,
//! read when a log is opened (a bad entry is refused then, by name, and nothing is opened).

use sim_core::measured::LogOptions;

/// The fields as typed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogOptionsText {
    /// `CHANNEL=COLUMN` entries, separated by commas or spaces (`time_s=stamp, q_elbow=pos_2`).
    pub map: String,
    /// The link the force sensor is fixed to (empty: the robot's base frame).
    pub wrench_frame: String,
    /// A bag's JointState topic (empty: the one topic of that type).
    pub joint_topic: String,
    /// A bag's WrenchStamped topic (empty: the one topic of that type).
    pub wrench_topic: String,
}

impl LogOptionsText {
    /// The reader's options, or what is wrong with an entry (named as the CLI names it).
    pub fn options(&self) -> Result<LogOptions, String> {
        let map = self
            .map
            .split([',', ' '])
            .filter(|e| !e.trim().is_empty())
            .map(|e| crate::args::parse_map(e.trim()).map_err(|m| format!("log column map: {m}")))
            .collect::<Result<Vec<_>, _>>()?;
        let some = |t: &str| Some(t.trim().to_string()).filter(|t| !t.is_empty());
        Ok(LogOptions {
            map,
            wrench_frame: some(&self.wrench_frame),
            joint_topic: some(&self.joint_topic),
            wrench_topic: some(&self.wrench_topic),
        })
    }

    /// The fields, folded away until wanted.
    pub fn options_ui(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("how to read the next log")
            .id_salt("log options")
            .show(ui, |ui| {
                let field = |ui: &mut egui::Ui, label: &str, text: &mut String, hint: &str| {
                    ui.horizontal(|ui| {
                        ui.label(label);
                        ui.add(egui::TextEdit::singleline(text).hint_text(hint))
                            .on_hover_text(hint);
                    });
                };
                field(
                    ui,
                    "column map",
                    &mut self.map,
                    "CHANNEL=COLUMN, ... (time_s=stamp, q_elbow=pos_2)",
                );
                field(
                    ui,
                    "wrench frame",
                    &mut self.wrench_frame,
                    "the sensor's link (empty: the base frame)",
                );
                field(
                    ui,
                    "joint topic",
                    &mut self.joint_topic,
                    "a bag's JointState topic (empty: the only one)",
                );
                field(
                    ui,
                    "wrench topic",
                    &mut self.wrench_topic,
                    "a bag's WrenchStamped topic (empty: the only one)",
                );
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_become_the_readers_options_and_a_bad_entry_is_named() {
        let text = LogOptionsText {
            map: "time_s=stamp, q_elbow=pos_2 force_z_n=fz".into(),
            wrench_frame: " tool0 ".into(),
            ..LogOptionsText::default()
        };
        let o = text.options().unwrap();
        assert_eq!(
            o.map,
            [("time_s", "stamp"), ("q_elbow", "pos_2"), ("force_z_n", "fz")]
                .map(|(a, b)| (a.to_string(), b.to_string()))
        );
        assert_eq!(o.wrench_frame.as_deref(), Some("tool0"));
        assert_eq!(o.joint_topic, None);
        assert_eq!(LogOptionsText::default().options().unwrap(), LogOptions::default());
        let bad = LogOptionsText {
            map: "time_s".into(),
            ..LogOptionsText::default()
        };
        assert!(
            bad.options()
                .unwrap_err()
                .contains("log column map: \"time_s\": expected CHANNEL=COLUMN")
        );
    }
}
