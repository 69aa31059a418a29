//! Live plots (egui_plot) with a shared time axis and cursor. Which signals are plotted is the
//! user's choice (force, error and integral term, position against the real and estimated
//! wall, joint torques, the TDE estimate against the true value, manipulability, joint
//! positions); each plot's header is its legend (outside the data), where every line can be
//! switched off; hovering shows the value of every line at the pointer's time, in every plot;
//! double-click (or "enlarge") gives one plot the whole panel; parameter changes are marked.
//! Long histories are decimated to min/max pairs of row chunks, extended incrementally as rows
//! arrive (`decimation.rs`), so a frame's cost does not grow with the history and peaks stay.

use std::collections::BTreeSet;

use egui::{Color32, RichText};
use egui_plot::{GridInput, GridMark, Line, LineStyle, Plot, PlotPoints, VLine};
use serde::{Deserialize, Serialize};
use sim_core::trace::{Trace, TraceRow};

use super::panel::{Panel, PanelContext};
use super::session::Law;

/// One run to draw: its trace, a name suffix and a line style.
pub struct Series<'a> {
    /// The trace.
    pub trace: &'a Trace,
    /// Appended to every line's name ("" for the main run).
    pub suffix: &'a str,
    /// Solid, dashed or dotted.
    pub style: LineStyle,
    /// Dim colours (comparison and branch runs).
    pub dim: bool,
    /// Which run this is (changes when the run is replaced: a reset, a new branch), so that
    /// the decimation summaries kept for it are dropped.
    pub run_id: u64,
    /// A log of the robot: only the lines a log has, the force and position in their own
    /// colour.
    pub log: bool,
}

impl Series<'_> {
    /// Whether this series draws `line`.
    fn draws(&self, line: &PlotLine) -> bool {
        (self.suffix.is_empty() || !line.main_only) && (!self.log || line.measured)
    }

    /// The colour of `line` in this series on a plot of `signal`.
    fn colour(&self, line: &PlotLine, signal: Signal) -> Color32 {
        if self.log && !matches!(signal, Signal::Torques | Signal::Joints) {
            LOG
        } else {
            colour(line.colour, self.dim)
        }
    }
}

fn colour(base: Color32, dim: bool) -> Color32 {
    if dim { base.gamma_multiply(0.55) } else { base }
}

pub use super::signals::{ERROR_PLOT_SERIES, PlotLine, PlotSeries, RowValue, Signal};
use super::signals::{GREY, LOG, ORANGE};

/// What the plots panel shows: saved with a session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlotLayout {
    /// The plots, in order.
    pub shown: Vec<Signal>,
    /// The plot that has the whole panel (double-click), if any.
    pub enlarged: Option<Signal>,
    /// Lines switched off, as "plot title/line name".
    pub hidden: BTreeSet<String>,
}

impl Default for PlotLayout {
    fn default() -> Self {
        Self {
            shown: vec![Signal::Force, Signal::Error, Signal::Position],
            enlarged: None,
            hidden: BTreeSet::new(),
        }
    }
}

/// The plots panel's state.
#[derive(Default)]
pub struct PlotsPanel {
    /// What is shown.
    pub layout: PlotLayout,
    /// The time under the pointer in any plot (the last frame's), s.
    pub hover_time_s: Option<f64>,
    /// Each shown plot's readout line of the last frame (title, text).
    pub readouts: Vec<(Signal, String)>,
    /// Decimation summaries by plot, line and run, extended as the runs grow.
    caches: std::collections::HashMap<(Signal, String, u64), super::decimation::LineCache>,
    /// The cache keys of the lines drawn this frame.
    drawn: BTreeSet<(Signal, String, u64)>,
}

/// The closest two grid lines may be, points (egui_plot draws them down to 8, faintly).
const GRID_MIN_POINTS: f32 = 24.0;
/// About how far apart the time axis's labels are, points.
const LABEL_POINTS: f32 = 80.0;

/// Time-axis marks at 1, 2 and 5 times a power of ten, about 80 px apart: the labelled ones
/// only. Each mark is a grid line across the plot, and on a software rasterizer every thin
/// line costs far more than its pixels (four faint minor lines between labels cost about 5 %
/// of the frame, measured in BENCHMARKS.md).
fn time_marks(input: GridInput) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    // base_step_size is the data span of the grid's minimum spacing (GRID_MIN_POINTS).
    let nice = |min: f64| -> f64 {
        let p = 10f64.powf(min.max(1e-9).log10().floor());
        [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * p)
            .find(|s| *s >= min)
            .unwrap_or(10.0 * p)
    };
    let step = nice(input.base_step_size * f64::from(LABEL_POINTS / GRID_MIN_POINTS));
    // Inside the bounds only: egui_plot places a label for a mark outside them at the far edge.
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    if last - first > 2000 {
        return Vec::new();
    }
    (first..=last)
        .map(|i| GridMark {
            value: i as f64 * step,
            step_size: step,
        })
        .collect()
}

/// A time-axis label with as many decimals as its step needs (0.5 s steps: "1.5", not "2").
fn time_label(value_s: f64, step_s: f64) -> String {
    let decimals = (-step_s.log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{:.*}", decimals, value_s + 0.0)
}

/// The plot's frame: linked time axes and cursors, the time marks, axis labels, no fill.
fn plot_frame(signal: Signal, width: f32, height: f32) -> Plot<'static> {
    let group = egui::Id::NULL.with("forcelab plots");
    Plot::new(signal.title())
        .width(width)
        .height(height)
        .link_cursor(group, [true, false])
        .link_axis(group, [true, false])
        .x_grid_spacer(time_marks)
        // No value lines closer than GRID_MIN_POINTS: the same saving as the time
        // axis's (see `time_marks`).
        .grid_spacing(GRID_MIN_POINTS..=300.0)
        .x_axis_formatter(|mark, _| time_label(mark.value, mark.step_size))
        .x_axis_label("time (s)")
        .y_axis_label(signal.y_label())
        .allow_double_click_reset(false)
        // The time axis starts at 0 and spans at least the first second, also before play
        // (an empty plot would otherwise pick an arbitrary range).
        .include_x(0.0)
        .include_x(1.0)
        // The frame without a fill (drawn below): on a software rasterizer every filled
        // pixel costs, and the plot's own fill is only a shade off the panel's.
        .show_background(false)
}

/// The row at (or just before) `time_s`.
fn row_at(rows: &[TraceRow], time_s: f64) -> Option<usize> {
    let (first, last) = (rows.first()?, rows.last()?);
    // One control period past the last row is "now" (the state after its step); beyond that, or
    // before the first row, the run has no value.
    let period = if rows.len() > 1 {
        (last.time_s - first.time_s) / (rows.len() - 1) as f64
    } else {
        0.0
    };
    if time_s < first.time_s - 1e-9 || time_s > last.time_s + period + 1e-9 {
        return None;
    }
    Some(rows.partition_point(|r| r.time_s <= time_s).saturating_sub(1))
}

impl PlotsPanel {
    /// The plot chooser (a row of toggles).
    fn signals_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label("plots:");
            for s in Signal::ALL {
                let mut on = self.layout.shown.contains(&s);
                if ui.checkbox(&mut on, s.title()).changed() {
                    if on {
                        self.layout.shown.push(s);
                        self.layout.shown.sort();
                    } else {
                        self.layout.shown.retain(|x| *x != s);
                        if self.layout.enlarged == Some(s) {
                            self.layout.enlarged = None;
                        }
                    }
                }
            }
        });
    }

    /// The plots of `runs`: in a grid that fills the panel (one plot when enlarged). `cursor_s`
    /// is the scrubber's time; `markers` the parameter changes of the current runs (time, label).
    fn plots_of(&mut self, ui: &mut egui::Ui, runs: &[Series<'_>], cursor_s: Option<f64>, markers: &[(f64, String)]) {
        self.signals_ui(ui);
        let shown: Vec<Signal> = match self.layout.enlarged {
            Some(s) if self.layout.shown.contains(&s) => vec![s],
            _ => self.layout.shown.clone(),
        };
        if shown.is_empty() {
            ui.weak("no plot chosen");
            return;
        }
        let avail = ui.available_size();
        let columns = if avail.x > 1500.0 {
            4
        } else if avail.x > 900.0 {
            3
        } else {
            2
        }
        .min(shown.len());
        let rows = shown.len().div_ceil(columns);
        let spacing = ui.spacing().item_spacing;
        let width = (avail.x - spacing.x * (columns as f32 - 1.0)) / columns as f32;
        // Each plot's header (title and legend) and readout take about two lines.
        let header = 2.0 * ui.text_style_height(&egui::TextStyle::Body) + 3.0 * spacing.y;
        let height = ((avail.y - spacing.y * (rows as f32 - 1.0)) / rows as f32 - header).max(60.0);
        let mut hover = None;
        self.readouts.clear();
        egui::Grid::new("plots grid")
            .num_columns(columns)
            .spacing(spacing)
            .show(ui, |ui| {
                for (i, signal) in shown.iter().enumerate() {
                    ui.vertical(|ui| {
                        ui.set_width(width);
                        if let Some(t) = self.plot_ui(ui, *signal, runs, (width, height), cursor_s, markers) {
                            hover = Some(t);
                        }
                    });
                    if (i + 1) % columns == 0 {
                        ui.end_row();
                    }
                }
            });
        self.hover_time_s = hover;
        // Summaries of lines not drawn this frame (hidden, another run) are dropped.
        let drawn = std::mem::take(&mut self.drawn);
        self.caches.retain(|k, _| drawn.contains(k));
    }

    /// One plot with its header; returns the time under the pointer when it is hovered.
    fn plot_ui(
        &mut self,
        ui: &mut egui::Ui,
        signal: Signal,
        runs: &[Series<'_>],
        (width, height): (f32, f32),
        cursor_s: Option<f64>,
        markers: &[(f64, String)],
    ) -> Option<f64> {
        let dof = runs.first().map_or(0, |r| r.trace.dof);
        let lines = signal.lines(dof);
        let key = |l: &PlotLine| format!("{}/{}", signal.title(), l.name);
        self.header_ui(ui, signal, &lines);
        let readout = self.readout(signal, runs, &lines, cursor_s);
        ui.add(egui::Label::new(RichText::new(&readout).small()).truncate());
        self.readouts.push((signal, readout));
        let buckets = (width.max(50.0) as usize).min(2000);
        let response = plot_frame(signal, width, height).show(ui, |p| {
            for s in runs {
                for l in lines.iter().filter(|l| !self.layout.hidden.contains(&key(l))) {
                    if !s.draws(l) {
                        continue;
                    }
                    let style = if l.dashed { LineStyle::dashed_loose() } else { s.style };
                    let key = (signal, l.name.clone(), s.run_id);
                    self.drawn.insert(key.clone());
                    let cache = self.caches.entry(key).or_default();
                    let points = cache.points(&s.trace.rows, buckets, |k| (l.value)(s.trace, k));
                    p.line(
                        Line::new(format!("{}{}", l.name, s.suffix), PlotPoints::new(points))
                            .color(s.colour(l, signal))
                            .style(style),
                    );
                }
            }
            for (t, label) in markers {
                p.vline(VLine::new(label.clone(), *t).color(GREY.gamma_multiply(0.6)).width(1.0));
            }
            if let Some(t) = cursor_s {
                p.vline(VLine::new("cursor", t).color(ORANGE).width(1.5));
            }
            if let Some(t) = self.hover_time_s {
                p.vline(VLine::new("pointer", t).color(GREY).width(1.0));
            }
            p.response()
                .hovered()
                .then(|| p.pointer_coordinate().map(|c| c.x))
                .flatten()
        });
        ui.painter().rect_stroke(
            response.response.rect,
            2,
            ui.visuals().widgets.noninteractive.bg_stroke,
            egui::StrokeKind::Inside,
        );
        if response.response.double_clicked() {
            self.toggle_enlarged(signal);
        }
        response.inner
    }

    /// The plot's header: its title, a toggle per line, and the enlarge button.
    fn header_ui(&mut self, ui: &mut egui::Ui, signal: Signal, lines: &[PlotLine]) {
        let key = |l: &PlotLine| format!("{}/{}", signal.title(), l.name);
        ui.horizontal_wrapped(|ui| {
            ui.strong(signal.title());
            for l in lines {
                let on = !self.layout.hidden.contains(&key(l));
                let text = RichText::new(if l.dashed {
                    format!("- - {}", l.name)
                } else {
                    format!("-- {}", l.name)
                })
                .color(if on { l.colour } else { GREY });
                if ui
                    .selectable_label(on, text)
                    .on_hover_text("show or hide this line")
                    .clicked()
                    && !self.layout.hidden.remove(&key(l))
                {
                    self.layout.hidden.insert(key(l));
                }
            }
            let enlarged = self.layout.enlarged == Some(signal);
            if ui
                .small_button(if enlarged { "all plots" } else { "enlarge" })
                .on_hover_text("or double-click the plot")
                .clicked()
            {
                self.toggle_enlarged(signal);
            }
        });
    }

    /// The readout: every shown line's value at the hovered time (or the scrubber's, or now).
    fn readout(&self, signal: Signal, runs: &[Series<'_>], lines: &[PlotLine], cursor_s: Option<f64>) -> String {
        let key = |l: &PlotLine| format!("{}/{}", signal.title(), l.name);
        let readout_t = self.hover_time_s.or(cursor_s);
        let mut readout = String::new();
        // Only where a run has a value (not before play, not past the run's time).
        if let Some(t) = readout_t.filter(|t| runs.iter().any(|s| row_at(&s.trace.rows, *t).is_some())) {
            readout = format!("t = {t:.3} s:");
            for s in runs {
                let Some(k) = row_at(&s.trace.rows, t) else { continue };
                for l in lines.iter().filter(|l| !self.layout.hidden.contains(&key(l))) {
                    if !s.draws(l) {
                        continue;
                    }
                    // Rounded first, so that a tiny negative value reads 0, not -0.0000.
                    let v = ((l.value)(s.trace, k) * 1e4).round() / 1e4 + 0.0;
                    readout.push_str(&format!("  {}{} {v:.4}", l.name, s.suffix));
                }
            }
        }
        readout
    }

    /// Shows `signal` alone, or all plots again where it already is.
    fn toggle_enlarged(&mut self, signal: Signal) {
        self.layout.enlarged = if self.layout.enlarged == Some(signal) {
            None
        } else {
            Some(signal)
        };
    }
}

impl Panel for PlotsPanel {
    /// The plot chooser, then the chosen plots of the main run, the comparison and the branch,
    /// with the parameter changes of the current runs as markers.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let s = &*cx.session;
        let mut runs = vec![Series {
            trace: &s.main.sim.data.trace,
            suffix: "",
            style: LineStyle::Solid,
            dim: false,
            run_id: 3 * s.generation,
            log: false,
        }];
        if let Some((kind, run)) = &s.compare {
            runs.push(Series {
                trace: &run.sim.data.trace,
                suffix: match kind {
                    Law::Conventional => " (conventional)",
                    Law::NoIntegral => " (no integral)",
                    Law::Integral => " (integral)",
                },
                style: LineStyle::dashed_dense(),
                dim: true,
                run_id: 3 * s.generation + 1,
                log: false,
            });
        }
        if let Some(run) = &s.branch {
            runs.push(Series {
                trace: &run.sim.data.trace,
                suffix: " (branch)",
                style: LineStyle::dotted_dense(),
                dim: true,
                // A new branch replaces the run at another time.
                run_id: 3 * (s.generation ^ s.branch_time_s.to_bits()) + 2,
                log: false,
            });
        }
        if let Some(m) = &s.measured {
            runs.push(Series {
                trace: &m.trace,
                suffix: " (log)",
                style: LineStyle::Solid,
                dim: false,
                // Apart from the runs' ids (those are multiples of 3 plus 0..2).
                run_id: u64::MAX - m.revision,
                log: true,
            });
        }
        let markers: Vec<(f64, String)> = s
            .log
            .changes
            .iter()
            .filter(|c| c.generation == s.generation)
            .map(|c| (c.time_s, format!("{} -> {}", c.name, c.to)))
            .collect();
        self.plots_of(ui, &runs, cx.cursor_s, &markers);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_plot_shows_the_integral_term() {
        let row = TraceRow {
            force_desired_n: 20.0,
            force_n: 18.5,
            integral_n: 3.25,
            ..TraceRow::default()
        };
        let values: Vec<(&str, f64)> = ERROR_PLOT_SERIES.iter().map(|(n, _, v)| (*n, v(&row))).collect();
        assert_eq!(values, [("error", 1.5), ("integral gamma S", 3.25)]);
    }

    #[test]
    fn time_marks_are_one_two_five_steps_about_eighty_points_apart() {
        // 60 s over 600 points: egui_plot passes the span of GRID_MIN_POINTS points.
        let s_per_point = 0.1;
        let marks = time_marks(GridInput {
            bounds: (0.0, 60.0),
            base_step_size: f64::from(GRID_MIN_POINTS) * s_per_point,
        });
        assert!(
            marks.iter().all(|m| m.step_size == 10.0),
            "labelled marks only: {marks:?}"
        );
        let values: Vec<f64> = marks.iter().map(|m| m.value).collect();
        assert_eq!(values, [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        // 100 points apart: the first 1-2-5 step at or above 80.
        assert!((80.0..200.0).contains(&(10.0 / s_per_point)));
        // Zoomed in: 2 s over 600 points: 80 points are 0.27 s, the step 0.5 s (150 points).
        let marks = time_marks(GridInput {
            bounds: (0.0, 2.0),
            base_step_size: f64::from(GRID_MIN_POINTS) * 2.0 / 600.0,
        });
        assert_eq!(marks[1].value, 0.5, "{marks:?}");
    }

    #[test]
    fn time_labels_carry_the_decimals_of_their_step() {
        assert_eq!(time_label(1.5, 0.5), "1.5");
        assert_eq!(time_label(10.0, 5.0), "10");
        assert_eq!(time_label(0.25, 0.05), "0.25");
        assert_eq!(time_label(-0.0, 1.0), "0");
    }

    #[test]
    fn every_signal_has_lines_for_a_six_joint_trace() {
        let mut trace = Trace::new(6);
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        trace.push(TraceRow::default(), &v, &v, &v, &v);
        for s in Signal::ALL {
            let lines = s.lines(6);
            assert!(!lines.is_empty(), "{s:?}");
            for l in &lines {
                assert!((l.value)(&trace, 0).is_finite());
            }
        }
        assert_eq!(Signal::Tde.lines(6).len(), 12, "estimate and true value per joint");
    }
}
