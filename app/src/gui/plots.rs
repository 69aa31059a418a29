//! Live plots (egui_plot) with a shared time cursor: desired vs measured force, the force error
//! with the integral term gamma S that counters it, tip position against the real and
//! estimated wall. Long histories are decimated to a min/max
//! pair per horizontal pixel bucket, so a minute at 1 kHz stays cheap and keeps its peaks.

use egui::Color32;
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints, VLine};
use sim_core::trace::TraceRow;

/// At most `2 * buckets` points of `value(row)` against time: each bucket keeps its minimum and
/// maximum, in time order. Fewer rows than that are returned as they are.
pub fn decimate(rows: &[TraceRow], buckets: usize, value: impl Fn(&TraceRow) -> f64) -> Vec<[f64; 2]> {
    let buckets = buckets.max(1);
    if rows.len() <= 2 * buckets {
        return rows.iter().map(|r| [r.time_s, value(r)]).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    let per = rows.len().div_ceil(buckets);
    for chunk in rows.chunks(per) {
        let (mut lo, mut hi) = (&chunk[0], &chunk[0]);
        for r in chunk {
            if value(r) < value(lo) {
                lo = r;
            }
            if value(r) > value(hi) {
                hi = r;
            }
        }
        let (a, b) = if lo.time_s <= hi.time_s { (lo, hi) } else { (hi, lo) };
        out.push([a.time_s, value(a)]);
        if !std::ptr::eq(a, b) {
            out.push([b.time_s, value(b)]);
        }
    }
    out
}

/// One run to draw: its rows, a name suffix and a line style.
pub struct Series<'a> {
    /// The trace.
    pub rows: &'a [TraceRow],
    /// Appended to every line's name ("" for the main run).
    pub suffix: &'a str,
    /// Solid, dashed or dotted.
    pub style: LineStyle,
    /// Dim colours (comparison and branch runs).
    pub dim: bool,
}

fn colour(base: Color32, dim: bool) -> Color32 {
    if dim { base.gamma_multiply(0.55) } else { base }
}

const BLUE: Color32 = Color32::from_rgb(31, 119, 180);
const RED: Color32 = Color32::from_rgb(214, 39, 40);
const GREEN: Color32 = Color32::from_rgb(44, 160, 44);
const GREY: Color32 = Color32::from_rgb(110, 110, 110);
const ORANGE: Color32 = Color32::from_rgb(255, 127, 14);
const PURPLE: Color32 = Color32::from_rgb(148, 103, 189);

/// A plotted line: its name, colour and the value it takes from a row.
pub type PlotSeries = (&'static str, Color32, fn(&TraceRow) -> f64);

/// The lines of the error plot, both in N.
pub const ERROR_PLOT_SERIES: [PlotSeries; 2] = [
    ("error", GREEN, |r| r.force_desired_n - r.force_n),
    ("integral gamma S", PURPLE, |r| r.integral_n),
];

/// Draws the three plots side by side; `cursor_s` is the shared time cursor.
pub fn plots_ui(ui: &mut egui::Ui, runs: &[Series<'_>], cursor_s: Option<f64>) {
    let group = egui::Id::NULL.with("forcelab plots");
    let width = ui.available_width() / 3.0 - 8.0;
    let height = ui.available_height().max(80.0);
    let buckets = (width.max(50.0) as usize).min(2000);
    let cursor = |plot_ui: &mut egui_plot::PlotUi<'_>| {
        if let Some(t) = cursor_s {
            plot_ui.vline(VLine::new("cursor", t).color(ORANGE).width(1.5));
        }
    };
    ui.horizontal(|ui| {
        let plot = |id: &str, y_label: &str| {
            Plot::new(id)
                .width(width)
                .height(height)
                .legend(Legend::default())
                .link_cursor(group, [true, false])
                .link_axis(group, [true, false])
                .x_axis_label("time (s)")
                .y_axis_label(y_label.to_string())
        };
        plot("force", "force (N)").show(ui, |p| {
            for s in runs {
                let name = |n: &str| format!("{n}{}", s.suffix);
                p.line(
                    Line::new(
                        name("desired"),
                        PlotPoints::new(decimate(s.rows, buckets, |r| r.force_desired_n)),
                    )
                    .color(colour(RED, s.dim))
                    .style(LineStyle::dashed_loose()),
                );
                p.line(
                    Line::new(
                        name("measured"),
                        PlotPoints::new(decimate(s.rows, buckets, |r| r.force_n)),
                    )
                    .color(colour(BLUE, s.dim))
                    .style(s.style),
                );
            }
            cursor(p);
        });
        plot("force error", "f_d - f, gamma S (N)").show(ui, |p| {
            for s in runs {
                for (name, base, value) in ERROR_PLOT_SERIES {
                    p.line(
                        Line::new(
                            format!("{name}{}", s.suffix),
                            PlotPoints::new(decimate(s.rows, buckets, value)),
                        )
                        .color(colour(base, s.dim))
                        .style(s.style),
                    );
                }
            }
            cursor(p);
        });
        plot("position", "along the force axis (m)").show(ui, |p| {
            for s in runs {
                let name = |n: &str| format!("{n}{}", s.suffix);
                if s.suffix.is_empty() {
                    p.line(
                        Line::new(
                            "real wall",
                            PlotPoints::new(decimate(s.rows, buckets, |r| r.wall_depth_m)),
                        )
                        .color(GREY),
                    );
                    p.line(
                        Line::new(
                            "estimated wall",
                            PlotPoints::new(decimate(s.rows, buckets, |r| r.wall_estimate_m)),
                        )
                        .color(GREY)
                        .style(LineStyle::dashed_loose()),
                    );
                }
                p.line(
                    Line::new(
                        name("tip"),
                        PlotPoints::new(decimate(s.rows, buckets, |r| r.tip_force_axis_m)),
                    )
                    .color(colour(BLUE, s.dim))
                    .style(s.style),
                );
            }
            cursor(p);
        });
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> Vec<TraceRow> {
        (0..n)
            .map(|i| TraceRow {
                time_s: i as f64 * 1e-3,
                force_n: if i == 777 { 99.0 } else { (i as f64 * 0.01).sin() },
                ..TraceRow::default()
            })
            .collect()
    }

    #[test]
    fn decimation_bounds_points_keeps_peaks_and_order() {
        let r = rows(60_000);
        let d = decimate(&r, 500, |r| r.force_n);
        assert!(d.len() <= 1000, "{}", d.len());
        assert!(d.iter().any(|p| p[1] == 99.0), "the spike survives");
        assert!(d.windows(2).all(|w| w[0][0] <= w[1][0]), "time order");
        let small = rows(10);
        assert_eq!(decimate(&small, 500, |r| r.force_n).len(), 10);
    }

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
}
