//! The mesh as MEPP2 holds it for CMDM: a CGAL `Surface_mesh` built face by face from the
//! vertex and triangle lists (MEPP2 `Filters/Generic/mesh_from_vector_representation.hpp`).
//! A face CGAL's `Euler::add_face` refuses (a non-manifold vertex or edge, a repeated
//! corner) is retried with copies of its offending vertices, which become vertices of their
//! own: the neighbourhoods, the matching and the mean over vertices all see them, so this
//! module makes the same copies in the same order. Each vertex's ring of incident edges, with
//! the face on either side, is what the curvature and the neighbourhoods walk.

use std::collections::HashMap;

use glam::DVec3;

/// One edge around a vertex `v`: the other end `u`, the face on the `u -> v` side (CGAL's
/// `face(h)` for the halfedge `h` whose target is `v`) and the face on the `v -> u` side
/// (`face(opposite(h))`). `None` is CGAL's null face: a border.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Incident {
    pub other: u32,
    pub face_in: Option<u32>,
    pub face_out: Option<u32>,
}

pub(crate) struct Surface {
    pub positions: Vec<DVec3>,
    /// sRGB colour of each vertex.
    pub colours: Vec<[f32; 3]>,
    /// The input position each vertex stands for (a copy stands for the vertex it copies).
    pub origin: Vec<u32>,
    /// Corners of each face, in the order CGAL walks them from `halfedge(f)`.
    pub faces: Vec<[u32; 3]>,
    /// CGAL's face normal (`calculate_face_normal`): NaN for a face of zero area.
    pub normals: Vec<DVec3>,
    pub rings: Vec<Vec<Incident>>,
}

/// The incremental topology `add_face` checks against: the face on each directed edge.
struct Builder {
    directed: HashMap<(u32, u32), u32>,
    neighbours: Vec<Vec<u32>>,
}

impl Builder {
    fn edge_exists(&self, a: u32, b: u32) -> bool {
        self.directed.contains_key(&(a, b)) || self.directed.contains_key(&(b, a))
    }

    fn is_isolated(&self, v: u32) -> bool {
        self.neighbours[v as usize].is_empty()
    }

    /// CGAL `is_border(v)`: some incident edge lacks a face on one side.
    fn is_border(&self, v: u32) -> bool {
        self.neighbours[v as usize]
            .iter()
            .any(|&w| !(self.directed.contains_key(&(v, w)) && self.directed.contains_key(&(w, v))))
    }

    /// CGAL `Euler::add_face`'s refusals: a repeated vertex, a vertex that is neither
    /// isolated nor on a border, or a directed edge that already has a face.
    fn can_add(&self, f: [u32; 3]) -> bool {
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            return false;
        }
        (0..3).all(|i| {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            (self.is_isolated(a) || self.is_border(a)) && !self.directed.contains_key(&(a, b))
        })
    }

    fn add(&mut self, f: [u32; 3], id: u32) {
        for i in 0..3 {
            let (a, b) = (f[i], f[(i + 1) % 3]);
            if !self.edge_exists(a, b) {
                self.neighbours[a as usize].push(b);
                self.neighbours[b as usize].push(a);
            }
            self.directed.insert((a, b), id);
        }
    }
}

/// Which of `triangles` (over `vertices` vertices) MEPP2's mesh building takes as they are,
/// in order, without copying a vertex: the rest are the faces that make an edge or a vertex
/// non-manifold (or repeat a corner).
pub(crate) fn faces_taken_as_they_are(vertices: usize, triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut b = Builder {
        directed: HashMap::with_capacity(triangles.len() * 3),
        neighbours: vec![Vec::new(); vertices],
    };
    let mut added = 0;
    triangles
        .iter()
        .map(|&f| {
            let ok = b.can_add(f);
            if ok {
                b.add(f, added);
                added += 1;
            }
            ok
        })
        .collect()
}

impl Surface {
    /// `positions`/`colours` of the input vertices and its triangles (input indices).
    /// Vertices no triangle uses are left out (MEPP2 cannot walk around them); `origin`
    /// maps back.
    pub(crate) fn build(
        positions: &[DVec3],
        colours: &[[f32; 3]],
        triangles: &[[u32; 3]],
    ) -> Surface {
        // Compacted in input order (MEPP2 reads the compacted file in order).
        let mut used = vec![false; positions.len()];
        for t in triangles {
            for &p in t {
                used[p as usize] = true;
            }
        }
        let mut index = vec![u32::MAX; positions.len()];
        let mut s = Surface {
            positions: Vec::new(),
            colours: Vec::new(),
            origin: Vec::new(),
            faces: Vec::new(),
            normals: Vec::new(),
            rings: Vec::new(),
        };
        for (p, _) in used.iter().enumerate().filter(|(_, u)| **u) {
            index[p] = s.positions.len() as u32;
            s.positions.push(positions[p]);
            s.colours.push(colours[p]);
            s.origin.push(p as u32);
        }
        let local = |p: u32| index[p as usize];

        let mut b = Builder {
            directed: HashMap::with_capacity(triangles.len() * 3),
            neighbours: vec![Vec::new(); s.positions.len()],
        };
        for t in triangles {
            let mut f = t.map(local);
            if !b.can_add(f) {
                // mesh_from_vector_representation: copy each corner whose vertex is
                // non-manifold or whose outgoing edge already has a face; if none is at
                // fault, copy them all.
                let mut copied = false;
                for i in 0..3 {
                    let (a, n) = (f[i], f[(i + 1) % 3]);
                    let taken = b.directed.contains_key(&(a, n));
                    if (!b.is_isolated(a) && !b.is_border(a)) || taken {
                        f[i] = s.copy_vertex(a, &mut b);
                        copied = true;
                    }
                }
                if !copied {
                    for c in &mut f {
                        *c = s.copy_vertex(*c, &mut b);
                    }
                }
                if !b.can_add(f) {
                    // MEPP2 prints "failed to create one face" and goes on without it.
                    continue;
                }
            }
            b.add(f, s.faces.len() as u32);
            s.faces.push(f);
        }
        s.normals = s.faces.iter().map(|&f| s.face_normal(f)).collect();
        s.rings = (0..s.positions.len() as u32)
            .map(|v| {
                b.neighbours[v as usize]
                    .iter()
                    .map(|&u| Incident {
                        other: u,
                        face_in: b.directed.get(&(u, v)).copied(),
                        face_out: b.directed.get(&(v, u)).copied(),
                    })
                    .collect()
            })
            .collect();
        s
    }

    fn copy_vertex(&mut self, v: u32, b: &mut Builder) -> u32 {
        let id = self.positions.len() as u32;
        self.positions.push(self.positions[v as usize]);
        self.colours.push(self.colours[v as usize]);
        self.origin.push(self.origin[v as usize]);
        b.neighbours.push(Vec::new());
        id
    }

    /// CGAL `unit_normal(p1, p2, p0)`: the normal of (p1, p2, p0), NaN when it is zero.
    fn face_normal(&self, f: [u32; 3]) -> DVec3 {
        let [p0, p1, p2] = f.map(|v| self.positions[v as usize]);
        let n = (p2 - p1).cross(p0 - p1);
        n / n.length_squared().sqrt()
    }

    /// Largest side of the bounding box (MEPP2 `get_max_bb_size`).
    pub(crate) fn max_bb_size(&self) -> f64 {
        let (lo, hi) = self.bounds();
        (hi - lo).max_element()
    }

    pub(crate) fn bounds(&self) -> (DVec3, DVec3) {
        self.positions.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_positions(n: usize) -> Vec<DVec3> {
        (0..n)
            .map(|i| DVec3::new(i as f64, (i * i % 7) as f64, 0.0))
            .collect()
    }

    #[test]
    fn a_manifold_pair_of_triangles_keeps_its_vertices_and_borders() {
        let p = grid_positions(4);
        let s = Surface::build(&p, &[[0.0; 3]; 4], &[[0, 1, 2], [0, 2, 3]]);
        assert_eq!(s.positions.len(), 4);
        assert_eq!(s.faces.len(), 2);
        // Vertex 0 sees 1, 2, 3; the edge 0-2 is interior (a face on each side).
        let inner = s.rings[0].iter().find(|i| i.other == 2).unwrap();
        assert!(inner.face_in.is_some() && inner.face_out.is_some());
        let border = s.rings[0].iter().find(|i| i.other == 1).unwrap();
        assert!(border.face_in.is_none() && border.face_out == Some(0));
    }

    #[test]
    fn a_third_face_on_an_edge_gets_copied_vertices_and_unused_ones_go() {
        // Three triangles on the edge 0-1 (a non-manifold edge); vertex 5 is unused.
        let p = grid_positions(6);
        let s = Surface::build(&p, &[[0.0; 3]; 6], &[[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
        assert_eq!(s.faces.len(), 3);
        // The third face reuses the directed edge 0 -> 1 of the first: its corner 0 is copied
        // (1 is still on a border, 4 is isolated), giving 5 used vertices plus one copy.
        assert_eq!(s.positions.len(), 6);
        assert_eq!(s.origin[5], 0);
        assert_eq!(s.faces[2], [5, 1, 4]);
        assert!(!s.origin.contains(&5));
        for (v, &o) in s.origin.iter().enumerate() {
            assert_eq!(s.positions[v], p[o as usize]);
        }
    }

    #[test]
    fn zero_area_faces_have_nan_normals() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0, DVec3::Y];
        let s = Surface::build(&p, &[[0.0; 3]; 4], &[[0, 1, 2], [0, 1, 3]]);
        assert!(s.normals[0].is_nan());
        assert!(
            (s.normals[1] - DVec3::Z).length() < 1e-12
                || (s.normals[1] + DVec3::Z).length() < 1e-12
        );
    }
}
