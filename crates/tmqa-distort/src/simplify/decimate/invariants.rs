//! Checks of the decimator's own invariants, as meshoptimizer's simplifier
//! asserts its own: after every collapse, the faces around the merged vertex turned no more
//! than [`MIN_NORMAL_COS`] allows and kept their UV orientation, the collapse kept the surface
//! manifold where the link condition promised it, and the merged vertex's wedges and colour
//! are consistent; at every snapshot, the whole working mesh (live faces, adjacency, wedges,
//! colours, no duplicated faces). They cost a pass over the ring per collapse and over the
//! mesh per level, so they run only in a debug build or when `TMQA_DECIMATOR_INVARIANTS=1`
//! (scripts/test sets it for a release run of the simplifier's tests: a debug build of the
//! crate and its dependencies would cost CI five minutes of compiling for 15 s of tests).

use std::collections::HashMap;
use std::sync::OnceLock;

use super::{Decimator, FaceShape, Kind, Plan, Scratch, MIN_NORMAL_COS};

/// Whether the decimator checks its invariants: in a debug build, or when the environment
/// says `TMQA_DECIMATOR_INVARIANTS=1` (read once).
pub(crate) fn checked() -> bool {
    static REQUESTED: OnceLock<bool> = OnceLock::new();
    cfg!(debug_assertions)
        || *REQUESTED
            .get_or_init(|| std::env::var_os("TMQA_DECIMATOR_INVARIANTS").is_some_and(|v| v == "1"))
}

/// What a collapse is checked against, taken before it is performed.
pub(super) struct Before {
    ring: Vec<(u32, FaceShape)>,
    /// The link condition held (a and b share no neighbour but the far corners of the
    /// collapsed edge's faces), nothing was folded away and no edge at a or b had more than
    /// two faces: the surface around the merged vertex must stay manifold.
    keeps_manifold: bool,
}

impl Decimator<'_> {
    pub(super) fn before_collapse(&self, a: u32, b: u32, s: &Scratch) -> Before {
        let ring = s
            .ring_faces
            .iter()
            .map(|&f| (f, self.face_shape[f as usize]))
            .collect();
        let (mut around_a, mut around_b) = (Vec::new(), Vec::new());
        self.collect_neighbours(a, &mut around_a);
        self.collect_neighbours(b, &mut around_b);
        let far_corners: Vec<u32> = s
            .edge_faces
            .iter()
            .flat_map(|&f| self.face_vertices[f as usize])
            .filter(|&v| v != a && v != b)
            .collect();
        let link_holds = around_a
            .iter()
            .filter(|v| **v != b && around_b.contains(v))
            .all(|v| far_corners.contains(v));
        let manifold_before =
            self.largest_edge_valence(a) <= 2 && self.largest_edge_valence(b) <= 2;
        Before {
            ring,
            keeps_manifold: link_holds && s.folded_faces.is_empty() && manifold_before,
        }
    }

    /// The most live faces on one edge at `vertex`.
    fn largest_edge_valence(&self, vertex: u32) -> usize {
        let mut count: HashMap<u32, usize> = HashMap::new();
        for &f in &self.vertex_faces[vertex as usize] {
            for v in self.face_vertices[f as usize] {
                if v != vertex {
                    *count.entry(v).or_default() += 1;
                }
            }
        }
        count.into_values().max().unwrap_or(0)
    }

    pub(super) fn check_collapse(&self, before: &Before, survivor: u32, plan: &Plan) {
        let sv = survivor as usize;
        for &(f, shape) in &before.ring {
            let after = self.face_shape[f as usize];
            assert!(
                self.face_alive[f as usize],
                "ring face {f} died in a collapse"
            );
            if let (Some(n0), Some(n1)) = (shape.unit_normal, after.unit_normal) {
                assert!(
                    n0.dot(n1) >= MIN_NORMAL_COS - 1e-9,
                    "face {f} turned by more than the limit (cos {})",
                    n0.dot(n1)
                );
            }
            assert!(after.normal_length > 0.0, "face {f} became degenerate");
            if shape.uv_area.abs() > 1e-6 * shape.normal_length {
                assert!(
                    shape.uv_area * after.uv_area > 0.0,
                    "face {f}'s UV triangle flipped"
                );
            }
        }
        if before.keeps_manifold {
            assert!(
                self.largest_edge_valence(survivor) <= 2,
                "a collapse that kept the link condition made a non-manifold edge at vertex {survivor}"
            );
        }
        if plan.locked.is_some() {
            assert_eq!(self.position[sv], plan.position, "a locked vertex moved");
        }
        for &f in &self.vertex_faces[sv] {
            let f = f as usize;
            assert!(
                self.face_alive[f],
                "vertex {survivor} lists the dead face {f}"
            );
            let c = self.face_vertices[f]
                .iter()
                .position(|&v| v == survivor)
                .unwrap_or_else(|| {
                    panic!("vertex {survivor} lists face {f}, which does not use it")
                });
            let wedge = self.face_wedges[f][c];
            for &g in &self.vertex_faces[sv] {
                for k in 0..3 {
                    if self.face_wedges[g as usize][k] == wedge {
                        assert_eq!(
                            self.face_vertices[g as usize][k], survivor,
                            "wedge {wedge} of vertex {survivor} is used at another vertex"
                        );
                    }
                }
            }
        }
        self.check_colour(sv);
    }

    /// A live vertex's colour is in [0, 1], and a vertex that never moved has its source colour.
    fn check_colour(&self, v: usize) {
        let Some(colour) = self.colour.get(v) else {
            return;
        };
        assert!(
            colour.cmpge(glam::DVec3::ZERO).all() && colour.cmple(glam::DVec3::ONE).all(),
            "vertex {v} has the colour {colour}"
        );
        if !self.moved[v] {
            assert_eq!(
                colour.as_vec3(),
                self.source.colors[v],
                "vertex {v} never moved but its colour changed"
            );
        }
    }

    /// The whole working mesh: live faces counted, each with three distinct live vertices that
    /// list it, no vertex listing a dead face, every wedge at one vertex, finite positions and
    /// UVs, consistent colours, and no face duplicated (facing the same way) that the source
    /// did not already duplicate.
    pub(super) fn check_invariants(&self) {
        let live: Vec<usize> = (0..self.face_vertices.len())
            .filter(|&f| self.face_alive[f])
            .collect();
        assert_eq!(live.len(), self.face_count, "the face count is off");
        let mut wedge_vertex: HashMap<u32, u32> = HashMap::new();
        for &f in &live {
            let v = self.face_vertices[f];
            assert!(
                v[0] != v[1] && v[1] != v[2] && v[0] != v[2],
                "face {f} repeats a vertex: {v:?}"
            );
            for (c, &corner) in v.iter().enumerate() {
                let vertex = corner as usize;
                assert_ne!(
                    self.kind[vertex],
                    Kind::Removed,
                    "face {f} uses a removed vertex"
                );
                assert!(
                    self.vertex_faces[vertex].contains(&(f as u32)),
                    "vertex {vertex} does not list its face {f}"
                );
                assert!(
                    self.position[vertex].is_finite(),
                    "vertex {vertex} is not finite"
                );
                let wedge = self.face_wedges[f][c];
                assert!(
                    self.wedge_uv[wedge as usize].is_finite(),
                    "wedge {wedge}'s UV is not finite"
                );
                let at = *wedge_vertex.entry(wedge).or_insert(corner);
                assert_eq!(
                    at, corner,
                    "wedge {wedge} is used at vertices {at} and {corner}"
                );
                self.check_colour(vertex);
            }
        }
        let listed: usize = self.vertex_faces.iter().map(Vec::len).sum();
        assert_eq!(listed, 3 * live.len(), "the vertices list dead faces");
        assert!(
            self.duplicated_faces(live.iter().map(|&f| self.face_vertices[f]))
                <= self.duplicated_faces(
                    self.source
                        .triangles
                        .iter()
                        .map(|t| t.position)
                        .filter(|p| p[0] != p[1] && p[1] != p[2] && p[0] != p[2])
                ),
            "the collapses made two faces copies of one another"
        );
    }

    /// How many faces repeat another one facing the same way (the same vertices in the same
    /// cyclic order).
    fn duplicated_faces(&self, faces: impl Iterator<Item = [u32; 3]>) -> usize {
        let mut keys: Vec<[u32; 3]> = faces
            .map(|v| {
                let r = (0..3).min_by_key(|&r| v[r]).expect("three corners");
                [v[r], v[(r + 1) % 3], v[(r + 2) % 3]]
            })
            .collect();
        let all = keys.len();
        keys.sort_unstable();
        keys.dedup();
        all - keys.len()
    }
}

#[cfg(test)]
mod tests {
    use super::super::Decimator;
    use tmqa_mesh::procedural;

    /// The working mesh of the coloured pebble after `corrupt`, checked.
    fn check_corrupted(corrupt: impl FnOnce(&mut Decimator)) {
        let mesh = procedural::coloured_pebble(24, 12);
        let mut decimator = Decimator::new(&mesh);
        corrupt(&mut decimator);
        decimator.check_invariants();
    }

    #[test]
    fn a_fresh_working_mesh_passes() {
        check_corrupted(|_| {});
    }

    #[test]
    #[should_panic(expected = "is used at vertices")]
    fn a_wedge_moved_to_another_vertex_is_caught() {
        check_corrupted(|d| d.face_wedges[0][0] = d.face_wedges[0][1]);
    }

    #[test]
    #[should_panic(expected = "the face count is off")]
    fn a_face_lost_from_the_count_is_caught() {
        check_corrupted(|d| d.face_alive[3] = false);
    }

    #[test]
    #[should_panic(expected = "never moved but its colour changed")]
    fn a_colour_changed_without_a_collapse_is_caught() {
        check_corrupted(|d| d.colour[5].x = 1.0 - d.colour[5].x);
    }

    #[test]
    #[should_panic(expected = "copies of one another")]
    fn a_duplicated_face_is_caught() {
        // The last face made a copy of the first, its vertices' face lists kept right.
        check_corrupted(|d| {
            let (first, wedges) = (d.face_vertices[0], d.face_wedges[0]);
            let far = d.face_vertices.len() - 1;
            for (c, &v) in first.iter().enumerate() {
                let old = d.face_vertices[far][c];
                d.vertex_faces[old as usize].retain(|&f| f as usize != far);
                d.vertex_faces[v as usize].push(far as u32);
            }
            d.face_vertices[far] = first;
            d.face_wedges[far] = wedges;
        });
    }
}
