//! The force over the part: a top view of the workpiece in its own (x, y), shaded by height,
//! with the tool's path on it coloured by the contact force (a colour bar from 25 % below f_d
//! to 25 % above). What `forcelab figures` writes for the polishing scenarios.

use std::path::Path;

use plotters::prelude::*;
use sim_core::sim::Simulation;

use crate::plot::{SIZE, colour, plot_err};

/// Half the colour bar's span, as a fraction of f_d.
const FORCE_SPAN: f64 = 0.25;

/// Writes the force-over-part figure of a finished run on a mesh workpiece.
pub fn force_over_part(sim: &Simulation, title: &str, path: &Path) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = plot_err(final_path);
        let surface = &sim.model.environment.surface;
        let Some(part) = surface.workpiece() else {
            anyhow::bail!("{title}: the surface is not a mesh workpiece");
        };
        let (lo, hi) = part.bounds_m;
        let pad = 0.02 * (hi - lo).max_element();
        let f_d = sim.params.control.force_desired_n;
        let root = BitMapBackend::new(path, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (main, legend) = root.split_horizontally(SIZE.0 - 130);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((lo.x - pad)..(hi.x + pad), (lo.y - pad)..(hi.y + pad))
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("part x (m)")
            .y_desc("part y (m)")
            .draw()
            .map_err(|e| err(e.to_string()))?;
        // The part's upward faces, grey by height (lighter higher).
        let (positions, triangles) = part.triangles();
        let span_z = (hi.z - lo.z).max(1e-9);
        chart
            .draw_series(triangles.iter().filter_map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                if (b - a).cross(c - a).z <= 0.0 {
                    return None;
                }
                let shade = (120.0 + 125.0 * ((a.z + b.z + c.z) / 3.0 - lo.z) / span_z) as u8;
                Some(Polygon::new(
                    vec![(a.x, a.y), (b.x, b.y), (c.x, c.y)],
                    RGBColor(shade, shade, shade).filled(),
                ))
            }))
            .map_err(|e| err(e.to_string()))?;
        // The ball's path while touching, coloured by the true normal force.
        let points: Vec<((f64, f64), f64)> = sim
            .data
            .trace
            .rows
            .iter()
            .filter(|r| r.touching)
            .map(|r| {
                let local = surface.world_to_local(glam::DVec3::from_array(r.tip_m));
                ((local.x, local.y), r.force_true_n)
            })
            .collect();
        let t_of = |f: f64| ((f - f_d * (1.0 - FORCE_SPAN)) / (2.0 * FORCE_SPAN * f_d)).clamp(0.0, 1.0);
        chart
            .draw_series(
                points
                    .windows(2)
                    .map(|w| PathElement::new(vec![w[0].0, w[1].0], colour(t_of(w[1].1)).stroke_width(3))),
            )
            .map_err(|e| err(e.to_string()))?;
        let (flo, fhi) = (f_d * (1.0 - FORCE_SPAN), f_d * (1.0 + FORCE_SPAN));
        crate::plot::colour_bar(&legend, flo, fhi, "contact force (N)").map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}
