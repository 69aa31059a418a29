//! The signals a plot can show (`Signal`) and the lines each draws from a trace (`PlotLine`),
//! with their colours.

use egui::Color32;
use serde::{Deserialize, Serialize};
use sim_core::trace::{Trace, TraceRow};

pub(super) const BLUE: Color32 = Color32::from_rgb(31, 119, 180);
pub(super) const RED: Color32 = Color32::from_rgb(214, 39, 40);
pub(super) const GREEN: Color32 = Color32::from_rgb(44, 160, 44);
pub(super) const GREY: Color32 = Color32::from_rgb(110, 110, 110);
pub(super) const ORANGE: Color32 = Color32::from_rgb(255, 127, 14);
pub(super) const PURPLE: Color32 = Color32::from_rgb(148, 103, 189);
/// A log's lines (the measured force and tool position): near black.
pub(super) const LOG: Color32 = Color32::from_rgb(30, 30, 30);
/// One colour per joint.
pub(super) const JOINTS: [Color32; 8] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
    Color32::from_rgb(23, 190, 207),
];

/// What a plot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Signal {
    /// Desired and measured force.
    Force,
    /// The force error and the integral term gamma S.
    Error,
    /// The tip along the force axis, the real and the estimated wall.
    Position,
    /// Joint torques.
    Torques,
    /// The TDE estimate of the unknown dynamics against the true value, per joint.
    Tde,
    /// Manipulability.
    Manipulability,
    /// Joint positions.
    Joints,
}

impl Signal {
    /// Every signal, in menu order.
    pub const ALL: [Signal; 7] = [
        Signal::Force,
        Signal::Error,
        Signal::Position,
        Signal::Torques,
        Signal::Tde,
        Signal::Manipulability,
        Signal::Joints,
    ];

    /// The plot's title.
    pub fn title(self) -> &'static str {
        match self {
            Signal::Force => "force",
            Signal::Error => "force error",
            Signal::Position => "position",
            Signal::Torques => "joint torques",
            Signal::Tde => "TDE estimate vs true",
            Signal::Manipulability => "manipulability",
            Signal::Joints => "joint positions",
        }
    }

    pub(super) fn y_label(self) -> &'static str {
        match self {
            Signal::Force => "force (N)",
            Signal::Error => "f_d - f, gamma S (N)",
            Signal::Position => "along the force axis (m)",
            Signal::Torques | Signal::Tde => "N m",
            Signal::Manipulability => "m^3",
            Signal::Joints => "rad (m for a slider)",
        }
    }

    /// The lines of this plot for a trace of `dof` joints.
    pub fn lines(self, dof: usize) -> Vec<PlotLine> {
        let row = |name: &str, c: Color32, f: fn(&TraceRow) -> f64| PlotLine {
            name: name.to_string(),
            colour: c,
            dashed: false,
            main_only: false,
            measured: false,
            value: Box::new(move |t: &Trace, k: usize| f(&t.rows[k])),
        };
        let joint = |j: usize, prefix: &str, dashed: bool, pick: fn(&Trace, usize, usize) -> f64| PlotLine {
            name: format!("{prefix}{}", j + 1),
            colour: JOINTS[j % JOINTS.len()],
            dashed,
            main_only: false,
            measured: false,
            value: Box::new(move |t: &Trace, k: usize| pick(t, k, j)),
        };
        match self {
            Signal::Force => vec![
                PlotLine {
                    dashed: true,
                    ..row("desired", RED, |r| r.force_desired_n)
                },
                PlotLine {
                    measured: true,
                    ..row("measured", BLUE, |r| r.force_n)
                },
            ],
            Signal::Error => ERROR_PLOT_SERIES.iter().map(|(n, c, f)| row(n, *c, *f)).collect(),
            Signal::Position => vec![
                PlotLine {
                    main_only: true,
                    ..row("real wall", GREY, |r| r.wall_depth_m)
                },
                PlotLine {
                    main_only: true,
                    dashed: true,
                    ..row("estimated wall", GREY, |r| r.wall_estimate_m)
                },
                PlotLine {
                    measured: true,
                    ..row("tip", BLUE, |r| r.tip_force_axis_m)
                },
            ],
            Signal::Torques => (0..dof)
                .map(|j| PlotLine {
                    measured: true,
                    ..joint(j, "tau", false, |t, k, j| t.joints(k).tau_n_m[j])
                })
                .collect(),
            Signal::Tde => (0..dof)
                .flat_map(|j| {
                    [
                        joint(j, "w_hat", false, |t, k, j| t.joints(k).w_hat_n_m[j]),
                        joint(j, "w_true", true, |t, k, j| t.joints(k).w_true_n_m[j]),
                    ]
                })
                .collect(),
            Signal::Manipulability => vec![row("manipulability", PURPLE, |r| r.manipulability_m3)],
            Signal::Joints => (0..dof)
                .map(|j| PlotLine {
                    measured: true,
                    ..joint(j, "q", false, |t, k, j| t.joints(k).q_rad[j])
                })
                .collect(),
        }
    }
}

/// The value a line takes at row k of a trace.
pub type RowValue = Box<dyn Fn(&Trace, usize) -> f64>;

/// A plotted line: its name, colour, style and the value it takes from row k of a trace.
pub struct PlotLine {
    /// Name (the legend's and the readout's).
    pub name: String,
    /// Colour.
    pub colour: Color32,
    /// Dashed (a reference: desired, estimated, true).
    pub dashed: bool,
    /// Drawn for the main run only (the walls).
    pub main_only: bool,
    /// A log of the robot has it (drawn for a log beside the runs): the measured force, the
    /// tool's position, the joints' torques and angles.
    pub measured: bool,
    /// The value at row k.
    pub value: RowValue,
}

/// A line of the row fields: its name, colour and the value it takes from a row.
pub type PlotSeries = (&'static str, Color32, fn(&TraceRow) -> f64);

/// The lines of the error plot, both in N.
pub const ERROR_PLOT_SERIES: [PlotSeries; 2] = [
    ("error", GREEN, |r| r.force_desired_n - r.force_n),
    ("integral gamma S", PURPLE, |r| r.integral_n),
];
