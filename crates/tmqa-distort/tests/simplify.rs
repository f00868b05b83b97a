//! Level-of-detail simplification on procedural meshes (targets, seams, borders, materials,
//! flips, determinism, progressive levels) and on the real models of `../shared`
//! (`tmqa_testkit::require_shared`).

use std::collections::BTreeMap;
use std::f32::consts::{PI, TAU};
use std::path::PathBuf;

use glam::{Vec2, Vec3};
use tmqa_distort::simplify::{lod_face_targets, simplify, simplify_progressive};
use tmqa_mesh::{procedural, Material, Mesh, Triangle};

fn bumpy_sphere(segments: u32, rings: u32) -> Mesh {
    procedural::sphere(
        1.0,
        segments,
        rings,
        Material::flat("sphere", [1.0; 3]),
        |d| 1.0 + 0.1 * (5.0 * d.x).sin() * (4.0 * d.y).cos() + 0.04 * (9.0 * d.z).sin(),
    )
}

/// An open tube of radius about 1 around the y axis, from y = -1 to y = 1: two borders (the
/// rims) and one UV seam (u = 0 and u = 1 on the same meridian); u runs with the angle,
/// v = (y + 1) / 2.
fn wavy_tube(segments: u32, rows: u32) -> Mesh {
    let mut mesh = Mesh {
        materials: vec![Material::flat("tube", [1.0; 3])],
        ..Default::default()
    };
    for r in 0..=rows {
        for s in 0..segments {
            let (phi, y) = (
                TAU * s as f32 / segments as f32,
                -1.0 + 2.0 * r as f32 / rows as f32,
            );
            let radius = 1.0 + 0.15 * (3.0 * phi).sin() * (2.0 * y).cos();
            mesh.positions
                .push(Vec3::new(radius * phi.cos(), y, radius * phi.sin()));
        }
        for s in 0..=segments {
            mesh.uvs.push(Vec2::new(
                s as f32 / segments as f32,
                r as f32 / rows as f32,
            ));
        }
    }
    let vertex = |r: u32, s: u32| r * segments + s % segments;
    let uv = |r: u32, s: u32| r * (segments + 1) + s;
    push_grid_triangles(&mut mesh, rows, segments, vertex, uv);
    mesh.compute_smooth_normals();
    mesh
}

/// Two triangles per cell of a `rows` x `columns` grid of corners (r, c), each corner's
/// position and UV index given by `vertex` and `uv`.
fn push_grid_triangles(
    mesh: &mut Mesh,
    rows: u32,
    columns: u32,
    vertex: impl Fn(u32, u32) -> u32,
    uv: impl Fn(u32, u32) -> u32,
) {
    for r in 0..rows {
        for c in 0..columns {
            let cell = [(r, c), (r + 1, c), (r + 1, c + 1), (r, c + 1)];
            for [i, j, k] in [[0, 1, 2], [0, 2, 3]] {
                let corners = [cell[i], cell[j], cell[k]];
                let t = Triangle {
                    position: corners.map(|(r, c)| vertex(r, c)),
                    uv: corners.map(|(r, c)| uv(r, c)),
                    normal: [0; 3],
                    material: 0,
                };
                mesh.triangles.push(t);
            }
        }
    }
}

/// The square of `procedural::quad`, its left half (x < 0) in material 0, its right half
/// in material 1, both materials using the same UVs, so the material boundary x = 0 is only
/// visible through the materials.
fn two_material_square(n: u32) -> Mesh {
    let mut mesh = procedural::quad(1.0, n, Material::flat("left", [1.0, 0.0, 0.0]));
    mesh.materials
        .push(Material::flat("right", [0.0, 0.0, 1.0]));
    let positions = mesh.positions.clone();
    for t in &mut mesh.triangles {
        let centroid: Vec3 = t
            .position
            .iter()
            .map(|&i| positions[i as usize])
            .sum::<Vec3>()
            / 3.0;
        t.material = (centroid.x > 0.0) as u32;
    }
    mesh
}

fn corners(mesh: &Mesh, t: &Triangle) -> [(Vec3, Vec2); 3] {
    std::array::from_fn(|c| {
        (
            mesh.positions[t.position[c] as usize],
            mesh.uvs[t.uv[c] as usize],
        )
    })
}

fn area(mesh: &Mesh, t: &Triangle) -> f32 {
    let [a, b, c] = t.position.map(|i| mesh.positions[i as usize]);
    0.5 * (b - a).cross(c - a).length()
}

/// Edges used by exactly one triangle, as position index pairs.
fn border_edges(mesh: &Mesh) -> Vec<(u32, u32)> {
    let mut count: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for t in &mesh.triangles {
        for c in 0..3 {
            let (a, b) = (t.position[c], t.position[(c + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    count
        .into_iter()
        .filter(|&(_, n)| n == 1)
        .map(|(e, _)| e)
        .collect()
}

fn assert_levels_hit_targets(levels: &[Mesh], targets: &[usize]) {
    for (k, (mesh, &target)) in levels.iter().zip(targets).enumerate() {
        let faces = mesh.triangles.len();
        assert!(
            faces <= target && faces as f64 >= 0.99 * target as f64,
            "L{}: {faces} faces for a target of {target}",
            k + 1
        );
        mesh.validate()
            .unwrap_or_else(|e| panic!("L{}: {e}", k + 1));
    }
}

/// No triangle repeats a vertex or has an area below 1e-12 of the squared bounding-box
/// diagonal (the smallest source triangle of the shared models is about 1e-9 of it).
fn assert_no_degenerate_faces(mesh: &Mesh, label: &str) {
    let bounds = mesh.bounds();
    let min_area = 1e-12 * (bounds.max - bounds.min).length_squared();
    for (k, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.position;
        assert!(
            a != b && b != c && a != c,
            "{label}: triangle {k} repeats a vertex"
        );
        assert!(
            area(mesh, t) > min_area,
            "{label}: triangle {k} has zero area"
        );
    }
}

#[test]
fn lod_face_targets_follow_the_spec_formula() {
    assert_eq!(
        lod_face_targets(100_000),
        [90_200, 80_400, 70_600, 60_800, 51_000, 41_200, 31_400, 21_600, 11_800, 2_000]
    );
    // 12345 - k * 10345 / 10, rounded: 1034.5 rounds to 1035.
    assert_eq!(lod_face_targets(12_345)[0], 11_310);
    assert_eq!(lod_face_targets(12_345)[9], 2_000);
    assert_eq!(lod_face_targets(2_000), [2_000; 10]);
    assert_eq!(lod_face_targets(682), [682; 10]);
}

#[test]
fn levels_reach_their_targets_within_one_percent() {
    for (name, mesh) in [
        ("sphere", bumpy_sphere(128, 64)),
        ("tube", wavy_tube(96, 48)),
        ("square", two_material_square(70)),
    ] {
        let targets = lod_face_targets(mesh.triangles.len());
        let levels = simplify_progressive(&mesh, &targets);
        assert_levels_hit_targets(&levels, &targets);
        for (k, level) in levels.iter().enumerate() {
            assert_no_degenerate_faces(level, &format!("{name} L{}", k + 1));
        }
    }
}

#[test]
fn sphere_corners_keep_their_side_of_the_seam_and_their_point_of_the_texture() {
    let mesh = bumpy_sphere(128, 64);
    let targets = lod_face_targets(mesh.triangles.len());
    let levels = simplify_progressive(&mesh, &targets);
    for (k, level) in levels.iter().enumerate() {
        let mut worst_drift: f32 = 0.0;
        for t in &level.triangles {
            let c = corners(level, t);
            // A triangle whose corners came from both sides of the seam spans almost the
            // whole u range; within one side a triangle spans a few columns at most.
            let (min_u, max_u) = c.iter().fold((f32::MAX, f32::MIN), |(lo, hi), (_, uv)| {
                (lo.min(uv.x), hi.max(uv.x))
            });
            assert!(
                max_u - min_u < 0.5,
                "L{}: a triangle straddles the seam (u from {min_u} to {max_u})",
                k + 1
            );
            for (p, uv) in c {
                assert!(
                    (-1e-3..=1.001).contains(&uv.x) && (-1e-3..=1.001).contains(&uv.y),
                    "L{}: UV {uv} left the chart",
                    k + 1
                );
                // The sphere's chart maps uv to the direction (theta from the south pole, phi).
                let (theta, phi) = (PI * uv.y, TAU * uv.x);
                let textured = Vec3::new(
                    theta.sin() * phi.sin(),
                    -theta.cos(),
                    theta.sin() * phi.cos(),
                );
                worst_drift = worst_drift.max(p.normalize().distance(textured));
            }
        }
        // L10 keeps 2000 of 16128 faces: its edges span about 0.1 radian; a corner showing
        // the texture of a point farther away than that has drifted.
        assert!(
            worst_drift < 0.1,
            "L{}: a corner shows the texture of a point {worst_drift} away",
            k + 1
        );
    }
}

/// `count` tori on a grid (genus `count`), each of `segments` x `sides` quads with one UV
/// chart, its seams along u = 0 and v = 0.
fn tori(count: u32, segments: u32, sides: u32) -> Mesh {
    let mut mesh = Mesh {
        materials: vec![Material::flat("tori", [1.0; 3])],
        ..Default::default()
    };
    for k in 0..count {
        let (base_p, base_t) = (mesh.positions.len() as u32, mesh.uvs.len() as u32);
        let offset = Vec3::new(3.0 * (k % 20) as f32, 0.0, 3.0 * (k / 20) as f32);
        for i in 0..segments {
            for j in 0..sides {
                let (phi, theta) = (
                    TAU * i as f32 / segments as f32,
                    TAU * j as f32 / sides as f32,
                );
                let ring = 1.0 + 0.35 * theta.cos();
                mesh.positions.push(
                    offset + Vec3::new(ring * phi.cos(), 0.35 * theta.sin(), ring * phi.sin()),
                );
            }
        }
        for i in 0..=segments {
            for j in 0..=sides {
                mesh.uvs.push(Vec2::new(
                    i as f32 / segments as f32,
                    j as f32 / sides as f32,
                ));
            }
        }
        let vertex = |i: u32, j: u32| base_p + (i % segments) * sides + j % sides;
        let uv = |i: u32, j: u32| base_t + i * (sides + 1) + j;
        push_grid_triangles(&mut mesh, segments, sides, vertex, uv);
    }
    mesh.compute_smooth_normals();
    mesh
}

/// V - E + F over the used positions: 2 - 2 genus per closed component.
fn euler_characteristic(mesh: &Mesh) -> i64 {
    let mut edges: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    let mut vertices = std::collections::BTreeSet::new();
    for t in &mesh.triangles {
        for c in 0..3 {
            let (a, b) = (t.position[c], t.position[(c + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            vertices.insert(a);
        }
    }
    vertices.len() as i64 - edges.len() as i64 + mesh.triangles.len() as i64
}

#[test]
fn handles_are_kept_while_cheaper_collapses_are_left_then_closed_to_reach_l10() {
    // 300 tori of 144 faces: L10's 2000 faces leave 6.7 per torus, fewer than the 14 of the
    // smallest triangulated torus, so L10 is only reached by closing handles, and closing
    // one costs more than any collapse that keeps it until the tori are nearly that small.
    let mesh = tori(300, 12, 6);
    assert_eq!(euler_characteristic(&mesh), 0);
    let targets = lod_face_targets(mesh.triangles.len());
    let levels = simplify_progressive(&mesh, &targets);
    assert_levels_hit_targets(&levels, &targets);
    for (k, level) in levels.iter().enumerate() {
        assert_no_degenerate_faces(level, &format!("tori L{}", k + 1));
    }
    for (k, level) in levels[..5].iter().enumerate() {
        assert_eq!(
            euler_characteristic(level),
            0,
            "L{} closed a handle although cheaper collapses were left",
            k + 1
        );
    }
    let chi = euler_characteristic(&levels[9]);
    println!("tori: Euler characteristic 0 at the source and L1..L5, {chi} at L10");
    assert!(chi > 0, "L10 has every handle: it cannot have 2000 faces");
}

/// The bumpy sphere with its texture cut into 8 x 8-quad charts laid out apart in the atlas
/// (as a scan's fragmented atlas is): chart (bx, by) of the 12 x 6 grid maps into the inner
/// part of atlas cell (bx, by).
fn patchwork_sphere() -> Mesh {
    const CELLS: (f32, f32) = (12.0, 6.0);
    const MARGIN: f32 = 0.1;
    let sphere = bumpy_sphere(96, 48);
    let mut mesh = Mesh {
        uvs: Vec::new(),
        triangles: Vec::new(),
        ..sphere.clone()
    };
    let mut index: BTreeMap<(u32, [u32; 2]), u32> = BTreeMap::new();
    for t in &sphere.triangles {
        let centroid = t.uv.iter().map(|&i| sphere.uvs[i as usize]).sum::<Vec2>() / 3.0;
        let cell = [
            (centroid.x * CELLS.0).floor().min(CELLS.0 - 1.0) as u32,
            (centroid.y * CELLS.1).floor().min(CELLS.1 - 1.0) as u32,
        ];
        let mut triangle = *t;
        for c in 0..3 {
            triangle.uv[c] = *index.entry((t.uv[c], cell)).or_insert_with(|| {
                let local = sphere.uvs[t.uv[c] as usize] * Vec2::new(CELLS.0, CELLS.1)
                    - Vec2::new(cell[0] as f32, cell[1] as f32);
                let inner = (Vec2::new(cell[0] as f32, cell[1] as f32)
                    + Vec2::splat(MARGIN)
                    + local * (1.0 - 2.0 * MARGIN))
                    / Vec2::new(CELLS.0, CELLS.1);
                mesh.uvs.push(inner);
                mesh.uvs.len() as u32 - 1
            });
        }
        mesh.triangles.push(triangle);
    }
    mesh
}

#[test]
fn a_fragmented_atlas_reaches_l10_with_every_corner_on_its_chart() {
    let mesh = patchwork_sphere();
    let targets = lod_face_targets(mesh.triangles.len());
    let levels = simplify_progressive(&mesh, &targets);
    assert_levels_hit_targets(&levels, &targets);
    let cell_of = |uv: Vec2| ((uv.x * 12.0).floor(), (uv.y * 6.0).floor());
    for (k, level) in levels.iter().enumerate() {
        // How far (atlas UV units) corners stray outside their chart's rectangle.
        let mut worst_outside: f32 = 0.0;
        for t in &level.triangles {
            let uvs = t.uv.map(|i| level.uvs[i as usize]);
            let cell = cell_of(uvs[0]);
            let inner_min = Vec2::new((cell.0 + 0.1) / 12.0, (cell.1 + 0.1) / 6.0);
            let inner_max = Vec2::new((cell.0 + 0.9) / 12.0, (cell.1 + 0.9) / 6.0);
            for uv in uvs {
                assert_eq!(
                    cell_of(uv),
                    cell,
                    "L{}: a triangle spans two charts: {uvs:?}",
                    k + 1
                );
                worst_outside =
                    worst_outside.max((inner_min - uv).max(uv - inner_max).max_element());
            }
        }
        println!(
            "patchwork L{}: corners at most {worst_outside:.2e} outside their chart",
            k + 1
        );
        // Seam corners slide along their chart's outline; where the outline bends the segment
        // chosen may cut a corner slightly (measured: 3e-5 at L1, 3.3e-4 at L10). Allowed up
        // to 1e-3 as in the sphere test: two texels of a 2048-texel atlas, within the padding
        // that atlas packers leave around charts; here charts are 0.017 apart.
        assert!(
            worst_outside < 1e-3,
            "L{}: a corner is {worst_outside} outside its chart",
            k + 1
        );
    }
}

#[test]
fn tube_keeps_its_rims_its_seam_and_its_linear_v() {
    let mesh = wavy_tube(96, 48);
    let targets = lod_face_targets(mesh.triangles.len());
    for (k, level) in simplify_progressive(&mesh, &targets).iter().enumerate() {
        for (a, b) in border_edges(level) {
            for v in [a, b] {
                let y = level.positions[v as usize].y;
                // A rim vertex may slide by a hair (the rim planes are penalties, not hard
                // constraints); one that left its rim for the next row would be 0.04 off.
                assert!(
                    (y.abs() - 1.0).abs() < 1e-3,
                    "L{}: border vertex at y = {y} left the rims",
                    k + 1
                );
            }
        }
        for t in &level.triangles {
            let c = corners(level, t);
            let (min_u, max_u) = c.iter().fold((f32::MAX, f32::MIN), |(lo, hi), (_, uv)| {
                (lo.min(uv.x), hi.max(uv.x))
            });
            assert!(
                max_u - min_u < 0.5,
                "L{}: a triangle straddles the seam",
                k + 1
            );
            for (p, uv) in c {
                assert!(
                    (uv.y - (p.y + 1.0) / 2.0).abs() < 2e-3,
                    "L{}: v = {} at y = {}",
                    k + 1,
                    uv.y,
                    p.y
                );
            }
        }
    }
}

#[test]
fn square_keeps_its_outline_its_material_boundary_and_its_exact_uvs() {
    let mesh = two_material_square(70);
    let targets = lod_face_targets(mesh.triangles.len());
    for (k, level) in simplify_progressive(&mesh, &targets).iter().enumerate() {
        let mut material_area = [0.0f32; 2];
        for t in &level.triangles {
            material_area[t.material as usize] += area(level, t);
            for (p, uv) in corners(level, t) {
                // Material 0 is the left half, material 1 the right half.
                let side = if t.material == 0 { -p.x } else { p.x };
                assert!(
                    side > -1e-5,
                    "L{}: material {} crossed x = 0 (x = {})",
                    k + 1,
                    t.material,
                    p.x
                );
                // The square's UVs are linear in the position; a collapse must keep them so.
                assert!(
                    (uv - (p.truncate() + 1.0) / 2.0).length() < 1e-4,
                    "L{}: UV {uv} at {p}",
                    k + 1
                );
            }
        }
        for (m, a) in material_area.into_iter().enumerate() {
            assert!(
                (a - 2.0).abs() < 1e-3,
                "L{}: material {m} covers {a} instead of 2",
                k + 1
            );
        }
        for (a, b) in border_edges(level) {
            for v in [a, b] {
                let p = level.positions[v as usize];
                assert!(
                    (p.x.abs() - 1.0).abs() < 1e-5 || (p.y.abs() - 1.0).abs() < 1e-5,
                    "L{}: border vertex {p} off the outline",
                    k + 1
                );
            }
        }
    }
}

#[test]
fn no_face_flips_or_degenerates_on_a_star_shaped_surface() {
    let mesh = bumpy_sphere(96, 48);
    // Every face of the star-shaped source faces outwards; so must every simplified face.
    let outward = |m: &Mesh, t: &Triangle| {
        let [a, b, c] = t.position.map(|i| m.positions[i as usize]);
        (b - a).cross(c - a).dot(a + b + c) > 0.0
    };
    assert!(mesh.triangles.iter().all(|t| outward(&mesh, t)));
    let targets = lod_face_targets(mesh.triangles.len());
    for (k, level) in simplify_progressive(&mesh, &targets).iter().enumerate() {
        assert_no_degenerate_faces(level, &format!("L{}", k + 1));
        let inward = level
            .triangles
            .iter()
            .filter(|t| !outward(level, t))
            .count();
        assert_eq!(inward, 0, "L{}: {inward} faces flipped", k + 1);
    }
}

#[test]
fn runs_are_bit_identical() {
    let mesh = wavy_tube(80, 40);
    let targets = lod_face_targets(mesh.triangles.len());
    let (first, second) = (
        simplify_progressive(&mesh, &targets),
        simplify_progressive(&mesh, &targets),
    );
    for (x, y) in first.iter().zip(&second) {
        assert_eq!(x.triangles, y.triangles);
        let bits = |m: &Mesh| {
            (
                m.positions
                    .iter()
                    .map(|p| p.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>(),
                m.uvs
                    .iter()
                    .map(|t| t.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>(),
            )
        };
        assert_eq!(bits(x), bits(y));
    }
}

#[test]
fn progressive_levels_equal_single_target_runs_and_shrink_monotonically() {
    let mesh = bumpy_sphere(96, 48);
    let targets = lod_face_targets(mesh.triangles.len());
    let levels = simplify_progressive(&mesh, &targets);
    assert!(levels
        .windows(2)
        .all(|w| w[0].triangles.len() > w[1].triangles.len()));
    for k in [0, 4, 9] {
        let alone = simplify(&mesh, targets[k]);
        assert_eq!(alone.triangles, levels[k].triangles, "L{}", k + 1);
        assert_eq!(alone.positions, levels[k].positions, "L{}", k + 1);
        assert_eq!(alone.uvs, levels[k].uvs, "L{}", k + 1);
    }
    // Targets in any order give the same meshes, in the order asked.
    let reversed: Vec<usize> = targets.iter().rev().copied().collect();
    let backwards = simplify_progressive(&mesh, &reversed);
    assert_eq!(backwards[0].triangles, levels[9].triangles);
    assert_eq!(backwards[9].triangles, levels[0].triangles);
}

#[test]
fn meshes_below_the_last_levels_faces_keep_the_source_at_every_level() {
    let mesh = bumpy_sphere(24, 12);
    assert!(mesh.triangles.len() < tmqa_conditions::distortions::FACES_AT_LAST_LEVEL);
    let targets = lod_face_targets(mesh.triangles.len());
    assert_eq!(targets, [mesh.triangles.len(); 10]);
    for level in simplify_progressive(&mesh, &targets) {
        assert_eq!(level.triangles.len(), mesh.triangles.len());
        // Untouched positions and UVs are the source's, bit for bit.
        for (t, s) in level.triangles.iter().zip(&mesh.triangles) {
            for c in 0..3 {
                assert_eq!(
                    level.positions[t.position[c] as usize],
                    mesh.positions[s.position[c] as usize]
                );
                assert_eq!(level.uvs[t.uv[c] as usize], mesh.uvs[s.uv[c] as usize]);
            }
        }
    }
}

/// The closest point to `p` on triangle (a, b, c) (Ericson, "Real-Time Collision
/// Detection", section 5.1.5: by the Voronoi region of the triangle that `p` falls in).
fn closest_on_triangle(p: Vec3, [a, b, c]: [Vec3; 3]) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denominator = va + vb + vc;
    a + ab * (vb / denominator) + ac * (vc / denominator)
}

/// The largest distance from a vertex of `source` to the surface of `level`, over the
/// source's bounding-box diagonal: a one-sided Hausdorff distance over the vertices, which
/// shows surface that the level lost. Triangles are binned in a uniform grid; a query
/// searches growing shells of cells until no closer triangle can be left.
fn farthest_source_vertex(source: &Mesh, level: &Mesh) -> f32 {
    let bounds = source.bounds();
    let diagonal = (bounds.max - bounds.min).length();
    let cell = diagonal / 200.0;
    let cell_of = |p: Vec3| ((p - bounds.min) / cell).floor().as_ivec3();
    let mut grid: std::collections::HashMap<glam::IVec3, Vec<u32>> =
        std::collections::HashMap::new();
    for (f, t) in level.triangles.iter().enumerate() {
        let corners = t.position.map(|i| level.positions[i as usize]);
        let (lo, hi) = (
            cell_of(corners[0].min(corners[1]).min(corners[2])),
            cell_of(corners[0].max(corners[1]).max(corners[2])),
        );
        for x in lo.x..=hi.x {
            for y in lo.y..=hi.y {
                for z in lo.z..=hi.z {
                    grid.entry(glam::IVec3::new(x, y, z))
                        .or_default()
                        .push(f as u32);
                }
            }
        }
    }
    let used: std::collections::BTreeSet<u32> =
        source.triangles.iter().flat_map(|t| t.position).collect();
    let mut farthest: f32 = 0.0;
    for &v in &used {
        let p = source.positions[v as usize];
        let centre = cell_of(p);
        let mut best = f32::INFINITY;
        for shell in 0..200i32 {
            // Every triangle within `shell` cells of p's cell has been seen; the next shell
            // lies at least `shell` cells away.
            if shell as f32 * cell > best {
                break;
            }
            for x in -shell..=shell {
                for y in -shell..=shell {
                    for z in -shell..=shell {
                        if x.abs().max(y.abs()).max(z.abs()) != shell {
                            continue;
                        }
                        for &f in grid
                            .get(&(centre + glam::IVec3::new(x, y, z)))
                            .into_iter()
                            .flatten()
                        {
                            let corners = level.triangles[f as usize]
                                .position
                                .map(|i| level.positions[i as usize]);
                            best = best.min(closest_on_triangle(p, corners).distance(p));
                        }
                    }
                }
            }
        }
        farthest = farthest.max(best);
    }
    farthest / diagonal
}

#[test]
fn farthest_source_vertex_is_the_distance_to_the_nearest_triangle() {
    // The unit square [0, 1]^2 at z = 0 against a source triangle with two vertices on it
    // and one standing off: 0.3 above its inside, 1 beside its edge x = 1, or
    // sqrt(1 + 1 + 0.16) from its corner (1, 1, 0).
    let square = procedural::quad(0.5, 1, Material::flat("square", [1.0; 3]));
    let level = Mesh {
        positions: square
            .positions
            .iter()
            .map(|p| Vec3::new(p.x + 0.5, p.y + 0.5, 0.0))
            .collect(),
        ..square
    };
    let on_square = [Vec3::new(0.2, 0.2, 0.0), Vec3::new(0.8, 0.2, 0.0)];
    for (off, expected) in [
        (Vec3::new(0.5, 0.5, 0.3), 0.3),
        (Vec3::new(2.0, 0.5, 0.0), 1.0),
        (Vec3::new(2.0, 2.0, 0.4), 2.16f32.sqrt()),
    ] {
        let source = Mesh {
            positions: vec![off, on_square[0], on_square[1]],
            uvs: vec![Vec2::ZERO],
            triangles: vec![Triangle {
                position: [0, 1, 2],
                uv: [0; 3],
                normal: [0; 3],
                material: 0,
            }],
            materials: level.materials.clone(),
            ..Default::default()
        };
        let bounds = source.bounds();
        let farthest = farthest_source_vertex(&source, &level) * (bounds.max - bounds.min).length();
        assert!(
            (farthest - expected).abs() < 1e-5,
            "{off}: {farthest}, expected {expected}"
        );
    }
}

#[test]
fn shared_models_reach_their_levels_without_degenerate_faces() {
    let Some(dir) = tmqa_testkit::require_shared("models") else {
        return;
    };
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("shared models")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    let mut ran = 0;
    for model_dir in entries {
        let mut objs: Vec<PathBuf> = std::fs::read_dir(&model_dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "obj"))
            .collect();
        objs.sort();
        let Some(obj) = objs.first() else { continue };
        let name = model_dir
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let mesh =
            tmqa_mesh::load_obj(obj, Default::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let targets = lod_face_targets(mesh.triangles.len());
        let levels = simplify_progressive(&mesh, &targets);
        let counts: Vec<usize> = levels.iter().map(|m| m.triangles.len()).collect();
        eprintln!("ran {name}: {} faces -> {counts:?}", mesh.triangles.len());
        for (k, (level, &target)) in levels.iter().zip(&targets).enumerate() {
            let label = format!("{name} L{}", k + 1);
            level.validate().unwrap_or_else(|e| panic!("{label}: {e}"));
            assert_no_degenerate_faces(level, &label);
            let faces = level.triangles.len();
            assert!(
                faces <= target && faces as f64 >= 0.99 * target as f64,
                "{label}: {faces} faces for a target of {target}"
            );
        }
        // Surface a level loses (a tunnel squeezed shut and dropped, a thin part folded away)
        // leaves source vertices far from it. Counting the surface that such collapses take
        // away took the smithsonian scan's L5 from 2.3e-2 to 4.8e-3 of the diagonal; the
        // other models are at 4.1e-3 at most.
        let farthest = farthest_source_vertex(&mesh, &levels[4]);
        eprintln!("  {name} L5: every source vertex within {farthest:.2e} of the diagonal");
        assert!(
            farthest < 1e-2,
            "{name} L5: a source vertex lies {farthest:.2e} of the diagonal from the surface"
        );
        ran += 1;
    }
    eprintln!("{ran} shared models ran from {}", dir.display());
    assert!(ran > 0, "the shared models directory holds no OBJ model");
}

/// Also run with the decimator's invariants checked after every collapse and at every level
/// (`TMQA_DECIMATOR_INVARIANTS=1 cargo test --release -p tmqa-distort --test simplify coloured`).
#[test]
fn coloured_levels_keep_the_colours_interpolated_and_the_untouched_ones_exact() {
    let source = procedural::coloured_pebble(64, 32);
    let targets = lod_face_targets(source.triangles.len());
    let levels = simplify_progressive(&source, &targets);
    assert_levels_hit_targets(&levels, &targets);
    for (k, level) in levels.iter().enumerate() {
        assert_eq!(level.colors.len(), level.positions.len(), "L{}", k + 1);
        assert!(level
            .colors
            .iter()
            .all(|c| c.cmpge(Vec3::ZERO).all() && c.cmple(Vec3::ONE).all()));
        // A vertex still at its source position kept its source colour bit for bit (the
        // pebble's positions are distinct); a moved one has a colour near its nearest source
        // vertex's, the colours being smooth away from their bands.
        let mut exact = 0;
        let mut errors: Vec<f32> = Vec::new();
        for (p, c) in level.positions.iter().zip(&level.colors) {
            if let Some(i) = source.positions.iter().position(|q| q == p) {
                assert_eq!(
                    *c,
                    source.colors[i],
                    "L{}: an untouched vertex changed colour",
                    k + 1
                );
                exact += 1;
            } else {
                let nearest = (0..source.positions.len())
                    .min_by(|&i, &j| {
                        source.positions[i]
                            .distance_squared(*p)
                            .total_cmp(&source.positions[j].distance_squared(*p))
                    })
                    .unwrap();
                errors.push((source.colors[nearest] - *c).abs().max_element());
            }
        }
        errors.sort_by(f32::total_cmp);
        let median = errors.get(errors.len() / 2).copied().unwrap_or(0.0);
        assert!(
            exact > 0 && median < 0.05,
            "L{}: median colour error {median}",
            k + 1
        );
    }
}

/// The decimator's invariant checks on meshes with seams, borders and two materials. They
/// run in a debug build or with `TMQA_DECIMATOR_INVARIANTS=1` (scripts/test's second run of
/// this file); without them only the levels are checked.
#[test]
fn decimating_seams_borders_and_materials_keeps_every_invariant() {
    for mesh in [
        two_material_square(40),
        wavy_tube(64, 32),
        bumpy_sphere(64, 32),
    ] {
        assert!(mesh.triangles.len() > 3000);
        println!(
            "decimator invariants {}",
            if tmqa_distort::simplify::invariants_checked() {
                "checked after every collapse"
            } else {
                "not checked in this run (TMQA_DECIMATOR_INVARIANTS unset): levels only"
            }
        );
        let levels = simplify_progressive(&mesh, &lod_face_targets(mesh.triangles.len()));
        assert_eq!(levels.len(), 10);
        assert!(levels.iter().all(|l| l.colors.is_empty()));
    }
}
