//! Mean curvature per vertex from the normal-cycle tensor (Cohen-Steiner and Morvan) over the
//! edges that leave a sphere about the vertex, as MEPP2's CMDM computes it
//! (`CMDM/curvature_cmdm.hpp`, `geodes_principal_curvature_per_vert_cmdm` and
//! `calculate_curvature_cmdm`, then `kmax_kmean_cmdm` in `CMDM/cmdm.h`).
//!
//! MEPP2's CMDM variant accumulates an edge only where it crosses the sphere (the part inside
//! it, clipped); edges wholly inside only carry the walk on. That is the reference's choice
//! and is kept.

use glam::DVec3;
use rayon::prelude::*;

use crate::surface::Surface;

/// MEPP2 `sphere_clip_vector` (`Operators/Geometry/ClippingAndIntersection.hpp`): clips `v`
/// (from `p`, inside the sphere) at the sphere; `false` when `p + v` is inside.
fn sphere_clip(center: DVec3, r: f64, p: DVec3, v: &mut DVec3) -> bool {
    let w = p - center;
    let a = v.dot(*v);
    if a.abs() < f64::EPSILON {
        return false;
    }
    let b = 2.0 * v.dot(w);
    let c = w.dot(w) - r * r;
    let delta = b * b - 4.0 * a * c;
    if delta < 0.0 {
        return true;
    }
    let t = (-b + delta.sqrt()) / (2.0 * a);
    if t >= 1.0 {
        return false;
    }
    *v *= t;
    true
}

/// MEPP2's safe `asin`.
fn asin(s: f64) -> f64 {
    if s >= 1.0 {
        std::f64::consts::FRAC_PI_2
    } else if s <= -1.0 {
        -std::f64::consts::FRAC_PI_2
    } else {
        s.asin()
    }
}

/// `(|k1| + |k2|) / 2 * scale` at every vertex of `s`, the tensor taken over a sphere of
/// radius `radius`: CMDM's curvature field.
pub(crate) fn mean_curvature(s: &Surface, radius: f64, scale: f64) -> Vec<f64> {
    (0..s.positions.len() as u32)
        .into_par_iter()
        .map(|v| {
            let [k0, k1] = principal_magnitudes(&tensor(s, v, radius));
            (k0 * scale + (k1 * scale).abs()) / 2.0
        })
        .collect()
}

fn superposed(s: &Surface, f: u32) -> bool {
    let [a, b, c] = s.faces[f as usize].map(|v| s.positions[v as usize]);
    a == b && b == c
}

/// The normal-cycle tensor at `vd`, divided by the disc area `pi r^2`.
fn tensor(s: &Surface, vd: u32, radius: f64) -> [[f64; 3]; 3] {
    let o = s.positions[vd as usize];
    let mut sum = [[0.0f64; 3]; 3];
    let mut visited = std::collections::HashSet::from([vd]);
    let mut stack = vec![vd];
    while let Some(v) = stack.pop() {
        let p = s.positions[v as usize];
        for inc in &s.rings[v as usize] {
            let u = inc.other;
            let mut vec = s.positions[u as usize] - p;
            if !(v == vd || vec.dot(p - o) >= 0.0) {
                continue;
            }
            let isect = sphere_clip(o, radius, p, &mut vec);
            if let (true, Some(f1), Some(f2)) = (isect, inc.face_in, inc.face_out) {
                let len = vec.length();
                if !superposed(s, f1) && !superposed(s, f2) {
                    let beta = dihedral(s, inc.other, v, f1, f2, vec, len);
                    let c = beta / len;
                    let e = vec.to_array();
                    for (i, row) in sum.iter_mut().enumerate() {
                        for (j, x) in row.iter_mut().enumerate() {
                            *x += c * e[i] * e[j];
                        }
                    }
                }
            }
            if !isect && visited.insert(u) {
                stack.push(u);
            }
        }
    }
    let area = std::f64::consts::PI * radius * radius;
    sum.map(|row| row.map(|x| x / area))
}

/// The signed angle between the normals of the faces `f1` (on the `u -> v` side) and `f2`,
/// `asin((n1 x n2) . e / |e|)`. A face of zero area (NaN normal) borrows the normal of
/// another face found around the edge's ends, as MEPP2 does; both NaN give 0.
fn dihedral(s: &Surface, u: u32, v: u32, f1: u32, f2: u32, vec: DVec3, len: f64) -> f64 {
    let n1 = s.normals[f1 as usize];
    let n2 = s.normals[f2 as usize];
    let angle = |n1: DVec3, n2: DVec3| asin(n1.cross(n2).dot(vec) / len);
    match (n1.is_nan(), n2.is_nan()) {
        (false, false) => {
            let cos = n1.dot(n2) / (n1.length_squared() * n2.length_squared()).sqrt();
            if cos == -1.0 {
                0.0
            } else {
                angle(n1, n2)
            }
        }
        (false, true) => borrowed_normal(s, u, v, f1).map_or(0.0, |n2| angle(n1, n2)),
        (true, false) => borrowed_normal(s, u, v, f2).map_or(0.0, |n1| angle(n1, n2)),
        (true, true) => 0.0,
    }
}

/// MEPP2's search for a usable normal: from `u`, a face on the side `w -> t` of an edge
/// whose start `w` lies where `v` lies (then, after the first step, where `u` lies), other
/// than `not`, with a finite normal; the walk goes on through such `w` whose face is unusable.
fn borrowed_normal(s: &Surface, u: u32, v: u32, not: u32) -> Option<DVec3> {
    let mut destination = s.positions[v as usize];
    let mut seen = std::collections::HashSet::from([u]);
    let mut stack = vec![u];
    while let Some(t) = stack.pop() {
        for inc in &s.rings[t as usize] {
            let w = inc.other;
            if s.positions[w as usize] != destination {
                continue;
            }
            if let Some(f) = inc.face_in {
                let n = s.normals[f as usize];
                if !n.is_nan() && f != not {
                    return Some(n);
                } else if seen.insert(w) {
                    stack.push(w);
                }
            }
        }
        destination = s.positions[u as usize];
    }
    None
}

/// The two largest eigenvalue magnitudes of the (nearly symmetric) tensor: MEPP2 sorts
/// Eigen's eigenvalues by decreasing magnitude and keeps the first two; the sign convention
/// it applies drops out of `(|k1| + |k2|) / 2`. A tensor with NaN in it (a degenerate
/// neighbourhood) gives 0, as MEPP2's failed solve does.
fn principal_magnitudes(m: &[[f64; 3]; 3]) -> [f64; 2] {
    if m.iter().flatten().any(|x| !x.is_finite()) {
        return [0.0, 0.0];
    }
    let off_diagonal_zero = (0..3).all(|i| (0..3).all(|j| i == j || m[i][j] == 0.0));
    let mut e = if off_diagonal_zero {
        [m[0][0], m[1][1], m[2][2]]
    } else {
        symmetric_eigenvalues(m)
    };
    e.sort_by(|a, b| b.abs().total_cmp(&a.abs()));
    [e[0].abs(), e[1].abs()]
}

/// Eigenvalues of the symmetric part of `m` by cyclic Jacobi rotations (to f64 precision).
fn symmetric_eigenvalues(m: &[[f64; 3]; 3]) -> [f64; 3] {
    let mut a = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] = 0.5 * (m[i][j] + m[j][i]);
        }
    }
    for _ in 0..64 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs() + off;
        if off <= f64::EPSILON * 1e-3 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * c;
            // a <- J^T a J with the rotation in the (p, q) plane.
            for row in &mut a {
                let (x, y) = (row[p], row[q]);
                row[p] = c * x - sn * y;
                row[q] = sn * x + c * y;
            }
            let (rp, rq) = (a[p], a[q]);
            a[p] = [0, 1, 2].map(|k| c * rp[k] - sn * rq[k]);
            a[q] = [0, 1, 2].map(|k| sn * rp[k] + c * rq[k]);
        }
    }
    [a[0][0], a[1][1], a[2][2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_finds_known_eigenvalues() {
        // Eigenvalues of [[2,1,0],[1,2,0],[0,0,5]] are 1, 3, 5.
        let mut e = symmetric_eigenvalues(&[[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
        e.sort_by(f64::total_cmp);
        for (got, want) in e.iter().zip([1.0, 3.0, 5.0]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
        // A dense one: the eigenvalues' sum is the trace (8), their product the determinant.
        let m = [[4.0, 1.0, 2.0], [1.0, 3.0, 0.0], [2.0, 0.0, 1.0]];
        let e = symmetric_eigenvalues(&m);
        assert!((e.iter().sum::<f64>() - 8.0).abs() < 1e-12);
        let product: f64 = e.iter().product();
        let want = 4.0 * (3.0 * 1.0) - 1.0 * (1.0 * 1.0) + 2.0 * (0.0 - 3.0 * 2.0);
        assert!((product - want).abs() < 1e-11, "{product} vs {want}");
    }

    #[test]
    fn clipping_follows_the_sphere() {
        // From the centre, a vector of length 2 is cut to the radius 1.
        let mut v = DVec3::new(2.0, 0.0, 0.0);
        assert!(sphere_clip(DVec3::ZERO, 1.0, DVec3::ZERO, &mut v));
        assert!((v - DVec3::X).length() < 1e-15);
        // A short vector stays inside.
        let mut w = DVec3::new(0.5, 0.0, 0.0);
        assert!(!sphere_clip(DVec3::ZERO, 1.0, DVec3::ZERO, &mut w));
    }
}
