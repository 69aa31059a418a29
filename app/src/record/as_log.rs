//! A ForceLab recording (`.rrd`) read back as a measured log (a run is a log): the joint
//! angles at each row's time (`plots/joint_angles`), the force sensor's reading in world axes
//! (`plots/sensor_force`) and the commanded joint torques (`plots/torque`), on the `sim_time`
//! timeline, joints in the arm's order. Everything else in the file (the scene, the other
//! plots, a blueprint) is left alone. [`read_log`] is the app's one door to logs: a recording
//! here, anything else through `sim_core::measured::read_log`.

use std::collections::BTreeMap;
use std::path::Path;

use rerun::external::re_log_encoding::Decoder;
use sim_core::measured::{LogError, LogOptions, MeasuredLog, WrenchFrame};

use super::content::{JOINT_ANGLES, SENSOR_FORCE, TORQUE};

/// Reads the log at `path` for an arm with `joint_names`: a recording by its `.rrd` extension,
/// anything else as sim-core reads it (a CSV, a ROS 2 bag).
pub fn read_log(path: &Path, joint_names: &[String], options: &LogOptions) -> Result<MeasuredLog, LogError> {
    let rrd = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("rrd"));
    if rrd {
        read(path, joint_names, options)
    } else {
        sim_core::measured::read_log(path, joint_names, options)
    }
}

/// One entity's rows: (time in ns, the row's scalars).
type Rows = Vec<(i64, Vec<f64>)>;

/// What the file says when it has no footer.
const CUT_SHORT: &str = " (the file has no footer: it was cut short before the run finished writing it)";

/// Reads a recording as a log.
fn read(path: &Path, joint_names: &[String], options: &LogOptions) -> Result<MeasuredLog, LogError> {
    let file = path.display().to_string();
    refuse_csv_options(&file, options)?;
    let too_short = |message: String| LogError::TooShort {
        file: file.clone(),
        message,
    };
    let mut contents = read_entities(path, &file)?;
    let cut = if contents.closed { "" } else { CUT_SHORT };
    let mut take = |entity: &str| contents.rows.remove(entity).unwrap_or_default();
    let (mut angles, mut force, mut torque) = (take(JOINT_ANGLES), take(SENSOR_FORCE), take(TORQUE));
    if !contents.closed {
        // A file cut short ends at a different row in each series: keep the rows all have.
        let common = angles
            .len()
            .min(force.len())
            .min(if torque.is_empty() { usize::MAX } else { torque.len() });
        angles.truncate(common);
        force.truncate(common);
        torque.truncate(common);
    }
    if angles.is_empty() || force.is_empty() {
        return Err(too_short(format!(
            "the recording has no {} series{cut}: it was written before recordings kept the joint angles and the sensor's force (2026-12-24) or is not a ForceLab run; record the run again, or read its trace (`forcelab run --csv`)",
            if angles.is_empty() { JOINT_ANGLES } else { SENSOR_FORCE }
        )));
    }
    if let Some(recorded) = &contents.joint_names
        && recorded != joint_names
    {
        return Err(too_short(format!(
            "the recording's arm has the joints {}; the scenario's arm has {}",
            recorded.join(", "),
            joint_names.join(", ")
        )));
    }
    let mut log = assemble(&file, joint_names, &angles, &force).map_err(too_short)?;
    let torques_match = torque.len() == angles.len()
        && torque
            .iter()
            .zip(&angles)
            .all(|(t, a)| t.0 == a.0 && t.1.len() == joint_names.len() && t.1.iter().all(|v| v.is_finite()));
    if torques_match {
        log.tau = Some(
            (0..joint_names.len())
                .map(|j| torque.iter().map(|row| row.1[j]).collect())
                .collect(),
        );
    } else if !torque.is_empty() {
        log.notes
            .push("the recording's torques are not on its joint angles' rows, or not finite: left out".to_string());
    }
    if log.len() < 2 {
        return Err(too_short(format!("the recording has fewer than two rows{cut}")));
    }
    if !contents.closed {
        log.notes.push(format!(
            "the recording has no footer: it was cut short before the run finished writing it; read its {} rows up to {:.3} s",
            log.len(),
            log.time_s[log.len() - 1]
        ));
    }
    Ok(log)
}

/// `--map` and `--wrench-frame` are a CSV's: refused for a recording, naming the option.
fn refuse_csv_options(file: &str, options: &LogOptions) -> Result<(), LogError> {
    let refuse = |option: String, message: &str| LogError::Option {
        file: file.to_string(),
        option,
        message: message.to_string(),
    };
    if let Some((channel, _)) = options.map.first() {
        return Err(refuse(
            format!("--map {channel}"),
            "a recording's channels are ForceLab's own: --map is for CSV logs",
        ));
    }
    if let Some(link) = &options.wrench_frame {
        return Err(refuse(
            format!("--wrench-frame {link}"),
            "a recording's force is in the robot's base frame (world axes)",
        ));
    }
    Ok(())
}

/// The log of the joint angles' and the force's rows, each row checked (its size, its time after
/// the one before, finite values); the torques are added by the caller.
fn assemble(file: &str, joint_names: &[String], angles: &Rows, force: &Rows) -> Result<MeasuredLog, String> {
    let (n, samples) = (joint_names.len(), angles.len());
    if force.len() != samples {
        return Err(format!(
            "the recording has {samples} rows of joint angles but {} of the sensor's force",
            force.len()
        ));
    }
    let mut log = MeasuredLog {
        source: file.to_string(),
        joint_names: joint_names.to_vec(),
        time_s: Vec::with_capacity(samples),
        q: vec![Vec::with_capacity(samples); n],
        qd: None,
        tau: None,
        force_n: [Vec::new(), Vec::new(), Vec::new()],
        torque_nm: None,
        wrench_frame: WrenchFrame::Base,
        notes: Vec::new(),
    };
    for ((t, q), (t_force, f)) in angles.iter().zip(force) {
        // Nanoseconds on the timeline: divided (correctly rounded), 1_000_000 ns reads 0.001.
        let time_s = *t as f64 / 1e9;
        let at = format!("the row at sim_time {time_s} s");
        if q.len() != n {
            return Err(format!(
                "{at} has {} joint angles; the scenario's arm has {n} joints ({})",
                q.len(),
                joint_names.join(", ")
            ));
        }
        if t_force != t || f.len() != 3 {
            return Err(format!("{at}: the sensor's force is not on the joint angles' rows"));
        }
        if log.time_s.last().is_some_and(|&last| time_s <= last) {
            return Err(format!("{at} does not come after the one before"));
        }
        if q.iter().chain(f).any(|v| !v.is_finite()) {
            return Err(format!("{at} holds a value that is not a finite number"));
        }
        log.time_s.push(time_s);
        for (column, v) in log.q.iter_mut().zip(q) {
            column.push(*v);
        }
        for (column, v) in log.force_n.iter_mut().zip(f) {
            column.push(*v);
        }
    }
    Ok(log)
}

/// What a recording holds for a log.
struct Contents {
    /// The time-ordered rows of the three entities a log needs.
    rows: BTreeMap<String, Rows>,
    /// The joint angles' names (the recorded arm's joints), if logged.
    joint_names: Option<Vec<String>>,
    /// Whether the file has its footer (a run that did not finish writing it has none).
    closed: bool,
}

/// The first bytes of a Rerun 0.36 recording.
const RRD_MAGIC: &[u8; 4] = b"RRF2";

/// Reads the entities a log needs from the file's recording store.
fn read_entities(path: &Path, file: &str) -> Result<Contents, LogError> {
    let io = |message: String| LogError::Io {
        file: file.to_string(),
        message,
    };
    let bytes = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let mut reader = std::io::BufReader::new(bytes);
    let magic = std::io::BufRead::fill_buf(&mut reader).map_err(|e| io(e.to_string()))?;
    if !magic.starts_with(RRD_MAGIC) {
        return Err(io(
            "not a Rerun recording (it does not start with RRF2, the .rrd format of Rerun 0.36)".to_string(),
        ));
    }
    let mut decoder =
        Decoder::<rerun::log::LogMsg>::decode_eager(reader).map_err(|e| io(format!("not a Rerun recording ({e})")))?;
    let timeline = rerun::TimelineName::from_static_str("sim_time");
    let scalars = rerun::Scalars::descriptor_scalars().component;
    let series_names = rerun::SeriesLines::descriptor_names().component;
    let wanted = [JOINT_ANGLES, SENSOR_FORCE, TORQUE];
    let mut out = Contents {
        rows: BTreeMap::new(),
        joint_names: None,
        closed: false,
    };
    for msg in decoder.by_ref() {
        let msg = msg.map_err(|e| io(format!("a damaged record ({e})")))?;
        let rerun::log::LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.kind() != rerun::StoreKind::Recording {
            continue;
        }
        let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).map_err(|e| io(format!("a damaged chunk ({e})")))?;
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/');
        if !wanted.contains(&entity) {
            continue;
        }
        if chunk.is_static() {
            if entity == JOINT_ANGLES
                && let Some(names) = chunk.iter_slices::<String>(series_names).next()
            {
                out.joint_names = Some(names.iter().map(|n| n.to_string()).collect());
            }
            continue;
        }
        let Some(times) = chunk.timelines().get(&timeline) else {
            continue;
        };
        let rows = out.rows.entry(entity.to_string()).or_default();
        for (t, values) in times.times_raw().iter().zip(chunk.iter_slices::<f64>(scalars)) {
            rows.push((*t, values.to_vec()));
        }
    }
    out.closed = decoder.rrd_manifests().is_ok_and(|m| !m.is_empty());
    for rows in out.rows.values_mut() {
        rows.sort_by_key(|r| r.0);
    }
    Ok(out)
}
