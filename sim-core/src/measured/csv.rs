//! A log as CSV: a header naming the channels, then one row of numbers per sample, read line by
//! line (a long log is never held as text).

use std::collections::HashMap;
use std::io::BufRead;

use super::{LogError, LogOptions, MeasuredLog, WrenchFrame};

const FORCE: [&str; 3] = ["force_x_n", "force_y_n", "force_z_n"];
const TORQUE: [&str; 3] = ["torque_x_nm", "torque_y_nm", "torque_z_nm"];

/// Which column holds each channel.
struct Layout {
    time: usize,
    q: Vec<usize>,
    qd: Option<Vec<usize>>,
    tau: Option<Vec<usize>>,
    force: [usize; 3],
    torque: Option<[usize; 3]>,
    width: usize,
}

/// Reads a CSV log from `reader` (`file` names it in errors) for the joints `joint_names`.
pub fn read(
    reader: impl BufRead,
    file: &str,
    joint_names: &[String],
    options: &LogOptions,
) -> Result<MeasuredLog, LogError> {
    let mut lines = reader.lines();
    let header = match lines.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => return Err(io(file, e)),
        None => {
            return Err(line_error(
                file,
                1,
                "the file is empty; expected a header line (time_s,q_<joint>,...,force_x_n,force_y_n,force_z_n)",
            ));
        }
    };
    let columns: Vec<String> = header.split(',').map(clean).collect();
    let layout = Layout::of(&columns, file, joint_names, options)?;
    let n = joint_names.len();
    let mut log = MeasuredLog {
        source: file.to_string(),
        joint_names: joint_names.to_vec(),
        time_s: Vec::new(),
        q: vec![Vec::new(); n],
        qd: layout.qd.as_ref().map(|_| vec![Vec::new(); n]),
        tau: layout.tau.as_ref().map(|_| vec![Vec::new(); n]),
        force_n: [Vec::new(), Vec::new(), Vec::new()],
        torque_nm: layout.torque.map(|_| [Vec::new(), Vec::new(), Vec::new()]),
        wrench_frame: options
            .wrench_frame
            .clone()
            .map_or(WrenchFrame::Base, WrenchFrame::Link),
        notes: Vec::new(),
    };
    let mut values = Vec::with_capacity(layout.width);
    for (index, text) in lines.enumerate() {
        let line = index + 2;
        let text = text.map_err(|e| io(file, e))?;
        if text.trim().is_empty() {
            continue;
        }
        values.clear();
        for (c, field) in text.split(',').enumerate() {
            let name = columns.get(c).map_or("(past the header)", String::as_str);
            values.push(number(field, name).map_err(|m| line_error(file, line, &m))?);
        }
        if values.len() != layout.width {
            let m = format!(
                "{} values; expected {}, one per header column",
                values.len(),
                layout.width
            );
            return Err(line_error(file, line, &m));
        }
        layout.push(&values, &mut log).map_err(|m| line_error(file, line, &m))?;
    }
    if log.len() < 2 {
        return Err(LogError::TooShort {
            file: file.to_string(),
            message: format!("{} sample(s); a log needs at least two", log.len()),
        });
    }
    Ok(log)
}

impl Layout {
    /// Finds every channel's column: the map first, then the convention, then a ForceLab
    /// trace's names.
    fn of(columns: &[String], file: &str, joints: &[String], options: &LogOptions) -> Result<Self, LogError> {
        let index: HashMap<&str, usize> = columns.iter().enumerate().map(|(i, c)| (c.as_str(), i)).collect();
        let mapped = mapped_columns(&index, columns, file, joints, options)?;
        let is_trace = index.contains_key("q_0_rad") && index.contains_key("force_desired_n");
        let find = |channel: &str, trace_name: Option<String>| -> Option<usize> {
            mapped
                .get(channel)
                .or_else(|| index.get(channel))
                .or_else(|| trace_name.and_then(|t| index.get(t.as_str())).filter(|_| is_trace))
                .copied()
        };
        if !is_trace {
            check_joint_columns(columns, file, joints)?;
        }
        let missing = |channel: &str, what: &str| {
            let m = format!(
                "no column `{channel}` ({what}); the header has {}; name another column with --map {channel}=COLUMN",
                columns.join(", ")
            );
            line_error(file, 1, &m)
        };
        let time = find("time_s", None).ok_or_else(|| missing("time_s", "the sample time, s"))?;
        let mut q = Vec::with_capacity(joints.len());
        for (j, name) in joints.iter().enumerate() {
            let channel = format!("q_{name}");
            let c = find(&channel, Some(format!("q_{j}_rad")))
                .ok_or_else(|| missing(&channel, &format!("the angle of joint {name}, rad or m")))?;
            q.push(c);
        }
        let optional = |prefix: &str, trace: &str| -> Result<Option<Vec<usize>>, LogError> {
            let found: Vec<Option<usize>> = (joints.iter().enumerate())
                .map(|(j, name)| find(&format!("{prefix}_{name}"), Some(format!("{trace}_{j}_n_m"))))
                .collect();
            if found.iter().all(Option::is_none) {
                return Ok(None);
            }
            match found.iter().position(Option::is_none) {
                Some(j) => Err(missing(
                    &format!("{prefix}_{}", joints[j]),
                    "given for the other joints, so for every one",
                )),
                None => Ok(Some(found.into_iter().flatten().collect())),
            }
        };
        let qd = optional("qd", "(none)")?;
        let tau = optional("tau", "tau")?;
        let mut force = [0; 3];
        for (axis, channel) in FORCE.iter().enumerate() {
            force[axis] = find(channel, None).ok_or_else(|| missing(channel, "the measured force on the tool, N"))?;
        }
        let torque: Vec<Option<usize>> = TORQUE.iter().map(|c| find(c, None)).collect();
        let torque = match torque.iter().flatten().count() {
            0 => None,
            3 => Some([torque[0].unwrap_or(0), torque[1].unwrap_or(0), torque[2].unwrap_or(0)]),
            _ => {
                return Err(missing(
                    TORQUE[torque.iter().position(Option::is_none).unwrap_or(0)],
                    "the moment's other axes are given",
                ));
            }
        };
        Ok(Self {
            time,
            q,
            qd,
            tau,
            force,
            torque,
            width: columns.len(),
        })
    }

    /// Appends one row's channels to the log, checking the time.
    fn push(&self, values: &[f64], log: &mut MeasuredLog) -> Result<(), String> {
        let t = values[self.time];
        if let Some(&last) = log.time_s.last()
            && t <= last
        {
            return Err(format!(
                "time_s = {t} does not increase (the row before has {last}); expected strictly increasing times"
            ));
        }
        log.time_s.push(t);
        for (column, &c) in log.q.iter_mut().zip(&self.q) {
            column.push(values[c]);
        }
        if let (Some(qd), Some(cols)) = (log.qd.as_mut(), &self.qd) {
            for (column, &c) in qd.iter_mut().zip(cols) {
                column.push(values[c]);
            }
        }
        if let (Some(tau), Some(cols)) = (log.tau.as_mut(), &self.tau) {
            for (column, &c) in tau.iter_mut().zip(cols) {
                column.push(values[c]);
            }
        }
        for (column, &c) in log.force_n.iter_mut().zip(&self.force) {
            column.push(values[c]);
        }
        if let (Some(torque), Some(cols)) = (log.torque_nm.as_mut(), &self.torque) {
            for (column, &c) in torque.iter_mut().zip(cols) {
                column.push(values[c]);
            }
        }
        Ok(())
    }
}

/// The columns `--map` names, by channel; each channel and column checked.
fn mapped_columns(
    index: &HashMap<&str, usize>,
    columns: &[String],
    file: &str,
    joints: &[String],
    options: &LogOptions,
) -> Result<HashMap<String, usize>, LogError> {
    let channels = Channels::new(joints);
    let mut mapped = HashMap::new();
    for (channel, column) in &options.map {
        let bad = |message: String| LogError::Option {
            file: file.to_string(),
            option: format!("--map {channel}={column}"),
            message,
        };
        if !channels.all.contains(channel) {
            return Err(bad(format!(
                "`{channel}` is not a log channel; expected one of {}",
                channels.all.join(", ")
            )));
        }
        let Some(&c) = index.get(column.as_str()) else {
            return Err(bad(format!(
                "the header has no column `{column}`; it has {}",
                columns.join(", ")
            )));
        };
        mapped.insert(channel.clone(), c);
    }
    Ok(mapped)
}

/// Every channel name a log can have for these joints.
struct Channels {
    all: Vec<String>,
}

impl Channels {
    fn new(joints: &[String]) -> Self {
        let mut all = vec!["time_s".to_string()];
        for prefix in ["q", "qd", "tau"] {
            all.extend(joints.iter().map(|j| format!("{prefix}_{j}")));
        }
        all.extend(FORCE.iter().chain(&TORQUE).map(|c| (*c).to_string()));
        Self { all }
    }
}

/// A `q_`, `qd_` or `tau_` column must name one of the model's joints.
fn check_joint_columns(columns: &[String], file: &str, joints: &[String]) -> Result<(), LogError> {
    for column in columns {
        let joint = ["qd_", "q_", "tau_"].iter().find_map(|p| column.strip_prefix(p));
        if let Some(joint) = joint
            && !joints.iter().any(|j| j == joint)
        {
            let m = format!(
                "column `{column}` names joint `{joint}`, which the URDF does not have; its joints are {}",
                joints.join(", ")
            );
            return Err(line_error(file, 1, &m));
        }
    }
    Ok(())
}

/// A header cell without spaces or quotes.
fn clean(cell: &str) -> String {
    cell.trim().trim_matches('"').to_string()
}

/// A finite number, or what was expected of column `name`.
fn number(field: &str, name: &str) -> Result<f64, String> {
    let text = field.trim();
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("column `{name}` is {v}; expected a finite number")),
        Err(_) => Err(format!("column `{name}` is `{text}`; expected a number")),
    }
}

fn line_error(file: &str, line: usize, message: &str) -> LogError {
    LogError::Line {
        file: file.to_string(),
        line,
        message: message.to_string(),
    }
}

fn io(file: &str, e: std::io::Error) -> LogError {
    LogError::Io {
        file: file.to_string(),
        message: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joints() -> Vec<String> {
        vec!["shoulder".into(), "elbow".into()]
    }

    fn parse(text: &str, options: &LogOptions) -> Result<MeasuredLog, LogError> {
        read(text.as_bytes(), "log.csv", &joints(), options)
    }

    const GOOD: &str = "time_s,q_shoulder,q_elbow,tau_shoulder,tau_elbow,force_x_n,force_y_n,force_z_n\n\
                        0.000,0.1,0.2,1.0,2.0,0.0,0.0,5.0\n\
                        0.001,0.1,0.3,1.5,2.5,0.1,0.0,6.0\n";

    #[test]
    fn a_log_with_the_conventional_names_reads_into_joint_order() {
        let log = parse(GOOD, &LogOptions::default()).unwrap();
        assert_eq!(log.time_s, [0.0, 0.001]);
        assert_eq!(log.q, [vec![0.1, 0.1], vec![0.2, 0.3]]);
        assert_eq!(log.tau, Some(vec![vec![1.0, 1.5], vec![2.0, 2.5]]));
        assert_eq!(log.qd, None);
        assert_eq!(log.force_n[2], [5.0, 6.0]);
        assert_eq!(log.wrench_frame, WrenchFrame::Base);
    }

    #[test]
    fn other_names_come_in_through_the_map() {
        let text = GOOD.replace("time_s", "stamp").replace("q_elbow", "j2");
        let options = LogOptions {
            map: vec![("time_s".into(), "stamp".into()), ("q_elbow".into(), "j2".into())],
            wrench_frame: Some("tool0".into()),
            ..LogOptions::default()
        };
        let log = parse(&text, &options).unwrap();
        assert_eq!(log.q[1], [0.2, 0.3]);
        assert_eq!(log.wrench_frame, WrenchFrame::Link("tool0".into()));
    }

    #[test]
    fn every_malformed_log_is_refused_with_its_line_and_what_was_expected() {
        let cases: Vec<(String, LogOptions, &str)> = vec![
            (
                GOOD.replace(",q_elbow", ",q_wrist"),
                LogOptions::default(),
                "log.csv:1: column `q_wrist` names joint `wrist`, which the URDF does not have",
            ),
            (
                GOOD.replace(",force_z_n", ",fz"),
                LogOptions::default(),
                "log.csv:1: no column `force_z_n`",
            ),
            (
                GOOD.replace("0.001,0.1,0.3", "0.000,0.1,0.3"),
                LogOptions::default(),
                "log.csv:3: time_s = 0 does not increase",
            ),
            (
                GOOD.replace("0.001,0.1,0.3", "0.001,NaN,0.3"),
                LogOptions::default(),
                "log.csv:3: column `q_shoulder` is NaN; expected a finite number",
            ),
            (
                GOOD.replace("0.001,0.1,0.3", "0.001,x,0.3"),
                LogOptions::default(),
                "log.csv:3: column `q_shoulder` is `x`; expected a number",
            ),
            (
                GOOD.replace(",6.0\n", "\n"),
                LogOptions::default(),
                "log.csv:3: 7 values; expected 8",
            ),
            (
                GOOD.replace(",tau_elbow", ",other"),
                LogOptions::default(),
                "no column `tau_elbow` (given for the other joints",
            ),
            (
                GOOD.lines().take(2).collect::<Vec<_>>().join("\n"),
                LogOptions::default(),
                "log.csv: 1 sample(s); a log needs at least two",
            ),
            (String::new(), LogOptions::default(), "log.csv:1: the file is empty"),
            (
                GOOD.to_string(),
                LogOptions {
                    map: vec![("q_knee".into(), "q_elbow".into())],
                    ..LogOptions::default()
                },
                "log.csv: --map q_knee=q_elbow: `q_knee` is not a log channel",
            ),
            (
                GOOD.to_string(),
                LogOptions {
                    map: vec![("q_elbow".into(), "j9".into())],
                    ..LogOptions::default()
                },
                "log.csv: --map q_elbow=j9: the header has no column `j9`",
            ),
        ];
        for (text, options, expected) in cases {
            let error = parse(&text, &options).unwrap_err().to_string();
            assert!(error.contains(expected), "expected `{expected}` in: {error}");
        }
    }

    #[test]
    fn a_forcelab_trace_is_a_log() {
        let text = "time_s,force_desired_n,force_x_n,force_y_n,force_z_n,tau_0_n_m,tau_1_n_m,q_0_rad,q_1_rad\n\
                    0,20,0,0,1,3,4,0.5,0.6\n\
                    0.001,20,0,0,2,3,4,0.5,0.7\n";
        let log = parse(text, &LogOptions::default()).unwrap();
        assert_eq!(log.q, [vec![0.5, 0.5], vec![0.6, 0.7]]);
        assert_eq!(log.tau, Some(vec![vec![3.0, 3.0], vec![4.0, 4.0]]));
    }
}
