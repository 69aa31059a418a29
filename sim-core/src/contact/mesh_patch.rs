//! A run's local patch of a workpiece mesh: the triangles near the tool ball, gathered once with
//! the BVH and reused while the ball stays close to where they were gathered.
//!
//! Why. On a dense part (1 mm facets) the ball's 5 mm radius spans hundreds of BVH nodes whose
//! boxes come within the radius, and the closest-point walk from the root costs about 500 ns,
//! at every physics step. The ball moves a few micrometres a step, so the same handful of
//! triangles answers step after step. Each candidate keeps its exact distance from the gather
//! point; the distance is 1-Lipschitz, so a query tests only the candidates that could still be
//! nearer than the best found (a few, near the foot of the ball). The margin follows the ball's
//! speed (about 30 queries a patch, 0.05-0.4 mm), so a fast tool does not gather at every step.
//!
//! Exact, not approximate. The patch holds every triangle within `radius + margin` of the
//! gather centre `c0`. A query at `c` with `|c - c0| <= margin` needs only the triangles within
//! `radius` of `c`, and each of them is within `radius + margin` of `c0`: it is in the patch.
//! So the closest one in the patch is the closest one in the mesh (ties between equidistant
//! triangles are broken by the patch's order, which is fixed by the gather: a run stays
//! deterministic). Farther than `margin` from `c0`, the patch is gathered again around `c`.
//!
//! The patch is per run (in `SimData`), never shared between runs or threads.

use glam::DVec3;
use parry3d_f64::partitioning::{Bvh, TraversalAction};
use parry3d_f64::query::{PointProjection, PointQuery, PointQueryWithLocation};
use parry3d_f64::shape::{Triangle, TrianglePointLocation};

/// The BVH's leaves whose boxes come within `reach_m` of `at`: the gather of
/// [`MeshPatch::closest`].
pub(super) fn leaves_within(bvh: &Bvh, at: DVec3, reach_m: f64, found: &mut dyn FnMut(u32)) {
    bvh.traverse(|node| {
        if node.aabb().distance_to_local_point(at, true) > reach_m {
            return TraversalAction::Prune;
        }
        if let Some(leaf) = node.leaf_data() {
            found(leaf);
        }
        TraversalAction::Continue
    });
}

/// How far the ball may move from where the patch was gathered before it is gathered again:
/// about [`QUERIES_PER_GATHER`] times its recent movement per query, within these bounds, m.
/// Larger: fewer gathers, more triangles to test per query (docs/workpieces.md has the
/// measurements that chose them).
pub const PATCH_MARGIN_M: [f64; 2] = [5e-5, 4e-4];

/// How many queries a patch should serve (sets the margin from the ball's speed).
pub const QUERIES_PER_GATHER: f64 = 30.0;

/// One triangle of the patch with its distance from the gather point.
#[derive(Clone, Debug)]
struct Candidate {
    index: u32,
    triangle: Triangle,
    /// Its exact distance from the gather point (the sort key), m. The distance is
    /// 1-Lipschitz in the point: from `c` it is at least this minus `|c - c0|`.
    from_gather_m: f64,
}

/// The triangles near the last gather point (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct MeshPatch {
    /// Which workpiece the patch belongs to (`Workpiece::id`); 0: nothing gathered.
    mesh_id: u64,
    gathered_at: DVec3,
    radius_m: f64,
    margin_m: f64,
    /// Sorted by their distance from `gathered_at`.
    candidates: Vec<Candidate>,
    /// The previous query's centre and the ball's mean movement per query (decaying), m.
    last_query: Option<DVec3>,
    movement_per_query_m: f64,
    /// Gathers done (for tests and the bench).
    pub gathers: u64,
}

impl MeshPatch {
    /// Whether the patch answers a query at `centre` with `radius_m` on mesh `mesh_id`.
    fn covers(&self, mesh_id: u64, centre: DVec3, radius_m: f64) -> bool {
        self.mesh_id == mesh_id
            && self.radius_m == radius_m
            && (centre - self.gathered_at).length_squared() <= self.margin_m * self.margin_m
    }

    /// The closest triangle within `radius_m` of `centre` (strictly), with its projection and
    /// location, as parry's `project_local_point_and_get_location(centre, radius_m, false)` on
    /// the whole mesh answers. `gather` lists the indices of the triangles whose bounding boxes
    /// come within a distance of a point ([`leaves_within`]); `triangle` gives one by index.
    pub(super) fn closest(
        &mut self,
        mesh_id: u64,
        centre: DVec3,
        radius_m: f64,
        gather: impl FnOnce(DVec3, f64, &mut dyn FnMut(u32)),
        triangle: impl Fn(u32) -> Triangle,
    ) -> Option<(u32, PointProjection, TrianglePointLocation)> {
        if let Some(last) = self.last_query.replace(centre) {
            self.movement_per_query_m += 0.1 * ((centre - last).length() - self.movement_per_query_m);
        }
        if !self.covers(mesh_id, centre, radius_m) {
            let [lo, hi] = PATCH_MARGIN_M;
            let margin_m = (QUERIES_PER_GATHER * self.movement_per_query_m).clamp(lo, hi);
            // A hair of slack over radius + margin for the rounding of the distances.
            let reach_m = radius_m + margin_m + 1e-9;
            self.candidates.clear();
            let candidates = &mut self.candidates;
            gather(centre, reach_m, &mut |index| {
                let t = triangle(index);
                let (proj, _) = t.project_local_point_and_get_location(centre, false);
                let from_gather_m = (proj.point - centre).length();
                // Within reach (not only its box): the exact test keeps the patch small.
                if from_gather_m <= reach_m {
                    candidates.push(Candidate {
                        index,
                        triangle: t,
                        from_gather_m,
                    });
                }
            });
            // Index as the tie-break: the order (and so any tie between equidistant triangles)
            // depends only on the geometry, not on the BVH's leaf order.
            self.candidates
                .sort_by(|a, b| a.from_gather_m.total_cmp(&b.from_gather_m).then(a.index.cmp(&b.index)));
            self.mesh_id = mesh_id;
            self.gathered_at = centre;
            self.radius_m = radius_m;
            self.margin_m = margin_m;
            self.gathers += 1;
        }
        let mut best_m = radius_m;
        let mut best = None;
        let moved_m = (centre - self.gathered_at).length();
        for c in &self.candidates {
            // Sorted by distance from the gather point: none after this one can be nearer.
            if c.from_gather_m - moved_m >= best_m {
                break;
            }
            let (proj, location) = c.triangle.project_local_point_and_get_location(centre, false);
            let d = (proj.point - centre).length();
            if d < best_m {
                best_m = d;
                best = Some((c.index, proj, location));
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    // Test code: an unwrap that fails is a test failure with a clear location.
    #![allow(clippy::unwrap_used)]

    use glam::DVec3;
    use parry3d_f64::shape::{CompositeShapeRef, TriMesh};

    use super::{MeshPatch, PATCH_MARGIN_M};
    use crate::rng::SplitMix64;
    use crate::workpieces::{ShippedPart, samples, slab_mesh};

    /// The patch's answer at `c`, and the whole mesh's (parry's closest-point walk from the
    /// BVH's root, as the contact used before the patch).
    /// A triangle's index and the closest point on it.
    type Answer = Option<(u32, DVec3)>;

    fn both(mesh: &TriMesh, patch: &mut MeshPatch, c: DVec3, r: f64) -> (Answer, Answer) {
        let got = patch
            .closest(
                7,
                c,
                r,
                |at, reach, found| super::leaves_within(mesh.bvh(), at, reach, found),
                |i| mesh.triangle(i),
            )
            .map(|(i, p, _)| (i, p.point));
        let want = CompositeShapeRef(mesh)
            .project_local_point_and_get_location(c, r, false)
            .map(|(i, p, _)| (i, p.point));
        (got, want)
    }

    /// A ball sliding over a part (steps of a few micrometres, as at 10 kHz), pressing in and
    /// lifting off, with jumps: every answer is the whole mesh's closest point, and the patch is
    /// gathered far less often than queried.
    #[test]
    fn the_patch_answers_what_the_whole_mesh_answers() {
        let sheet = slab_mesh(
            &samples(-0.05, 0.05, 0.001),
            &samples(-0.03, 0.03, 0.001),
            0.002,
            &|x, y| (1.0 - x * x).sqrt() - 1.0 + 0.002 * (200.0 * y).sin(),
        );
        let weld = ShippedPart::WeldPlate.mesh();
        let r = 0.005;
        for (name, (p, t)) in [("sheet", sheet), ("weld plate", weld)] {
            let mesh = TriMesh::new(p, t).unwrap();
            let (lo, hi) = (mesh.local_aabb().mins, mesh.local_aabb().maxs);
            let mut rng = SplitMix64::new(20261218);
            let mut patch = MeshPatch::default();
            let mut c = DVec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), hi.z + r - 0.001);
            let (mut queries, mut hits, mut ties) = (0u64, 0u64, 0u64);
            for k in 0..40_000 {
                let [a, b] = [(); 2].map(|()| rng.next_f64());
                let step = if k % 5000 == 4999 {
                    // A jump anywhere over the part.
                    DVec3::new(lo.x + (hi.x - lo.x) * a, lo.y + (hi.y - lo.y) * b, c.z) - c
                } else {
                    DVec3::new(3e-6 * (2.0 * a - 1.0), 3e-6 * (2.0 * b - 1.0), 0.0)
                };
                c += step;
                // Up and down between 2 mm clear of the top and 4 mm into it.
                c.z = hi.z + r + 0.002 - 0.006 * (0.5 - 0.5 * (k as f64 / 3000.0).cos());
                let (got, want) = both(&mesh, &mut patch, c, r);
                queries += 1;
                match (got, want) {
                    (None, None) => {}
                    (Some((i, p)), Some((j, q))) => {
                        hits += 1;
                        let (dg, dw) = ((p - c).length(), (q - c).length());
                        assert!((dg - dw).abs() <= 1e-15, "{name} at {c}: distance {dg} vs {dw}");
                        assert!((p - q).length() <= 1e-12, "{name} at {c}: point {p} vs {q}");
                        ties += u64::from(i != j);
                    }
                    _ => panic!("{name} at {c}: patch {got:?}, whole mesh {want:?}"),
                }
            }
            println!(
                "{name}: {queries} queries, {hits} in reach, {ties} ties, {} gathers",
                patch.gathers
            );
            assert!(
                hits > queries / 4,
                "{name}: the walk should often touch ({hits} of {queries})"
            );
            // The walk moves ~3 um a step (at most 4.2 um): one gather per margin / 4.2 um.
            let steps_per_gather = (PATCH_MARGIN_M[0] / 4.3e-6).floor() as u64;
            assert!(
                patch.gathers <= queries / steps_per_gather.max(2),
                "{name}: {} gathers for {queries} queries",
                patch.gathers
            );
        }
    }
}
