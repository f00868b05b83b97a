//! Level-of-detail simplification (the paper's `simpL` L1..L10, paper section 3.3): quadric
//! edge collapse that accounts for texture coordinates and vertex colours.
//!
//! # API
//! - [`lod_face_targets`]`(f0)`: the face counts of L1..L10, `F0 - k (F0 - 2000) / 10`.
//! - [`simplify_progressive`]`(mesh, targets)`: one mesh per target, all from **one** greedy
//!   pass (the collapse order does not depend on the targets; the mesh is snapshotted as its
//!   face count crosses each target), so L1..L10 cost about one run to L10.
//! - [`simplify`]`(mesh, target)`: one level; bit-identical to the same target's mesh from
//!   [`simplify_progressive`].
//!
//! Every output mesh is compacted (only used positions and UVs, in order of first use by
//! the surviving triangles, which keep their source order) and carries smooth normals
//! ([`Mesh::compute_smooth_normals`]). Materials are the source's.
//!
//! # Method
//! - Error: Garland & Heckbert 1998's generalised quadrics over (x, y, z, u, v), area
//!   weighted, one quadric per *wedge* (a vertex with one UV; a vertex on a UV seam has one
//!   wedge per chart, and corners of different materials never share a wedge). The UVs are
//!   scaled so that one UV unit is worth its length on the surface (square root of surface
//!   area over UV area), making texture drift and geometric error commensurable; MeshLab's
//!   `extratcoordw = 1` weights raw units instead, so its balance depends on the model's scale.
//! - Placement: a collapse merges the wedges that face each other across the collapsed edge
//!   and keeps the others apart; the new position minimises the sum of the merged quadrics
//!   with every wedge's UV eliminated in closed form (Schur complement), so each wedge gets
//!   its own optimal UV (as in Hoppe 1999, "New quadric metric for simplifying meshes with
//!   appearance attributes", which solves wedges jointly). UVs on a chart's outline stay on
//!   it: wedges merging along a seam get the best point between their two UVs, and a wedge
//!   that merges with nothing (the far side of a seam) slides along the outline towards its
//!   neighbours' UVs; a free vertex collapsing into a curve vertex leaves it in place. The system is solved with a tiny
//!   Tikhonov pull towards the edge midpoint; the endpoints and the midpoint are the
//!   fall-back candidates, the cheapest valid one wins.
//! - Seams, borders and material boundaries: an edge is *constrained* when it has one face
//!   (border), more than two (non-manifold) or two faces whose corners use different wedges
//!   (UV seam or material boundary). As in meshoptimizer's simplifier (Kapoulkine) a vertex
//!   on exactly two constrained edges may only move along its curve, and a vertex on one or
//!   more than two (a seam's end, a junction of charts) is locked: others collapse into it
//!   while it keeps its position and UVs; two locked vertices joined by a constrained edge
//!   may merge into one of them when every wedge of the one that moves continues into a
//!   wedge of the other (a wedge that continues nowhere rejects the collapse: its chart
//!   would be dragged along). Keeping junctions fixed has a floor on fragmented atlases
//!   (each junction of three charts stays a vertex for good) and, near it, the collapses
//!   left straighten long seams at a large geometric cost; so a collapse may also move a
//!   locked vertex like a curve vertex (the cheaper of the two plans wins): every corner
//!   stays on its chart, but the wedges nothing continues get UVs re-solved from their own
//!   quadrics, shifting that chart's border a little.
//!   An unconstrained edge between two curve vertices pinches what lies between their
//!   curves: next to a border that is the surface (a bowtie vertex), rejected; between
//!   seams it only pinches the chart at the merged vertex, which keeps one wedge per side
//!   and becomes a junction.
//!   The source's non-manifold vertices are pinned (never moved, never merged into anything).
//!   Constrained edges add plane quadrics perpendicular to their faces (GH97 boundary
//!   planes) so a curve keeps its shape: heavily on borders, which are silhouettes, lightly
//!   on seams, which only have to keep charts apart.
//! - Rejected collapses: a pinch next to a border, a surviving triangle's normal turns by
//!   more than about 78 degrees or its UV triangle flips or it becomes degenerate, or two
//!   surviving faces would be copies of one face.
//! - Topology: collapses may change it, as MeshLab's decimation does by default
//!   (`preservetopology = false`): two faces that a collapse folds onto each other back to
//!   back go with it, which closes a tunnel or takes a thin part away. The surface they take
//!   away costs its area times its longest squared edge, added to the quadric error, so a
//!   handle closes when that is cheaper than what keeping it would cost. Keeping topology
//!   (the link condition of Dey et al. 1999) floors high-genus scans far above 2000 faces
//!   (the shared smithsonian coral, genus about 400, at 5.9k, every handle down to a
//!   triangular tunnel) and costs them a lot before the floor: its L9 RMS distance was 1.86e-3
//!   of the diagonal keeping topology, 1.14e-3 with this rule (MeshLab 1.31e-3). Collapses
//!   that close handles leave a few non-manifold edges (134 on that L9, 31 in the source).
//! - Vertex colours (when the mesh has them): each face adds an attribute quadric (Hoppe 1999,
//!   as meshoptimizer's `meshopt_simplifyWithAttributes`) measuring a vertex colour against
//!   the face's linear interpolation of its corners' colours; the colour is eliminated with the
//!   UVs when the position is placed, and the merged vertex takes the best colour there
//!   (clamped to [0, 1]); a vertex kept in place keeps its colour. See `COLOUR_WEIGHT`.
//! - Debug builds check the decimator's invariants (as meshoptimizer's simplifier asserts its
//!   own): after each collapse, no surviving face around it flipped, turned too far,
//!   degenerated or had its UV triangle flipped, the ring stayed manifold where the link
//!   condition held, wedges and colours are consistent; at each level, the whole working mesh.
//! - Priority: quadric error plus a tiny edge-length term (so that flat regions, where the
//!   error is zero, are decimated evenly), divided by `min(q, 0.3) / 0.3` where `q` is the
//!   worst shape quality of the surviving triangles (MeshLab's `qualitythr = 0.3`).
//! - Order: one binary heap with lazy invalidation (entries carry vertex versions; a popped
//!   entry is re-evaluated and pushed back when its cost has grown; a collapse re-evaluates
//!   the edges of the merged vertex; stale entries are dropped in one pass whenever they
//!   outnumber the live edges; when the heap runs dry every edge is evaluated again,
//!   since rejected edges elsewhere may have become valid); ties broken by vertex indices,
//!   no hash-map iteration anywhere, so runs are deterministic (the initial evaluation runs
//!   on rayon, each edge independently, which changes nothing).
//!
//! A mesh of at most 2000 faces is left as it is by [`lod_face_targets`]' targets (all ten
//! levels equal the source). When no valid collapse is left above a target, the level holds
//! the smallest mesh reached (every shared model reaches its L10 of 2000 faces; MeshLab's
//! decimation, which cuts the smithsonian scan along its UV seams into 2.3k pieces, stops at
//! 6.4k there).

mod decimate;
mod quadric;

use tmqa_conditions::distortions::FACES_AT_LAST_LEVEL;
use tmqa_mesh::Mesh;

/// Face counts of L1..L10 for a source of `f0` faces: `f0 - k (f0 - 2000) / 10`, rounded to
/// the nearest integer. A source of at most 2000 faces gets `f0` for every level.
pub fn lod_face_targets(f0: usize) -> [usize; 10] {
    let excess = f0.saturating_sub(FACES_AT_LAST_LEVEL) as f64;
    std::array::from_fn(|i| f0 - (excess * (i + 1) as f64 / 10.0).round() as usize)
}

/// Simplifies `mesh` to each of `targets` (face counts, any order) in one progressive pass;
/// the result is in the order of `targets`. A target at or above the mesh's face count gives
/// the compacted source.
pub fn simplify_progressive(mesh: &Mesh, targets: &[usize]) -> Vec<Mesh> {
    decimate::Decimator::new(mesh).run(targets)
}

/// Whether this process's decimator checks its own invariants after every collapse and at
/// every level (panicking on a broken one): in a debug build, or with
/// `TMQA_DECIMATOR_INVARIANTS=1` in the environment. They never change a result, only the time.
pub fn invariants_checked() -> bool {
    decimate::invariants_checked()
}

/// Simplifies `mesh` to `target` faces (see [`simplify_progressive`]).
pub fn simplify(mesh: &Mesh, target: usize) -> Mesh {
    simplify_progressive(mesh, &[target])
        .pop()
        .expect("one target gives one mesh")
}
