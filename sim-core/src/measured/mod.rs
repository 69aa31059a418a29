//! Measured logs: what the user's robot recorded (the joint angles, optionally their rates and
//! the commanded torques, and the wrist sensor's force) over time, read and checked sample by
//! sample into the model's joint order. `forcelab fit` fits the simulation to one.
//!
//! A log is a CSV with a header, one row per sample ([`csv`]): `time_s`; per joint (the URDF's
//! joint names, in `q` order) `q_<joint>`, optionally `qd_<joint>` and `tau_<joint>`; the force
//! on the tool `force_x_n`, `force_y_n`, `force_z_n` (optionally `torque_x_nm`, ...), in the
//! robot's base frame unless the sensor's link is given. Other column names through a map
//! (`--map NAME=COLUMN`). A ForceLab trace (`forcelab run --csv`) is a log too: its
//! `q_<index>_rad` and `tau_<index>_n_m` columns are the joints in order.
//!
//! A ROS 2 bag in MCAP ([`mcap`]): its joint states and wrenches, joined on their header stamps
//! (or, where a stream's stamps are all zero, on when the bag recorded them) and resampled onto
//! one even grid.
//!
//! Bad input is refused with the file, the line and what was expected: a missing column, a
//! value that is not a finite number, a time that does not increase, a joint the URDF does not
//! have.

pub mod csv;
pub mod mcap;

use thiserror::Error;

/// Where the log's force and moment are expressed.
#[derive(Clone, Debug, PartialEq)]
pub enum WrenchFrame {
    /// The robot's base frame (the model's world).
    Base,
    /// The axes of this link (the one the sensor is fixed to).
    Link(String),
}

/// A log of the robot, by channel, in the model's joint order.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasuredLog {
    /// Where it came from (the file), for messages and the fitted scenario's comment.
    pub source: String,
    /// The joints, as the model names them, in `q` order.
    pub joint_names: Vec<String>,
    /// Sample times, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Joint angles per joint then sample, rad (m for a prismatic joint).
    pub q: Vec<Vec<f64>>,
    /// Joint rates per joint then sample, rad/s, if the log has them.
    pub qd: Option<Vec<Vec<f64>>>,
    /// Commanded joint torques per joint then sample, N m (N), if the log has them.
    pub tau: Option<Vec<Vec<f64>>>,
    /// The measured force on the tool per axis then sample, N, in [`Self::wrench_frame`].
    pub force_n: [Vec<f64>; 3],
    /// The measured moment per axis then sample, N m, if the log has it.
    pub torque_nm: Option<[Vec<f64>; 3]>,
    /// The axes of the force and moment.
    pub wrench_frame: WrenchFrame,
    /// Choices made in reading it that a user should know of (e.g. a bag whose messages carry
    /// no header stamps, timed by when they were recorded); empty for most logs.
    pub notes: Vec<String>,
}

impl MeasuredLog {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether the log has no samples (a read log always has at least two).
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The mean sample period, s.
    pub fn mean_period_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) if self.len() > 1 => (b - a) / (self.len() - 1) as f64,
            _ => f64::NAN,
        }
    }

    /// The joint angles of sample `k`, in `q` order.
    pub fn q_at(&self, k: usize, out: &mut [f64]) {
        for (o, column) in out.iter_mut().zip(&self.q) {
            *o = column[k];
        }
    }
}

/// How to read a log: column names that differ from the convention, and the sensor's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogOptions {
    /// `(channel, column)`: the log's `column` holds `channel` (`time_s`, `q_<joint>`,
    /// `force_x_n`, ...).
    pub map: Vec<(String, String)>,
    /// The link the sensor is fixed to (its axes are the wrench's); None: the base frame (for
    /// a bag: the wrench messages' `header.frame_id`).
    pub wrench_frame: Option<String>,
    /// A bag's `sensor_msgs/msg/JointState` topic (None: the one topic of that type).
    pub joint_topic: Option<String>,
    /// A bag's `geometry_msgs/msg/WrenchStamped` topic (None: the one topic of that type).
    pub wrench_topic: Option<String>,
}

/// A log that cannot be read, with where and what was expected.
#[derive(Debug, Error, PartialEq)]
pub enum LogError {
    /// The file could not be read.
    #[error("{file}: cannot read the log: {message}")]
    Io {
        /// The file.
        file: String,
        /// The system's reason.
        message: String,
    },
    /// A line of the file is wrong (line 1 is the header).
    #[error("{file}:{line}: {message}")]
    Line {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A `--map` entry or the sensor's link is wrong.
    #[error("{file}: {option}: {message}")]
    Option {
        /// The file.
        file: String,
        /// The option as given.
        option: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The log is readable but too short to use.
    #[error("{file}: {message}")]
    TooShort {
        /// The file.
        file: String,
        /// What was expected.
        message: String,
    },
}

/// Reads the log at `path` for a model with `joint_names` (in `q` order), by its extension: a
/// CSV (`.csv`, `.txt`) or a ROS 2 bag (`.mcap`); anything else is refused naming the formats
/// read.
pub fn read_log(path: &std::path::Path, joint_names: &[String], options: &LogOptions) -> Result<MeasuredLog, LogError> {
    let file = path.display().to_string();
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match extension.as_str() {
        "csv" | "txt" => {
            let f = std::fs::File::open(path).map_err(|e| LogError::Io {
                file: file.clone(),
                message: e.to_string(),
            })?;
            csv::read(std::io::BufReader::new(f), &file, joint_names, options)
        }
        "mcap" => {
            let bytes = std::fs::read(path).map_err(|e| LogError::Io {
                file: file.clone(),
                message: e.to_string(),
            })?;
            mcap::read(&bytes, &file, joint_names, options)
        }
        "rrd" => Err(LogError::Option {
            file,
            option: "the log's format".into(),
            message: "a Rerun recording (.rrd) is read by the forcelab binary (`forcelab fit`, `forcelab compare`, the GUI), not by this reader; give its trace (`forcelab run --csv`) here".into(),
        }),
        other => Err(LogError::Option {
            file,
            option: "the log's format".into(),
            message: format!(
                "a log ending in .{other} is not read; expected a CSV (.csv) with the columns docs/fitting.md lists, a ROS 2 bag in MCAP (.mcap), or (by the forcelab binary) a ForceLab recording (.rrd)"
            ),
        }),
    }
}
