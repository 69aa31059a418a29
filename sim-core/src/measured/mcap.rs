//! A ROS 2 bag in MCAP (the default storage of `ros2 bag record`) as a log: the
//! `sensor_msgs/msg/JointState` and `geometry_msgs/msg/WrenchStamped` messages of one topic each
//! (chosen, or found by type), decoded from CDR, joined on their header stamps and resampled
//! onto one even time grid at the joint states' rate.
//!
//! A publisher that leaves `header.stamp` at zero (some drivers and bridges do) gives a stream
//! with no times of its own: where every message of a stream has a zero stamp, both streams
//! are timed by the bag's record times instead (one clock for both; the log's notes say so). A
//! stream with some stamps zero and some not is refused, naming the first zero one.

use std::collections::BTreeSet;

use super::{LogError, LogOptions, MeasuredLog, WrenchFrame};

const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
const WRENCH: &str = "geometry_msgs/msg/WrenchStamped";

/// One decoded joint state.
#[derive(Debug)]
struct JointSample {
    t: f64,
    /// Per model joint.
    q: Vec<f64>,
    qd: Option<Vec<f64>>,
    tau: Option<Vec<f64>>,
}

/// Reads the bag's bytes (`file` names it in errors).
pub fn read(bytes: &[u8], file: &str, joint_names: &[String], options: &LogOptions) -> Result<MeasuredLog, LogError> {
    let bad = |message: String| LogError::Option {
        file: file.to_string(),
        option: "the bag".into(),
        message,
    };
    let stream = mcap::MessageStream::new(bytes).map_err(|e| bad(format!("not a readable MCAP file: {e}")))?;
    let mut topics: Vec<(String, String)> = Vec::new();
    let mut joints = Vec::new();
    let mut wrenches = Vec::new();
    // When the bag recorded each message, s (the fallback clock).
    let (mut joint_log_times, mut wrench_log_times) = (Vec::new(), Vec::new());
    let mut frame_id: Option<String> = None;
    let (joint_topic, wrench_topic) = (options.joint_topic.as_deref(), options.wrench_topic.as_deref());
    for message in stream {
        let message = message.map_err(|e| bad(format!("a damaged record: {e}")))?;
        let channel = &message.channel;
        let schema = channel.schema.as_ref().map_or("", |s| s.name.as_str());
        if !topics.iter().any(|(t, _)| *t == channel.topic) {
            topics.push((channel.topic.clone(), schema.to_string()));
        }
        let wanted = |chosen: Option<&str>, kind: &str| chosen.map_or(schema == kind, |t| t == channel.topic);
        let at = |m: String| bad(format!("topic {} message {}: {m}", channel.topic, message.sequence));
        let log_time_s = (message.log_time / 1_000_000_000) as f64 + (message.log_time % 1_000_000_000) as f64 * 1e-9;
        if wanted(joint_topic, JOINT_STATE) && schema == JOINT_STATE {
            joints.push(joint_state(&message.data, joint_names).map_err(at)?);
            joint_log_times.push((log_time_s, message.sequence));
        } else if wanted(wrench_topic, WRENCH) && schema == WRENCH {
            let (t, frame, force, torque) = wrench(&message.data).map_err(at)?;
            frame_id.get_or_insert(frame);
            wrenches.push((t, force, torque));
            wrench_log_times.push((log_time_s, message.sequence));
        }
    }
    check_topics(&topics, (joint_topic, wrench_topic), (joints.len(), wrenches.len())).map_err(bad)?;
    let joint_stamps: Vec<f64> = joints.iter().map(|j| j.t).collect();
    let wrench_stamps: Vec<f64> = wrenches.iter().map(|w| w.0).collect();
    let joint_zero = zero_stamps(&joint_stamps, &joint_log_times, JOINT_STATE).map_err(bad)?;
    let wrench_zero = zero_stamps(&wrench_stamps, &wrench_log_times, WRENCH).map_err(bad)?;
    let mut notes = Vec::new();
    if joint_zero || wrench_zero {
        for (j, (t, _)) in joints.iter_mut().zip(&joint_log_times) {
            j.t = *t;
        }
        for (w, (t, _)) in wrenches.iter_mut().zip(&wrench_log_times) {
            w.0 = *t;
        }
        let which = match (joint_zero, wrench_zero) {
            (true, true) => "neither the joint states nor the wrenches carry",
            (true, false) => "the joint states do not carry",
            _ => "the wrenches do not carry",
        };
        notes.push(format!(
            "{which} header stamps (all zero): both streams are timed by when the bag recorded them, which adds the transport's latency and jitter"
        ));
    }
    let wrench_frame = match (&options.wrench_frame, frame_id.as_deref()) {
        (Some(link), _) => WrenchFrame::Link(link.clone()),
        (None, None | Some("")) => WrenchFrame::Base,
        (None, Some(frame)) => WrenchFrame::Link(frame.to_string()),
    };
    let mut log = resample(file, joint_names, joints, wrenches, wrench_frame)?;
    log.notes = notes;
    Ok(log)
}

/// Whether every stamp of a stream (`kind`) is zero; an error where some are and some are not
/// (`log_times`: each message's record time and sequence number, for the message).
fn zero_stamps(stamps: &[f64], log_times: &[(f64, u32)], kind: &str) -> Result<bool, String> {
    let zeros = stamps.iter().filter(|t| **t == 0.0).count();
    if zeros == 0 || zeros == stamps.len() {
        return Ok(zeros > 0);
    }
    let first = stamps.iter().position(|t| *t == 0.0).map_or(0, |k| log_times[k].1);
    Err(format!(
        "{zeros} of the {} {kind} messages have a zero header stamp (the first: message {first}) and the others not; a stream's stamps must be all set or all zero (then the bag's record times are used)",
        stamps.len()
    ))
}

/// Each stream found, with a message, once: else what the bag has.
fn check_topics(
    topics: &[(String, String)],
    chosen: (Option<&str>, Option<&str>),
    counts: (usize, usize),
) -> Result<(), String> {
    let listing = || {
        let list: Vec<String> = topics.iter().map(|(t, s)| format!("{t} ({s})")).collect();
        if list.is_empty() {
            "no topics".to_string()
        } else {
            list.join(", ")
        }
    };
    let streams = [
        (JOINT_STATE, chosen.0, counts.0, "--joint-topic"),
        (WRENCH, chosen.1, counts.1, "--wrench-topic"),
    ];
    for (kind, chosen, count, flag) in streams {
        if count > 0 {
            if chosen.is_none() {
                let of_kind: BTreeSet<&str> = topics
                    .iter()
                    .filter(|(_, s)| s == kind)
                    .map(|(t, _)| t.as_str())
                    .collect();
                if of_kind.len() > 1 {
                    let names: Vec<&str> = of_kind.into_iter().collect();
                    return Err(format!(
                        "{} topics carry {kind} ({}); choose one with {flag}",
                        names.len(),
                        names.join(", ")
                    ));
                }
            }
            continue;
        }
        return Err(match chosen {
            Some(topic) => format!("no {kind} messages on {topic}; the bag has {}", listing()),
            None => format!("no {kind} messages; the bag has {}", listing()),
        });
    }
    Ok(())
}

/// The joint states onto an even grid at their median period over the span both streams
/// cover, the wrench interpolated onto it.
fn resample(
    file: &str,
    joint_names: &[String],
    mut joints: Vec<JointSample>,
    mut wrenches: Vec<(f64, [f64; 3], [f64; 3])>,
    wrench_frame: WrenchFrame,
) -> Result<MeasuredLog, LogError> {
    joints.sort_by(|a, b| a.t.total_cmp(&b.t));
    joints.dedup_by(|a, b| a.t == b.t);
    wrenches.sort_by(|a, b| a.0.total_cmp(&b.0));
    wrenches.dedup_by(|a, b| a.0 == b.0);
    let joint_times: Vec<f64> = joints.iter().map(|j| j.t).collect();
    let wrench_times: Vec<f64> = wrenches.iter().map(|w| w.0).collect();
    let (start, period, samples) = grid(file, &joint_times, &wrench_times)?;
    let n = joint_names.len();
    let has_qd = joints.iter().all(|j| j.qd.is_some());
    let has_tau = joints.iter().all(|j| j.tau.is_some());
    let mut log = MeasuredLog {
        source: file.to_string(),
        joint_names: joint_names.to_vec(),
        time_s: Vec::with_capacity(samples),
        q: vec![Vec::with_capacity(samples); n],
        qd: has_qd.then(|| vec![Vec::with_capacity(samples); n]),
        tau: has_tau.then(|| vec![Vec::with_capacity(samples); n]),
        force_n: [Vec::new(), Vec::new(), Vec::new()],
        torque_nm: Some([Vec::new(), Vec::new(), Vec::new()]),
        wrench_frame,
        notes: Vec::new(),
    };
    let (mut a, mut b) = (0, 0);
    let lerp = |x0: f64, x1: f64, u: f64| x0 + u * (x1 - x0);
    for k in 0..samples {
        let t = start + k as f64 * period;
        log.time_s.push(t);
        let (a1, u) = bracket(&joint_times, &mut a, t);
        let (j0, j1) = (&joints[a], &joints[a1]);
        for j in 0..n {
            log.q[j].push(lerp(j0.q[j], j1.q[j], u));
            if let (Some(out), Some(x0), Some(x1)) = (log.qd.as_mut(), &j0.qd, &j1.qd) {
                out[j].push(lerp(x0[j], x1[j], u));
            }
            if let (Some(out), Some(x0), Some(x1)) = (log.tau.as_mut(), &j0.tau, &j1.tau) {
                out[j].push(lerp(x0[j], x1[j], u));
            }
        }
        let (b1, v) = bracket(&wrench_times, &mut b, t);
        let (w0, w1) = (&wrenches[b], &wrenches[b1]);
        for axis in 0..3 {
            log.force_n[axis].push(lerp(w0.1[axis], w1.1[axis], v));
            if let Some(torque) = log.torque_nm.as_mut() {
                torque[axis].push(lerp(w0.2[axis], w1.2[axis], v));
            }
        }
    }
    Ok(log)
}

/// The even grid (start, period, samples): the joint states' median period over the span both
/// streams' ascending `times` cover.
fn grid(file: &str, joints: &[f64], wrenches: &[f64]) -> Result<(f64, f64, usize), LogError> {
    let too_short = |message: String| LogError::TooShort {
        file: file.to_string(),
        message,
    };
    let mut periods: Vec<f64> = joints.windows(2).map(|w| w[1] - w[0]).collect();
    if periods.is_empty() || wrenches.len() < 2 {
        return Err(too_short(format!(
            "{} joint states and {} wrenches; a log needs at least two of each",
            joints.len(),
            wrenches.len()
        )));
    }
    let mid = periods.len() / 2;
    let period = *periods.select_nth_unstable_by(mid, f64::total_cmp).1;
    let start = joints[0].max(wrenches[0]);
    let end = joints[joints.len() - 1].min(wrenches[wrenches.len() - 1]);
    let samples = if end > start {
        ((end - start) / period).floor() as usize + 1
    } else {
        0
    };
    if samples < 2 {
        return Err(too_short(format!(
            "the joint states ({:.3}-{:.3} s) and the wrenches ({:.3}-{:.3} s) overlap by less than two samples",
            joints[0],
            joints[joints.len() - 1],
            wrenches[0],
            wrenches[wrenches.len() - 1]
        )));
    }
    Ok((start, period, samples))
}

/// The sample after `*at` and the fraction of the way to it at `t`, moving `*at` on to the
/// last sample at or before `t` (ascending `times`, at least two).
fn bracket(times: &[f64], at: &mut usize, t: f64) -> (usize, f64) {
    while *at + 2 < times.len() && times[*at + 1] <= t {
        *at += 1;
    }
    let next = (*at + 1).min(times.len() - 1);
    let (t0, t1) = (times[*at], times[next]);
    let u = if t1 > t0 {
        ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (next, u)
}

/// A `sensor_msgs/msg/JointState` in the model's joint order (names the model has not, such
/// as a gripper's, are left out; a model joint the message lacks is an error).
fn joint_state(data: &[u8], joint_names: &[String]) -> Result<JointSample, String> {
    let mut c = Cdr::new(data)?;
    let t = c.stamp()?;
    c.string()?;
    let count = c.u32()? as usize;
    let mut names = Vec::with_capacity(count.min(1024));
    for _ in 0..count {
        names.push(c.string()?);
    }
    let position = c.f64s()?;
    let velocity = c.f64s()?;
    let effort = c.f64s()?;
    let index: Vec<usize> = joint_names
        .iter()
        .map(|j| {
            names.iter().position(|n| n == j).ok_or_else(|| {
                format!(
                    "the joint state has no joint `{j}` (it names {}); the URDF's joints must all be there",
                    names.join(", ")
                )
            })
        })
        .collect::<Result<_, _>>()?;
    let pick = |values: &[f64], what: &str| -> Result<Option<Vec<f64>>, String> {
        if values.is_empty() {
            return Ok(None);
        }
        if values.len() != names.len() {
            return Err(format!("{} {what} values for {} names", values.len(), names.len()));
        }
        let picked: Vec<f64> = index.iter().map(|&i| values[i]).collect();
        match picked.iter().position(|v| !v.is_finite()) {
            Some(j) => Err(format!(
                "{what} of joint {} is {}; expected a finite number",
                joint_names[j], picked[j]
            )),
            None => Ok(Some(picked)),
        }
    };
    let q = pick(&position, "position")?.ok_or("the joint state has no positions")?;
    Ok(JointSample {
        t,
        q,
        qd: pick(&velocity, "velocity")?,
        tau: pick(&effort, "effort")?,
    })
}

/// A `geometry_msgs/msg/WrenchStamped`: its stamp, frame, force and torque.
fn wrench(data: &[u8]) -> Result<(f64, String, [f64; 3], [f64; 3]), String> {
    let mut c = Cdr::new(data)?;
    let t = c.stamp()?;
    let frame = c.string()?;
    let mut v = [0.0; 6];
    for x in &mut v {
        *x = c.f64()?;
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "the wrench's {} is {}; expected a finite number",
            ["force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z"][i],
            v[i]
        ));
    }
    Ok((t, frame, [v[0], v[1], v[2]], [v[3], v[4], v[5]]))
}

/// A CDR (XCDR1) reader: the 4-byte encapsulation header, then values aligned to their size
/// from the end of the header.
struct Cdr<'a> {
    data: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> Cdr<'a> {
    fn new(data: &'a [u8]) -> Result<Self, String> {
        match data.get(..4) {
            Some([0, 1, _, _]) => Ok(Self {
                data,
                at: 4,
                little: true,
            }),
            Some([0, 0, _, _]) => Ok(Self {
                data,
                at: 4,
                little: false,
            }),
            Some(h) => Err(format!("CDR encapsulation {h:?}; expected plain CDR (00 00 or 00 01)")),
            None => Err("shorter than a CDR header".into()),
        }
    }

    fn bytes(&mut self, size: usize, align: usize) -> Result<&'a [u8], String> {
        let offset = self.at - 4;
        self.at += (align - offset % align) % align;
        let end = self.at + size;
        let out = self.data.get(self.at..end).ok_or("the message ends early")?;
        self.at = end;
        Ok(out)
    }

    fn u32(&mut self) -> Result<u32, String> {
        let b: [u8; 4] = self.bytes(4, 4)?.try_into().map_err(|_| "bad u32")?;
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    fn f64(&mut self) -> Result<f64, String> {
        let b: [u8; 8] = self.bytes(8, 8)?.try_into().map_err(|_| "bad f64")?;
        Ok(if self.little {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    /// `builtin_interfaces/Time`: int32 sec, uint32 nanosec.
    fn stamp(&mut self) -> Result<f64, String> {
        let sec = self.u32()? as i32;
        let nanosec = self.u32()?;
        Ok(f64::from(sec) + f64::from(nanosec) * 1e-9)
    }

    fn string(&mut self) -> Result<String, String> {
        let len = self.u32()? as usize;
        let raw = self.bytes(len, 1)?;
        let text = raw.strip_suffix(&[0]).unwrap_or(raw);
        String::from_utf8(text.to_vec()).map_err(|_| "a string that is not UTF-8".to_string())
    }

    fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let count = self.u32()? as usize;
        if count > self.data.len() / 8 {
            return Err(format!(
                "a sequence of {count} numbers in a message of {} bytes",
                self.data.len()
            ));
        }
        (0..count).map(|_| self.f64()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A little-endian CDR message built by hand, as the ROS 2 middleware lays it out.
    fn cdr(build: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0];
        build(&mut b);
        b
    }

    fn align(b: &mut Vec<u8>, n: usize) {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0);
        }
    }

    fn put_u32(b: &mut Vec<u8>, v: u32) {
        align(b, 4);
        b.extend_from_slice(&v.to_le_bytes());
    }

    fn put_str(b: &mut Vec<u8>, s: &str) {
        put_u32(b, s.len() as u32 + 1);
        b.extend_from_slice(s.as_bytes());
        b.push(0);
    }

    fn put_f64s(b: &mut Vec<u8>, v: &[f64]) {
        put_u32(b, v.len() as u32);
        for x in v {
            align(b, 8);
            b.extend_from_slice(&x.to_le_bytes());
        }
    }

    #[test]
    fn a_joint_state_decodes_into_the_models_order_leaving_other_joints_out() {
        let data = cdr(|b| {
            put_u32(b, 12);
            put_u32(b, 500_000_000);
            put_str(b, "base");
            put_u32(b, 3);
            for n in ["finger", "elbow", "shoulder"] {
                put_str(b, n);
            }
            put_f64s(b, &[0.01, 0.2, 0.1]);
            put_f64s(b, &[]);
            put_f64s(b, &[9.0, 2.0, 1.0]);
        });
        let names = vec!["shoulder".to_string(), "elbow".to_string()];
        let s = joint_state(&data, &names).unwrap();
        assert_eq!(s.t, 12.5);
        assert_eq!(s.q, [0.1, 0.2]);
        assert_eq!(s.qd, None);
        assert_eq!(s.tau, Some(vec![1.0, 2.0]));
        let missing = joint_state(&data, &["wrist".to_string()]).unwrap_err();
        assert!(
            missing.contains("no joint `wrist` (it names finger, elbow, shoulder)"),
            "{missing}"
        );
        assert!(joint_state(&data[..30], &names).unwrap_err().contains("ends early"));
    }

    #[test]
    fn a_wrench_decodes_with_its_frame() {
        let data = cdr(|b| {
            put_u32(b, 1);
            put_u32(b, 0);
            put_str(b, "tool0");
            for x in [1.0, 2.0, 3.0, 0.1, 0.2, 0.3] {
                align(b, 8);
                b.extend_from_slice(&f64::to_le_bytes(x));
            }
        });
        let (t, frame, f, m) = wrench(&data).unwrap();
        assert_eq!(
            (t, frame.as_str(), f, m),
            (1.0, "tool0", [1.0, 2.0, 3.0], [0.1, 0.2, 0.3])
        );
    }
}
