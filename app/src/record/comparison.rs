//! `forcelab compare --rrd FILE`: the log and the simulation in one Rerun recording: the
//! scenario's arm and part (the run's static scene), every channel's measured and simulated
//! series on the log's timeline (`log_time`), and the two tool paths drawn on the part.

use std::path::Path;

use anyhow::Context;
use sim_core::compare::{Channel, Comparison};
use sim_core::sim::Simulation;

use super::content::log_static_scene;
use super::{RrdCompression, RrdFile, Setup};

/// The log's tool path's colour and the simulation's (RGB).
const LOG_COLOUR: [u8; 3] = [31, 119, 180];
const SIMULATION_COLOUR: [u8; 3] = [255, 127, 14];

/// Writes the comparison of `sim`'s run with a log to `path` (closed before returning).
pub fn write(sim: &Simulation, comparison: &Comparison, path: &Path) -> anyhow::Result<()> {
    let setup = Setup::of(sim, false);
    let file = RrdFile::create(path, RrdCompression::Off)?;
    let rec = rerun::RecordingStreamBuilder::new("forcelab-compare")
        .set_sinks(vec![file.sink()])
        .with_context(|| format!("cannot start the Rerun stream for {}", path.display()))?;
    log_static_scene(&rec, &setup)?;
    for channel in &comparison.channels {
        for (side, values) in [("log", &channel.measured), ("simulation", &channel.simulated)] {
            rec.send_columns(
                format!("compare/{}/{side}", channel.name),
                [rerun::TimeColumn::new_duration_secs(
                    "log_time",
                    channel.time_s.iter().copied(),
                )],
                rerun::Scalars::update_fields()
                    .with_scalars(values.iter().copied())
                    .columns(std::iter::repeat_n(1, values.len()))?,
            )?;
        }
    }
    for (entity, colour, side) in [
        ("world/log_tool_path", LOG_COLOUR, Side::Log),
        ("world/simulated_tool_path", SIMULATION_COLOUR, Side::Simulation),
    ] {
        let points = tool_path(&comparison.channels, side);
        if !points.is_empty() {
            let [r, g, b] = colour;
            rec.log_static(
                entity,
                &rerun::LineStrips3D::new([points]).with_colors([rerun::Color::from_rgb(r, g, b)]),
            )?;
        }
    }
    rec.flush_blocking()
        .with_context(|| format!("cannot write the recording {}", path.display()))?;
    file.close()
}

#[derive(Clone, Copy)]
enum Side {
    Log,
    Simulation,
}

/// The tool's positions from the `tip_*` channels (world, m).
fn tool_path(channels: &[Channel], side: Side) -> Vec<[f32; 3]> {
    let axis = |name: &str| {
        channels.iter().find(|c| c.name == name).map(|c| match side {
            Side::Log => &c.measured,
            Side::Simulation => &c.simulated,
        })
    };
    let (Some(x), Some(y), Some(z)) = (axis("tip_x_m"), axis("tip_y_m"), axis("tip_z_m")) else {
        return Vec::new();
    };
    // Rerun draws in f32.
    x.iter()
        .zip(y)
        .zip(z)
        .map(|((x, y), z)| [*x as f32, *y as f32, *z as f32])
        .collect()
}
