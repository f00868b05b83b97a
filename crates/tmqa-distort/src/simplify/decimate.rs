//! The progressive edge-collapse pass: working mesh, collapse evaluation and execution,
//! snapshots. See the module documentation of [`super`] for the method.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use glam::{DVec2, DVec3, Vec2, Vec3};
use rayon::prelude::*;
use tmqa_mesh::{Mesh, Triangle};

use super::quadric::{ColourQuadric, Quadric3, Quadric5};

mod invariants;
pub(super) use invariants::checked as invariants_checked;

/// Multiplier on the UV scale that makes one UV unit worth its length on the surface.
const UV_WEIGHT: f64 = 1.0;
/// Weights of a constrained edge's perpendicular plane, times its squared length (the face
/// quadrics are weighted by area, so both are squared lengths). A border is a silhouette, so
/// it is held hard: a light plane lets an open rim drift in the render. A UV seam or material
/// boundary only has to keep charts apart (the wedges' UVs are held to their chart's outline,
/// see [`Decimator::solve_uvs`]), and a light plane lets the surface be followed. The
/// measurements behind both values: bench/notes.md, "Decimator weights".
const BORDER_WEIGHT: f64 = 1000.0;
const SEAM_WEIGHT: f64 = 0.1;
/// What a vertex colour error is worth in position units (the bounding-box diagonal being 1):
/// a colour off by 1 (black for white, linear light) costs like a vertex off the surface by
/// this much. Weighing colours like positions (1) seems natural on a unit-size model, but a
/// scan's colours vary from vertex to vertex (texture detail, noise), so at 1 the colour
/// error outweighs the geometry, and far below this the colours drift instead (the sweep:
/// bench/notes.md, "Decimator weights").
const COLOUR_WEIGHT: f64 = 0.03;
/// MeshLab's `qualitythr`: collapses that leave a triangle of worse shape quality cost more.
const QUALITY_THRESHOLD: f64 = 0.3;
/// A collapse leaving a triangle of shape quality below this is degenerate and rejected.
const DEGENERATE_QUALITY: f64 = 1e-4;
/// Cosine of the largest turn of a surviving triangle's normal (about 78 degrees).
const MIN_NORMAL_COS: f64 = 0.2;
/// Weight of the surface that a collapse folding faces away removes (see
/// [`Decimator::find_folds`]): each folded face costs its area times its longest squared edge
/// times this, a quadric-like error (area times squared distance) for surface whose points are
/// now about an edge length from what remains. Without it closing handles is free in quadric
/// terms and the surface's Hausdorff distance grows several-fold (bench/notes.md, "Decimator
/// weights").
const FOLD_WEIGHT: f64 = 1.0;
/// Weight of the squared squared edge length added to every cost: it orders collapses whose
/// quadric error is zero (planar, linearly textured regions) from the shortest edge up, so
/// such regions are decimated evenly. Tiny, so that it never outweighs a real error.
const LENGTH_TIE_BREAK: f64 = 1e-6;

/// What a vertex may do. The order matters: merging two vertices gives the larger kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// Interior of one chart: any collapse.
    Free,
    /// On exactly two constrained edges (a border, a seam or a material boundary): moves only
    /// along that curve.
    Curve,
    /// A curve's end or a junction of curves: kept in place while it absorbs a neighbour or
    /// collapses into another locked vertex along a constrained edge (when all its wedges
    /// continue into that vertex's wedges), or moved like a curve vertex when that is cheaper
    /// (see [`Decimator::evaluate`]).
    Locked,
    /// Non-manifold: never moves, never collapses into another vertex.
    Pinned,
    /// Collapsed into another vertex.
    Removed,
}

/// A heap entry: the collapse of edge (a, b), a < b, as evaluated when both vertices had
/// the recorded versions.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    cost: f64,
    a: u32,
    b: u32,
    version_a: u32,
    version_b: u32,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    /// Reversed, so that `BinaryHeap` (a max-heap) pops the cheapest edge first, and among
    /// equal costs the one with the smallest vertex indices.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| (other.a, other.b).cmp(&(self.a, self.b)))
    }
}

/// A wedge touched by a collapse, and the group of wedges it merges with.
#[derive(Clone, Copy, Debug)]
struct WedgeSlot {
    wedge: u32,
    on_a: bool,
    group: usize,
}

/// Wedges that become one wedge of the merged vertex.
#[derive(Clone, Copy, Debug, Default)]
struct WedgeGroup {
    quadric: Quadric5,
    /// The locked vertex's UV when the group holds its wedge, else the solved one.
    uv: DVec2,
    /// The wedge that survives: the locked vertex's, else the smallest index.
    representative: u32,
    locked: bool,
    /// Whether the UV is held to the chart's outline: a group of one wedge (the far side of
    /// a seam at a moving vertex, which merges with nothing) slides towards its outline
    /// neighbours' UVs; two wedges merging along a seam stay on the segment between them.
    on_outline: bool,
    /// The UVs it may slide towards.
    outline: [Option<DVec2>; 2],
}

/// Buffers reused by every evaluation; after a successful [`Decimator::evaluate`] they
/// describe the collapse that [`Decimator::execute`] performs.
#[derive(Default)]
struct Scratch {
    edge_faces: Vec<u32>,
    /// Faces around a and b that survive the collapse.
    ring_faces: Vec<u32>,
    /// Pairs of faces around a and b that the collapse folds onto each other back to back
    /// (closing a handle); they go with the edge's faces (see [`Decimator::find_folds`]).
    folded_faces: Vec<u32>,
    /// The error of the surface that the folded faces take away (see [`FOLD_WEIGHT`]).
    fold_error: f64,
    /// The neighbours of a vertex whose edges are being pushed.
    star: Vec<u32>,
    slots: Vec<WedgeSlot>,
    groups: Vec<WedgeGroup>,
    /// Index into `groups` of each provisional group of `slots`, while grouping.
    group_index: Vec<usize>,
    /// The sorted vertices of each ring face once a and b are merged, while folds are sought.
    merged_keys: Vec<[u32; 3]>,
    /// The collapse joins two seam vertices by an edge inside their chart (see
    /// [`Decimator::topology_allows`]).
    chart_pinch: bool,
    /// The collapsed edge is constrained (a border, seam or material boundary).
    along_curve: bool,
    /// (vertex, wedge) of the corners next to a wedge, while its outline is sought.
    wedge_corners: Vec<(u32, u32)>,
    /// `slots` and `groups` of the plan that moves a locked end, while the one keeping it
    /// is evaluated (see [`Decimator::evaluate`]).
    moving_slots: Vec<WedgeSlot>,
    moving_groups: Vec<WedgeGroup>,
}

/// What [`Decimator::ring_quality`] compares a face with after a collapse, kept per face
/// because faces are compared far more often than they change (several million comparisons
/// for the 100k faces of the shared smithsonian scan).
#[derive(Clone, Copy, Debug)]
struct FaceShape {
    /// `None` for a face of zero area.
    unit_normal: Option<DVec3>,
    /// Twice the area.
    normal_length: f64,
    /// Twice the signed UV area.
    uv_area: f64,
}

/// The outcome of a valid collapse evaluation.
#[derive(Clone, Copy, Debug)]
struct Plan {
    cost: f64,
    position: DVec3,
    /// The locked end, if any: it survives unchanged.
    locked: Option<u32>,
    /// The merged vertex's colour (zero for a mesh without colours).
    colour: DVec3,
}

/// The snapshots still to take, largest target first.
struct Levels<'t> {
    targets: &'t [usize],
    /// Indices into `targets`, by decreasing target.
    order: Vec<usize>,
    next: usize,
    meshes: Vec<Option<Mesh>>,
}

impl<'t> Levels<'t> {
    fn new(targets: &'t [usize]) -> Self {
        let mut order: Vec<usize> = (0..targets.len()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(targets[i]));
        Levels {
            targets,
            order,
            next: 0,
            meshes: vec![None; targets.len()],
        }
    }

    fn done(&self) -> bool {
        self.next == self.order.len()
    }

    /// Snapshots every level whose target the face count has reached.
    fn take_due(&mut self, decimator: &Decimator) {
        while !self.done() && decimator.face_count <= self.targets[self.order[self.next]] {
            if invariants::checked() {
                decimator.check_invariants();
            }
            self.meshes[self.order[self.next]] = Some(decimator.snapshot());
            self.next += 1;
        }
    }

    /// Gives the remaining levels the current mesh (no valid collapse was left).
    fn finish(mut self, decimator: &Decimator) -> Vec<Mesh> {
        if !self.done() {
            if invariants::checked() {
                decimator.check_invariants();
            }
            let last = decimator.snapshot();
            for &i in &self.order[self.next..] {
                self.meshes[i] = Some(last.clone());
            }
        }
        self.meshes
            .into_iter()
            .map(|m| m.expect("every level snapshotted"))
            .collect()
    }
}

pub(crate) struct Decimator<'m> {
    source: &'m Mesh,
    /// Positions are worked on as `(p - centre) / scale`, the bounding-box diagonal being 1.
    centre: DVec3,
    scale: f64,
    /// Working UV = source UV times this (see [`UV_WEIGHT`]).
    uv_scale: f64,

    position: Vec<DVec3>,
    kind: Vec<Kind>,
    /// On an edge of one face (the surface's border, not a seam).
    on_border: Vec<bool>,
    version: Vec<u32>,
    moved: Vec<bool>,
    curve_quadric: Vec<Quadric3>,
    vertex_faces: Vec<Vec<u32>>,

    wedge_uv: Vec<DVec2>,
    wedge_quadric: Vec<Quadric5>,
    wedge_source_uv: Vec<u32>,
    wedge_moved: Vec<bool>,

    /// Per vertex, the working colour and its [`ColourQuadric`]; both empty for a mesh
    /// without colours.
    colour: Vec<DVec3>,
    colour_quadric: Vec<ColourQuadric>,

    face_vertices: Vec<[u32; 3]>,
    face_wedges: Vec<[u32; 3]>,
    face_material: Vec<u32>,
    face_alive: Vec<bool>,
    face_shape: Vec<FaceShape>,
    face_count: usize,
}

impl<'m> Decimator<'m> {
    /// Builds the working mesh: wedges, quadrics, vertex kinds. Triangles that repeat a
    /// position index (zero area, invisible) are dropped.
    pub(crate) fn new(source: &'m Mesh) -> Self {
        let bounds = source.bounds();
        let centre = bounds.center.as_dvec3();
        let diagonal = (bounds.max - bounds.min).as_dvec3().length();
        let scale = if diagonal > 0.0 { diagonal } else { 1.0 };
        let position: Vec<DVec3> = source
            .positions
            .iter()
            .map(|p| (p.as_dvec3() - centre) / scale)
            .collect();

        let mut wedge_ids: HashMap<(u32, u32, u32), u32> = HashMap::new();
        let mut wedge_source_uv = Vec::new();
        let mut face_vertices = Vec::with_capacity(source.triangles.len());
        let mut face_wedges = Vec::with_capacity(source.triangles.len());
        let mut face_material = Vec::with_capacity(source.triangles.len());
        for t in &source.triangles {
            let [p0, p1, p2] = t.position;
            if p0 == p1 || p1 == p2 || p0 == p2 {
                continue;
            }
            let wedges = std::array::from_fn(|c| {
                *wedge_ids
                    .entry((t.position[c], t.uv[c], t.material))
                    .or_insert_with(|| {
                        wedge_source_uv.push(t.uv[c]);
                        wedge_source_uv.len() as u32 - 1
                    })
            });
            face_vertices.push(t.position);
            face_wedges.push(wedges);
            face_material.push(t.material);
        }
        let face_count = face_vertices.len();

        let (surface_area, uv_area) =
            face_vertices
                .iter()
                .zip(&face_wedges)
                .fold((0.0, 0.0), |(s, u), (v, w)| {
                    let [a, b, c] = v.map(|i| position[i as usize]);
                    let [ta, tb, tc] =
                        w.map(|i| source.uvs[wedge_source_uv[i as usize] as usize].as_dvec2());
                    (
                        s + 0.5 * (b - a).cross(c - a).length(),
                        u + 0.5 * (tb - ta).perp_dot(tc - ta).abs(),
                    )
                });
        let uv_scale = UV_WEIGHT
            * if uv_area > 0.0 {
                (surface_area / uv_area).sqrt()
            } else {
                1.0
            };
        let wedge_uv: Vec<DVec2> = wedge_source_uv
            .iter()
            .map(|&i| source.uvs[i as usize].as_dvec2() * uv_scale)
            .collect();

        let mut wedge_quadric = vec![Quadric5::default(); wedge_uv.len()];
        let mut vertex_faces = vec![Vec::new(); position.len()];
        for (f, (v, w)) in face_vertices.iter().zip(&face_wedges).enumerate() {
            let corners =
                std::array::from_fn(|c| (position[v[c] as usize], wedge_uv[w[c] as usize]));
            let [a, b, c] = corners.map(|(p, _)| p);
            let quadric = Quadric5::triangle(corners, 0.5 * (b - a).cross(c - a).length());
            for c in 0..3 {
                wedge_quadric[w[c] as usize] += &quadric;
                vertex_faces[v[c] as usize].push(f as u32);
            }
        }

        let colour: Vec<DVec3> = source.colors.iter().map(|c| c.as_dvec3()).collect();
        let mut colour_quadric = vec![ColourQuadric::default(); colour.len()];
        if !colour.is_empty() {
            for v in &face_vertices {
                let corners = v.map(|i| position[i as usize]);
                let [a, b, c] = corners;
                let area = 0.5 * (b - a).cross(c - a).length();
                let quadric = ColourQuadric::triangle(
                    corners,
                    v.map(|i| colour[i as usize]),
                    area * COLOUR_WEIGHT * COLOUR_WEIGHT,
                );
                for &i in v {
                    colour_quadric[i as usize] += &quadric;
                }
            }
        }

        let mut decimator = Decimator {
            source,
            centre,
            scale,
            uv_scale,
            kind: vec![Kind::Free; position.len()],
            on_border: vec![false; position.len()],
            version: vec![0; position.len()],
            moved: vec![false; position.len()],
            curve_quadric: vec![Quadric3::default(); position.len()],
            position,
            vertex_faces,
            wedge_moved: vec![false; wedge_uv.len()],
            wedge_uv,
            wedge_quadric,
            wedge_source_uv,
            colour,
            colour_quadric,
            face_alive: vec![true; face_count],
            face_shape: Vec::new(),
            face_vertices,
            face_wedges,
            face_material,
            face_count,
        };
        decimator.classify_vertices();
        decimator.face_shape = (0..face_count as u32)
            .map(|f| decimator.current_shape(f))
            .collect();
        decimator
    }

    /// Every edge of the live faces, as (a, b, face) with a < b, sorted.
    fn edges(&self) -> Vec<(u32, u32, u32)> {
        let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * self.face_count);
        for (f, v) in self
            .face_vertices
            .iter()
            .enumerate()
            .filter(|&(f, _)| self.face_alive[f])
        {
            for c in 0..3 {
                let (a, b) = (v[c], v[(c + 1) % 3]);
                edges.push((a.min(b), a.max(b), f as u32));
            }
        }
        edges.sort_unstable();
        edges
    }

    /// Sets each vertex's [`Kind`] and adds the perpendicular planes of constrained edges.
    fn classify_vertices(&mut self) {
        let edges = self.edges();
        let n = self.position.len();
        let mut constrained_edges = vec![0u32; n];
        let mut neighbours = vec![0u32; n];
        let mut non_manifold = vec![false; n];
        for group in edges.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            let (a, b) = (group[0].0, group[0].1);
            neighbours[a as usize] += 1;
            neighbours[b as usize] += 1;
            let constrained = match group {
                [_] => {
                    self.on_border[a as usize] = true;
                    self.on_border[b as usize] = true;
                    true
                }
                [(_, _, f), (_, _, g)] => self.corners_differ(*f, *g, a, b),
                _ => {
                    non_manifold[a as usize] = true;
                    non_manifold[b as usize] = true;
                    true
                }
            };
            if !constrained {
                continue;
            }
            constrained_edges[a as usize] += 1;
            constrained_edges[b as usize] += 1;
            let (pa, pb) = (self.position[a as usize], self.position[b as usize]);
            let along = pb - pa;
            for &(_, _, f) in group {
                let Some(perpendicular) = along.cross(self.face_normal(f)).try_normalize() else {
                    continue;
                };
                let weight = if group.len() == 1 {
                    BORDER_WEIGHT
                } else {
                    SEAM_WEIGHT
                };
                let plane = Quadric3::plane(perpendicular, pa, weight * along.length_squared());
                self.curve_quadric[a as usize] += plane;
                self.curve_quadric[b as usize] += plane;
            }
        }
        for v in 0..n {
            let faces = self.vertex_faces[v].len() as u32;
            // A manifold vertex's faces form one fan: closed (as many neighbours as faces) or
            // open (one more neighbour, and then its two border edges are constrained).
            let closed_fan = neighbours[v] == faces;
            let open_fan = neighbours[v] == faces + 1;
            self.kind[v] = match constrained_edges[v] {
                _ if non_manifold[v] => Kind::Pinned,
                0 if closed_fan => Kind::Free,
                2 if closed_fan || open_fan => Kind::Curve,
                _ => Kind::Locked,
            };
        }
    }

    fn wedge_at(&self, face: u32, vertex: u32) -> u32 {
        let f = face as usize;
        let c = self.face_vertices[f]
            .iter()
            .position(|&v| v == vertex)
            .expect("vertex of the face");
        self.face_wedges[f][c]
    }

    fn face_normal(&self, face: u32) -> DVec3 {
        let [a, b, c] = self.face_vertices[face as usize].map(|v| self.position[v as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Runs the pass and returns one mesh per target, in the order of `targets`.
    pub(crate) fn run(mut self, targets: &[usize]) -> Vec<Mesh> {
        let mut levels = Levels::new(targets);
        levels.take_due(&self);
        if !levels.done() {
            let mut heap = self.initial_heap();
            let mut scratch = Scratch::default();
            let mut collapsed_since_rebuild = true;
            while !levels.done() {
                let Some(entry) = heap.pop() else {
                    // Rejected collapses are dropped, and only the edges at a collapse are
                    // re-evaluated; edges rejected elsewhere may have become valid since.
                    if !collapsed_since_rebuild {
                        break;
                    }
                    heap = self.initial_heap();
                    collapsed_since_rebuild = false;
                    continue;
                };
                if !self.is_current(&entry) {
                    continue;
                }
                let Some(plan) = self.evaluate(entry.a, entry.b, &mut scratch) else {
                    continue;
                };
                // The neighbourhood may have changed since the entry was pushed; a collapse
                // that became dearer waits for its turn again.
                if plan.cost > entry.cost * (1.0 + 1e-9) {
                    heap.push(Candidate {
                        cost: plan.cost,
                        ..entry
                    });
                    continue;
                }
                let survivor = self.execute(entry.a, entry.b, plan, &scratch);
                self.push_edges_of(survivor, &mut heap, &mut scratch);
                // Nine popped entries in ten are stale (their edge was re-evaluated since, or
                // is gone). Dropping them in one pass once they outnumber the live edges
                // (about 1.5 per face) keeps the heap small and its pops in cache.
                if heap.len() > 3 * self.face_count {
                    heap.retain(|entry| self.is_current(entry));
                }
                collapsed_since_rebuild = true;
                levels.take_due(&self);
            }
        }
        levels.finish(&self)
    }

    /// Whether neither end of the entry's edge has changed since it was evaluated.
    fn is_current(&self, entry: &Candidate) -> bool {
        let (a, b) = (entry.a as usize, entry.b as usize);
        self.kind[a] != Kind::Removed
            && self.kind[b] != Kind::Removed
            && self.version[a] == entry.version_a
            && self.version[b] == entry.version_b
    }

    /// Every currently valid collapse.
    fn initial_heap(&self) -> BinaryHeap<Candidate> {
        let mut edges = self.edges();
        edges.dedup_by_key(|e| (e.0, e.1));
        let candidates: Vec<Candidate> = edges
            .par_iter()
            .map_init(Scratch::default, |scratch, &(a, b, _)| {
                self.candidate(a, b, scratch)
            })
            .flatten_iter()
            .collect();
        BinaryHeap::from(candidates)
    }

    fn candidate(&self, a: u32, b: u32, scratch: &mut Scratch) -> Option<Candidate> {
        let (a, b) = (a.min(b), a.max(b));
        let plan = self.evaluate(a, b, scratch)?;
        Some(Candidate {
            cost: plan.cost,
            a,
            b,
            version_a: self.version[a as usize],
            version_b: self.version[b as usize],
        })
    }

    fn push_edges_of(&self, vertex: u32, heap: &mut BinaryHeap<Candidate>, scratch: &mut Scratch) {
        let mut star = std::mem::take(&mut scratch.star);
        self.collect_neighbours(vertex, &mut star);
        for &other in &star {
            if let Some(candidate) = self.candidate(vertex, other, scratch) {
                heap.push(candidate);
            }
        }
        scratch.star = star;
    }

    /// The distinct vertices that share a face with `vertex`, sorted.
    fn collect_neighbours(&self, vertex: u32, out: &mut Vec<u32>) {
        out.clear();
        for &f in &self.vertex_faces[vertex as usize] {
            out.extend(
                self.face_vertices[f as usize]
                    .iter()
                    .filter(|&&v| v != vertex),
            );
        }
        out.sort_unstable();
        out.dedup();
    }

    /// Whether collapsing edge (a, b) is allowed and, if so, where the merged vertex goes
    /// and what it costs. Leaves the collapse's faces and wedge groups in `s`.
    ///
    /// A locked end (a junction of charts, a seam's end) is either kept in place or moved like
    /// a curve vertex, whichever valid plan is cheaper. Keeping junctions in place has a floor
    /// on fragmented atlases (every junction of three charts stays a vertex for good), and the
    /// collapses left near it straighten long seams at a large geometric cost. Moving one
    /// keeps every corner on its chart, but the wedges that nothing continues get UVs
    /// re-solved from their own quadrics, so that chart's border shifts a little, which costs
    /// less than the straightened seams (bench/notes.md, "Decimator weights").
    fn evaluate(&self, a: u32, b: u32, s: &mut Scratch) -> Option<Plan> {
        self.topology_allows(a, b, s)?;
        let locked_end =
            self.kind[a as usize] == Kind::Locked || self.kind[b as usize] == Kind::Locked;
        if !locked_end {
            return self.place(a, b, false, s);
        }
        let moving = self.place(a, b, true, s);
        // The moving plan's wedge groups are set aside rather than recomputed if it wins.
        std::mem::swap(&mut s.slots, &mut s.moving_slots);
        std::mem::swap(&mut s.groups, &mut s.moving_groups);
        let kept = self.place(a, b, false, s);
        match (kept, moving) {
            (Some(k), Some(m)) if m.cost >= k.cost => Some(k),
            (_, Some(m)) => {
                std::mem::swap(&mut s.slots, &mut s.moving_slots);
                std::mem::swap(&mut s.groups, &mut s.moving_groups);
                Some(m)
            }
            (kept, None) => kept,
        }
    }

    /// Whether the collapse keeps the curves and the charts' topology and makes no duplicate
    /// face; leaves the edge's faces, the faces it folds away and the other faces around a
    /// and b in `s`.
    fn topology_allows(&self, a: u32, b: u32, s: &mut Scratch) -> Option<()> {
        let (kind_a, kind_b) = (self.kind[a as usize], self.kind[b as usize]);
        if kind_a == Kind::Pinned && kind_b == Kind::Pinned {
            return None;
        }
        s.edge_faces.clear();
        s.ring_faces.clear();
        for &f in &self.vertex_faces[a as usize] {
            if self.face_vertices[f as usize].contains(&b) {
                s.edge_faces.push(f);
            } else {
                s.ring_faces.push(f);
            }
        }
        if s.edge_faces.is_empty() {
            return None;
        }
        s.ring_faces.extend(
            self.vertex_faces[b as usize]
                .iter()
                .filter(|&&f| !self.face_vertices[f as usize].contains(&a)),
        );

        let constrained = match s.edge_faces[..] {
            [f, g] => self.corners_differ(f, g, a, b),
            _ => true,
        };
        let on_curve = |k: Kind| k != Kind::Free;
        // A constrained edge has both ends on curves. An unconstrained edge between two curve
        // vertices pinches together what lies between their curves: next to a border that is
        // the surface itself (a bowtie vertex), rejected; between seams the surface stays
        // manifold and only the chart is pinched at the merged vertex, which keeps one wedge
        // per side. Fragmented atlases need those: at the floor of the shared smithsonian
        // scan without them (7.1k faces) 2/3 of the edges were such pinches.
        s.chart_pinch = !constrained && on_curve(kind_a) && on_curve(kind_b);
        s.along_curve = constrained;
        if s.chart_pinch && (self.on_border[a as usize] || self.on_border[b as usize]) {
            return None;
        }
        let closed_edge = s.edge_faces.len() == 2;
        if s.ring_faces.len() < if closed_edge { 3 } else { 1 } {
            return None;
        }
        if s.edge_faces.len() > 2 {
            return None;
        }
        self.find_folds(a, b, s)
    }

    /// Moves the pairs of ring faces that would have the same three vertices once a and b
    /// are merged to `s.folded_faces`, and sets `s.fold_error`. Such a pair ends up back to
    /// back: the collapse squeezes a tunnel shut (closing a handle) or flattens a thin part
    /// away, and both faces go. `None` when such a pair would face the same way (two copies
    /// of one face, whose removal would leave a hole).
    fn find_folds(&self, a: u32, b: u32, s: &mut Scratch) -> Option<()> {
        let merged = |f: u32| self.face_vertices[f as usize].map(|v| if v == b { a } else { v });
        let sorted = |mut v: [u32; 3]| {
            v.sort_unstable();
            v
        };
        s.folded_faces.clear();
        s.merged_keys.clear();
        s.merged_keys
            .extend(s.ring_faces.iter().map(|&f| sorted(merged(f))));
        let mut i = 0;
        while i < s.ring_faces.len() {
            let key = s.merged_keys[i];
            let Some(j) = (i + 1..s.ring_faces.len()).find(|&j| s.merged_keys[j] == key) else {
                i += 1;
                continue;
            };
            let (vf, vg) = (merged(s.ring_faces[i]), merged(s.ring_faces[j]));
            let same_way = (0..3).any(|r| vg == [vf[r], vf[(r + 1) % 3], vf[(r + 2) % 3]]);
            if same_way {
                return None;
            }
            // j > i: removing j first leaves i where it is.
            for k in [j, i] {
                s.folded_faces.push(s.ring_faces.swap_remove(k));
                s.merged_keys.swap_remove(k);
            }
        }
        s.fold_error = s
            .folded_faces
            .iter()
            .map(|&f| {
                let [p, q, r] = self.face_vertices[f as usize].map(|v| self.position[v as usize]);
                let longest_squared = (q - p)
                    .length_squared()
                    .max((r - q).length_squared())
                    .max((p - r).length_squared());
                FOLD_WEIGHT * 0.5 * (q - p).cross(r - p).length() * longest_squared
            })
            .sum();
        Some(())
    }

    /// Groups the wedges and places the merged vertex, with locked vertices kept in place
    /// or, with `move_locked`, free to move like curve vertices (pinned ones always stay).
    /// Needs the faces that [`Decimator::topology_allows`] left in `s`.
    fn place(&self, a: u32, b: u32, move_locked: bool, s: &mut Scratch) -> Option<Plan> {
        let (kind_a, kind_b) = (self.kind[a as usize], self.kind[b as usize]);
        // A curve vertex stays on its curve when a free vertex collapses into it.
        let curve_with_free = matches!(
            (kind_a, kind_b),
            (Kind::Curve, Kind::Free) | (Kind::Free, Kind::Curve)
        );
        let fixed = |k: Kind| {
            k == Kind::Pinned
                || (k == Kind::Locked && !move_locked)
                || (curve_with_free && k == Kind::Curve)
        };
        let locked = match (fixed(kind_a), fixed(kind_b)) {
            (false, false) => {
                self.group_wedges(a, b, None, s)?;
                None
            }
            (true, false) => Some(a)
                .filter(|&v| self.group_wedges(a, b, Some(v), s).is_some())?
                .into(),
            (false, true) => Some(b)
                .filter(|&v| self.group_wedges(a, b, Some(v), s).is_some())?
                .into(),
            (true, true) => {
                // Two locked ends (at most one pinned): one moves into the other, which keeps
                // its position and UVs; b into a is tried first, for a deterministic choice.
                let kept: &[u32] = match (kind_a, kind_b) {
                    (Kind::Pinned, _) => &[a],
                    (_, Kind::Pinned) => &[b],
                    _ => &[a, b],
                };
                Some(
                    kept.iter()
                        .copied()
                        .find(|&v| self.group_wedges(a, b, Some(v), s).is_some())?,
                )
            }
        };

        let (pa, pb) = (self.position[a as usize], self.position[b as usize]);
        let curve = self.curve_quadric[a as usize] + self.curve_quadric[b as usize];
        let colour_quadric = self.merged_colour_quadric(a, b);
        // The colour at `p` (the locked vertex's own, else the best one) and its error.
        let colour_at = |p: DVec3, kept: Option<u32>| match &colour_quadric {
            None => (DVec3::ZERO, 0.0),
            Some(q) => {
                let colour = match kept {
                    Some(v) => self.colour[v as usize],
                    None => q
                        .optimal_colour(p, self.colour[a as usize])
                        .clamp(DVec3::ZERO, DVec3::ONE),
                };
                (colour, q.eval(p, colour))
            }
        };
        // The whole error at `p` with the UVs `s` holds (solved for `p`) and the colour's.
        let error_at = |p: DVec3, s: &Scratch, colour_error: f64| {
            curve.eval(p)
                + s.groups
                    .iter()
                    .map(|g| g.quadric.eval(p, g.uv))
                    .sum::<f64>()
                + colour_error
        };
        let (position, error, quality, colour) = match locked {
            Some(v) => {
                let p = self.position[v as usize];
                self.solve_uvs(p, s);
                let (colour, colour_error) = colour_at(p, Some(v));
                let error = error_at(p, s, colour_error);
                (p, error, self.ring_quality(a, b, p, s)?, colour)
            }
            None => {
                let curve_and_colour = match &colour_quadric {
                    Some(q) => curve + q.eliminate_colour(),
                    None => curve,
                };
                let reduced = s
                    .groups
                    .iter()
                    .fold(curve_and_colour, |q, g| q + g.quadric.eliminate_uv(g.uv));
                let midpoint = (pa + pb) * 0.5;
                let mut candidates = [
                    reduced.regularised_minimum(midpoint).unwrap_or(midpoint),
                    pa,
                    pb,
                    midpoint,
                ]
                .map(|p| (reduced.eval(p), p));
                candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
                // The error with the UVs actually chosen: the reduced quadric assumes every UV
                // free, but UVs held to a chart's outline only slide along it.
                candidates.into_iter().find_map(|(_, p)| {
                    self.solve_uvs(p, s);
                    let (colour, colour_error) = colour_at(p, None);
                    let error = error_at(p, s, colour_error);
                    Some((p, error, self.ring_quality(a, b, p, s)?, colour))
                })?
            }
        };
        let length = (pb - pa).length_squared();
        let error = error + s.fold_error;
        let cost = (error.max(0.0) + LENGTH_TIE_BREAK * length * length) * QUALITY_THRESHOLD
            / quality.min(QUALITY_THRESHOLD);
        Some(Plan {
            cost,
            position,
            locked,
            colour,
        })
    }

    /// The colour quadrics of a and b together; `None` for a mesh without colours.
    fn merged_colour_quadric(&self, a: u32, b: u32) -> Option<ColourQuadric> {
        let (qa, qb) = (
            self.colour_quadric.get(a as usize)?,
            &self.colour_quadric[b as usize],
        );
        let mut merged = *qa;
        merged += qb;
        Some(merged)
    }

    /// Groups the wedges of a and b into the wedges of the merged vertex: wedges that meet
    /// across the collapsed edge (in one of its faces) merge, the others stay apart. `None`
    /// when a group would merge two different UVs of one vertex, i.e. two charts (unless it
    /// closes a seam at the locked end `locked`, whose single UV there both sides already
    /// share), or when a wedge of the end that moves into `locked` continues into none of
    /// its wedges.
    fn group_wedges(&self, a: u32, b: u32, locked: Option<u32>, s: &mut Scratch) -> Option<()> {
        s.slots.clear();
        for (vertex, on_a) in [(a, true), (b, false)] {
            for &f in &self.vertex_faces[vertex as usize] {
                let wedge = self.wedge_at(f, vertex);
                if !s.slots.iter().any(|slot| slot.wedge == wedge) {
                    let group = s.slots.len();
                    s.slots.push(WedgeSlot { wedge, on_a, group });
                }
            }
        }
        for &f in &s.edge_faces {
            let group_of = |w: u32, slots: &[WedgeSlot]| {
                slots
                    .iter()
                    .find(|slot| slot.wedge == w)
                    .expect("wedge of the ring")
                    .group
            };
            let (ga, gb) = (
                group_of(self.wedge_at(f, a), &s.slots),
                group_of(self.wedge_at(f, b), &s.slots),
            );
            let (keep, merge) = (ga.min(gb), ga.max(gb));
            for slot in s.slots.iter_mut().filter(|slot| slot.group == merge) {
                slot.group = keep;
            }
        }
        s.groups.clear();
        s.group_index.clear();
        s.group_index.resize(s.slots.len(), usize::MAX);
        for k in 0..s.slots.len() {
            let slot = s.slots[k];
            let wedge_quadric = &self.wedge_quadric[slot.wedge as usize];
            if s.group_index[slot.group] == usize::MAX {
                s.group_index[slot.group] = s.groups.len();
                s.groups.push(WedgeGroup {
                    quadric: *wedge_quadric,
                    representative: u32::MAX,
                    ..Default::default()
                });
            } else {
                s.groups[s.group_index[slot.group]].quadric += wedge_quadric;
            }
            let g = s.group_index[slot.group];
            s.slots[k].group = g;
            let slot_is_locked = locked == Some(if slot.on_a { a } else { b });
            let group = &mut s.groups[g];
            if slot_is_locked {
                if group.locked {
                    return None;
                }
                group.locked = true;
                group.representative = slot.wedge;
                group.uv = self.wedge_uv[slot.wedge as usize];
            } else if !group.locked && slot.wedge < group.representative {
                group.representative = slot.wedge;
                group.uv = self.wedge_uv[slot.wedge as usize];
            }
        }
        for (g, group) in s.groups.iter().enumerate() {
            if group.locked {
                continue;
            }
            // With a locked end, a group without its wedge holds a wedge of the moving end
            // that nothing continues: its chart would be dragged to the locked position.
            let on_side = |on_a: bool| {
                s.slots
                    .iter()
                    .filter(|slot| slot.group == g && slot.on_a == on_a)
                    .count()
            };
            if locked.is_some() || on_side(true) > 1 || on_side(false) > 1 {
                return None;
            }
        }
        for g in 0..s.groups.len() {
            if s.groups[g].locked {
                continue;
            }
            let mut members = s.slots.iter().filter(|slot| slot.group == g);
            let (first, second, third) = (members.next(), members.next(), members.next());
            if let (true, Some(x), Some(y), None) = (s.along_curve, first, second, third) {
                // Two wedges merging along a seam: the merged UV stays between them, on the outline.
                let (ux, uy) = (
                    self.wedge_uv[x.wedge as usize],
                    self.wedge_uv[y.wedge as usize],
                );
                let group = &mut s.groups[g];
                group.on_outline = true;
                group.outline = [Some(ux), Some(uy)];
                continue;
            }
            let (Some(&slot), None) = (first, second) else {
                continue;
            };
            let vertex = if slot.on_a { a } else { b };
            let outline = self.outline_neighbours(vertex, slot.wedge, [a, b], &mut s.wedge_corners);
            let group = &mut s.groups[g];
            group.on_outline = true;
            group.outline = outline;
        }
        Some(())
    }

    /// The UVs, in `wedge`'s chart, of the vertices next to `vertex` along that chart's
    /// outline, ignoring the collapsing ones. An edge from `vertex` is on the outline when
    /// only one of the faces using `wedge` has it (the face across uses another wedge, or
    /// there is none).
    fn outline_neighbours(
        &self,
        vertex: u32,
        wedge: u32,
        collapsing: [u32; 2],
        corners: &mut Vec<(u32, u32)>,
    ) -> [Option<DVec2>; 2] {
        corners.clear();
        for &f in &self.vertex_faces[vertex as usize] {
            let (vertices, wedges) = (self.face_vertices[f as usize], self.face_wedges[f as usize]);
            if let Some(c) = (0..3).find(|&c| vertices[c] == vertex && wedges[c] == wedge) {
                corners.extend([1, 2].map(|k| (vertices[(c + k) % 3], wedges[(c + k) % 3])));
            }
        }
        let mut found = [None; 2];
        let mut count = 0;
        for &(other, other_wedge) in corners.iter() {
            if count == 2
                || collapsing.contains(&other)
                || corners.iter().filter(|(v, _)| *v == other).count() != 1
            {
                continue;
            }
            found[count] = Some(self.wedge_uv[other_wedge as usize]);
            count += 1;
        }
        found
    }

    /// Whether faces f and g, both on edge (a, b), use different wedges at a or at b: the
    /// edge is a UV seam or a material boundary.
    fn corners_differ(&self, f: u32, g: u32, a: u32, b: u32) -> bool {
        self.wedge_at(f, a) != self.wedge_at(g, a) || self.wedge_at(f, b) != self.wedge_at(g, b)
    }

    /// Each unlocked group's optimal UV at `p`: free inside its chart, or, held to the
    /// outline, the best point of the segments towards its outline UVs (its own UV when it
    /// has none). Solved freely, these UVs strayed off their chart (up to 2e-3 of the atlas
    /// on the procedural seam tests); held, they stay within 3e-4.
    fn solve_uvs(&self, p: DVec3, s: &mut Scratch) {
        for group in s.groups.iter_mut().filter(|g| !g.locked) {
            let own = self.wedge_uv[group.representative as usize];
            group.uv = if !group.on_outline {
                group.quadric.optimal_uv(p, own)
            } else {
                let quadric = &group.quadric;
                let along = |to: &DVec2| quadric.best_uv_on_segment(p, own, *to);
                group
                    .outline
                    .iter()
                    .flatten()
                    .map(along)
                    .fold((quadric.eval(p, own), own), |best, next| {
                        if next.0 < best.0 {
                            next
                        } else {
                            best
                        }
                    })
                    .1
            };
        }
    }

    /// With a and b merged at `p` and the groups' UVs, the worst shape quality of the faces
    /// that survive around them, or `None` when one of them flips, turns too far, becomes
    /// degenerate or has its UV triangle flipped.
    fn ring_quality(&self, a: u32, b: u32, p: DVec3, s: &Scratch) -> Option<f64> {
        let mut worst: f64 = 1.0;
        for &f in &s.ring_faces {
            let (v, w) = (self.face_vertices[f as usize], self.face_wedges[f as usize]);
            let mut new = v.map(|i| self.position[i as usize]);
            let mut new_uv = w.map(|i| self.wedge_uv[i as usize]);
            for c in 0..3 {
                if v[c] == a || v[c] == b {
                    new[c] = p;
                    let slot = s
                        .slots
                        .iter()
                        .find(|slot| slot.wedge == w[c])
                        .expect("wedge of the ring");
                    new_uv[c] = s.groups[slot.group].uv;
                }
            }
            let before = self.face_shape[f as usize];
            let new_normal = (new[1] - new[0]).cross(new[2] - new[0]);
            let squared_edges = (new[1] - new[0]).length_squared()
                + (new[2] - new[1]).length_squared()
                + (new[0] - new[2]).length_squared();
            let quality = 2.0 * 3f64.sqrt() * new_normal.length() / squared_edges;
            // NaN: all three corners at one point.
            if quality.is_nan() || quality <= DEGENERATE_QUALITY {
                return None;
            }
            if let (Some(before), Some(after)) = (before.unit_normal, new_normal.try_normalize()) {
                if before.dot(after) < MIN_NORMAL_COS {
                    return None;
                }
            }
            let new_uv_area = (new_uv[1] - new_uv[0]).perp_dot(new_uv[2] - new_uv[0]);
            if before.uv_area.abs() > 1e-6 * before.normal_length
                && before.uv_area * new_uv_area <= 0.0
            {
                return None;
            }
            worst = worst.min(quality);
        }
        Some(worst)
    }

    /// The face's [`FaceShape`] from the current positions and UVs.
    fn current_shape(&self, face: u32) -> FaceShape {
        let [p0, p1, p2] = self.face_vertices[face as usize].map(|v| self.position[v as usize]);
        let [t0, t1, t2] = self.face_wedges[face as usize].map(|w| self.wedge_uv[w as usize]);
        let normal = (p1 - p0).cross(p2 - p0);
        FaceShape {
            unit_normal: normal.try_normalize(),
            normal_length: normal.length(),
            uv_area: (t1 - t0).perp_dot(t2 - t0),
        }
    }

    /// Performs the collapse that `s` describes; returns the surviving vertex.
    fn execute(&mut self, a: u32, b: u32, plan: Plan, s: &Scratch) -> u32 {
        let before = invariants::checked().then(|| self.before_collapse(a, b, s));
        let survivor = plan.locked.unwrap_or(a.min(b));
        let removed = if survivor == a { b } else { a };
        let (sv, rv) = (survivor as usize, removed as usize);
        if plan.locked.is_none() {
            self.position[sv] = plan.position;
            self.moved[sv] = true;
        }
        if let Some(merged) = self.merged_colour_quadric(a, b) {
            self.colour_quadric[sv] = merged;
            if plan.locked.is_none() {
                self.colour[sv] = plan.colour;
            }
        }
        for group in &s.groups {
            let w = group.representative as usize;
            self.wedge_quadric[w] = group.quadric;
            if !group.locked {
                self.wedge_uv[w] = group.uv;
                self.wedge_moved[w] = true;
            }
        }
        for &f in s.edge_faces.iter().chain(&s.folded_faces) {
            self.face_alive[f as usize] = false;
            self.face_count -= 1;
            for v in self.face_vertices[f as usize] {
                self.vertex_faces[v as usize].retain(|&g| g != f);
            }
        }
        for &f in &s.ring_faces {
            let f = f as usize;
            for c in 0..3 {
                let v = self.face_vertices[f][c];
                if v == a || v == b {
                    self.face_vertices[f][c] = survivor;
                    let slot = s
                        .slots
                        .iter()
                        .find(|slot| slot.wedge == self.face_wedges[f][c])
                        .expect("wedge of the ring");
                    self.face_wedges[f][c] = s.groups[slot.group].representative;
                }
            }
        }
        for &f in &s.ring_faces {
            self.face_shape[f as usize] = self.current_shape(f);
        }
        let moved_faces = std::mem::take(&mut self.vertex_faces[rv]);
        self.vertex_faces[sv].extend(moved_faces);
        let removed_curve = self.curve_quadric[rv];
        self.curve_quadric[sv] += removed_curve;
        let merged = self.kind[sv].max(self.kind[rv]);
        // A pinched chart leaves the merged vertex on both curves: a junction.
        self.kind[sv] = if s.chart_pinch {
            merged.max(Kind::Locked)
        } else {
            merged
        };
        self.kind[rv] = Kind::Removed;
        self.on_border[sv] |= self.on_border[rv];
        self.version[sv] += 1;
        if let Some(before) = before {
            self.check_collapse(&before, survivor, &plan);
        }
        survivor
    }

    /// The current mesh, compacted, with smooth normals. Untouched positions and UVs are the
    /// source's values bit for bit.
    fn snapshot(&self) -> Mesh {
        let mut mesh = Mesh {
            materials: self.source.materials.clone(),
            ..Default::default()
        };
        let mut position_index = vec![u32::MAX; self.position.len()];
        let mut wedge_index = vec![u32::MAX; self.wedge_uv.len()];
        let mut source_uv_index = vec![u32::MAX; self.source.uvs.len()];
        for f in (0..self.face_vertices.len()).filter(|&f| self.face_alive[f]) {
            let mut triangle = Triangle {
                position: [0; 3],
                uv: [0; 3],
                normal: [0; 3],
                material: self.face_material[f],
            };
            for c in 0..3 {
                let v = self.face_vertices[f][c] as usize;
                if position_index[v] == u32::MAX {
                    position_index[v] = mesh.positions.len() as u32;
                    mesh.positions.push(if self.moved[v] {
                        (self.position[v] * self.scale + self.centre).as_vec3()
                    } else {
                        self.source.positions[v]
                    });
                    if !self.colour.is_empty() {
                        mesh.colors.push(if self.moved[v] {
                            self.colour[v].as_vec3()
                        } else {
                            self.source.colors[v]
                        });
                    }
                }
                let w = self.face_wedges[f][c] as usize;
                if wedge_index[w] == u32::MAX {
                    wedge_index[w] = if self.wedge_moved[w] {
                        mesh.uvs.push((self.wedge_uv[w] / self.uv_scale).as_vec2());
                        mesh.uvs.len() as u32 - 1
                    } else {
                        let source_uv = self.wedge_source_uv[w] as usize;
                        if source_uv_index[source_uv] == u32::MAX {
                            source_uv_index[source_uv] = mesh.uvs.len() as u32;
                            mesh.uvs.push(self.source.uvs[source_uv]);
                        }
                        source_uv_index[source_uv]
                    };
                }
                triangle.position[c] = position_index[v];
                triangle.uv[c] = wedge_index[w];
            }
            mesh.triangles.push(triangle);
        }
        if mesh.uvs.is_empty() {
            mesh.uvs.push(Vec2::ZERO);
        }
        if mesh.positions.is_empty() {
            mesh.positions.push(Vec3::ZERO);
            if !self.colour.is_empty() {
                mesh.colors.push(Vec3::ONE);
            }
        }
        mesh.compute_smooth_normals();
        mesh
    }
}
