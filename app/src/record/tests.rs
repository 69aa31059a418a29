//! Tests of the recorder: the block schedule, a dropped recorder, frames with the last block,
//! and a read-back of what a recording holds.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;
use sim_core::scene::VISUAL_RATE_HZ;

/// Temporal rows of `entity` in the file, and whether its footer is there (closed properly).
fn read_back(path: &Path, entity: &str) -> (usize, bool) {
    let (rows, _, closed) = read_back_all(path, entity);
    (rows, closed)
}

/// Temporal rows and static chunks of `entity` in the file, and whether its footer is there.
fn read_back_all(path: &Path, entity: &str) -> (usize, usize, bool) {
    let bytes = std::fs::read(path).unwrap();
    let mut decoder = re_log_encoding::Decoder::<rerun::log::LogMsg>::decode_eager(bytes.as_slice()).unwrap();
    let (mut rows, mut statics) = (0, 0);
    for msg in decoder.by_ref() {
        if let rerun::log::LogMsg::ArrowMsg(_, arrow) = msg.unwrap() {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
            if chunk.entity_path().to_string() == entity {
                if chunk.is_static() {
                    statics += 1;
                } else {
                    rows += chunk.num_rows();
                }
            }
        }
    }
    (rows, statics, !decoder.rrd_manifests().unwrap().is_empty())
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("forcelab-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn run_for(sim: &mut Simulation, rec: &mut Recorder, steps: usize) {
    for _ in 0..steps {
        rec.frame(sim);
        rec.stream_series(sim).unwrap();
        sim.step().unwrap();
    }
}

#[test]
fn blocks_are_at_most_the_maximum_and_leave_the_final_rows_for_the_end() {
    // The 6-s paper runs: 6000 control steps, a trace row each.
    assert_eq!(block_schedule(6000), Some((1834, 5500)));
    for rows in [1001, 2500, 6001, 30_001, 123_457] {
        let (block, last) = block_schedule(rows).unwrap();
        assert!(block <= SERIES_BLOCK_ROWS_MAX && block <= last, "{rows}: {block}");
        assert_eq!(rows - last, SERIES_FINAL_ROWS);
        // As few blocks as the maximum allows, of equal size but for a shorter last one.
        let blocks = last.div_ceil(block);
        assert_eq!(blocks, last.div_ceil(SERIES_BLOCK_ROWS_MAX), "{rows}");
        assert!(last - (blocks - 1) * block > block / 2, "{rows}: a tiny last block");
    }
    assert_eq!(block_schedule(1000), None, "short runs: everything at the end");
}

#[test]
fn a_dropped_recorder_still_closes_its_file_with_the_blocks_sent() {
    let path = scratch("dropped.rrd");
    let mut sim = crate::scenarios::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
    let (block, _) = block_schedule(expected_rows(&sim)).unwrap();
    let mut rec = Recorder::create(&path, RrdCompression::Off, &sim, VISUAL_RATE_HZ, false).unwrap();
    run_for(&mut sim, &mut rec, 2 * block + 10);
    // As when a panic unwinds: no `finish`.
    drop(rec);
    let (rows, closed) = read_back(&path, "/plots/force");
    assert!(closed, "no footer");
    assert_eq!(rows, 2 * block, "the two whole blocks handed over");
    let (frames, meshes, _) = read_back_all(&path, "/world/arm/link1");
    assert_eq!(
        (frames, meshes),
        (0, 1),
        "frames go with the last block only; the mesh is static"
    );
}

#[test]
fn the_frames_so_far_go_with_the_last_block() {
    let path = scratch("last-block.rrd");
    let mut sim = crate::scenarios::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
    let (_, last) = block_schedule(expected_rows(&sim)).unwrap();
    let mut rec = Recorder::create(&path, RrdCompression::Off, &sim, VISUAL_RATE_HZ, false).unwrap();
    run_for(&mut sim, &mut rec, last + 40);
    let frames_kept = rec.frames.times.len();
    drop(rec);
    let (rows, closed) = read_back(&path, "/plots/force");
    assert!(closed);
    assert_eq!(rows, last);
    let (frames, _) = read_back(&path, "/world/arm/link1");
    // Frames at t = k/60 s, kept before the rows are looked at each step: the last block goes
    // when the 5500th row is there (t = 5.5 s), with the frames k = 0 ... 330.
    assert_eq!(frames, 331);
    // k = 331 and 332 (t = 5.517 and 5.533 s) kept since, not sent: no `finish`.
    assert_eq!(frames_kept, 2);
    let (_, tip_path, _) = read_back_all(&path, "/world/tip_path");
    assert_eq!(tip_path, 1, "the tip's path up to there, logged as the thread ends");
}

#[test]
fn finish_writes_every_row_and_frame() {
    let path = scratch("finished.rrd");
    let mut sim = crate::scenarios::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
    let mut rec = Recorder::create(&path, RrdCompression::Lz4, &sim, VISUAL_RATE_HZ, false).unwrap();
    run_for(&mut sim, &mut rec, 1500);
    rec.finish(&sim).unwrap();
    let (rows, closed) = read_back(&path, "/plots/force");
    assert!(closed);
    assert_eq!(rows, sim.data.trace.rows.len());
    let (frames, _) = read_back(&path, "/world/arm/link1");
    // Frames at t = k/60 s before each of the 1500 steps (t = 0 ... 1.499 s): k = 0 ... 89.
    assert_eq!(frames, 90);
}

#[test]
fn an_unwritable_recording_fails_before_the_run() {
    let sim = crate::scenarios::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
    let e = Recorder::create(
        Path::new("/nonexistent-dir/r.rrd"),
        RrdCompression::Off,
        &sim,
        VISUAL_RATE_HZ,
        false,
    )
    .err()
    .expect("an error");
    assert!(
        format!("{e:#}").contains("cannot create the recording /nonexistent-dir/r.rrd"),
        "{e:#}"
    );
}
