//! One direction of CMDM, MEPP2's `process_CMDM_multires` (`CMDM/cmdm.h`): every vertex of
//! mesh A is matched to its closest point on mesh B; at each scale, curvature and colour
//! statistics over a sphere about the vertex on A are compared with the same statistics over
//! the matched points on B; four features combine into the local distortion.

use glam::DVec3;
use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::curvature::mean_curvature;
use crate::surface::Surface;
use crate::Options;

/// The weights of the features CMDM keeps (Nehmé et al. 2021, table 3; MEPP2 `w2, w5, w6,
/// w7`): curvature contrast, lightness contrast, lightness structure, chroma comparison.
const W_CURVATURE_CONTRAST: f64 = 0.091;
const W_LIGHTNESS_CONTRAST: f64 = 0.22;
const W_LIGHTNESS_STRUCTURE: f64 = 0.032;
const W_CHROMA: f64 = 0.656;
/// The stabilising constants of the colour features (MEPP2 `c2, c3, c4`).
const C_LIGHTNESS_CONTRAST: f64 = 0.1;
const C_LIGHTNESS_STRUCTURE: f64 = 0.1;
const C_CHROMA: f64 = 0.002;

/// Where a vertex of A lands on B, and the barycentric weights (MEPP2's Heron areas) that
/// carry B's per-vertex values there.
struct Match {
    point: DVec3,
    corners: [u32; 3],
    weights: [f64; 3],
}

/// MEPP2 `matching_multires_update`: weights from the areas of the three sub-triangles
/// (Heron's formula on the side lengths), the plain mean when they all vanish.
fn heron_weights(x: [DVec3; 3], p: DVec3) -> [f64; 3] {
    let l1 = (x[2] - x[1]).length();
    let l2 = (x[0] - x[2]).length();
    let l3 = (x[0] - x[1]).length();
    let [t1, t2, t3] = x.map(|c| (c - p).length());
    let area = |l: f64, a: f64, b: f64| {
        let s = (l + a + b) / 2.0;
        let q = s * (s - l) * (s - b) * (s - a);
        if q > 0.0 {
            q.sqrt()
        } else {
            0.0
        }
    };
    let a1 = area(l1, t2, t3);
    let a2 = area(l2, t1, t3);
    let a3 = area(l3, t1, t2);
    let sum = a1 + a2 + a3;
    if sum > 0.0 {
        [a1 / sum, a2 / sum, a3 / sum]
    } else {
        [1.0 / 3.0; 3]
    }
}

impl Match {
    fn blend(&self, values: &[f64]) -> f64 {
        let [a, b, c] = self.corners.map(|v| values[v as usize]);
        let [wa, wb, wc] = self.weights;
        wa * a + wb * b + wc * c
    }
}

/// A sample of a neighbourhood: where it is, its curvature and LAB2000HL colour, on A and at
/// the matched points on B.
#[derive(Clone, Copy, Default)]
struct Sample {
    p1: DVec3,
    k1: f64,
    c1: [f64; 3],
    p2: DVec3,
    k2: f64,
    c2: [f64; 3],
}

/// MEPP2 `sphere_clip_vector_cmdm`: like the curvature's clip, with its own guards.
fn sphere_clip(o: DVec3, r: f64, p: DVec3, v: &mut DVec3) -> bool {
    let w = p - o;
    let a = v.dot(*v);
    let b = 2.0 * v.dot(w);
    let c = w.dot(w) - r * r;
    let delta = b * b - 4.0 * a * c;
    if a == 0.0 || delta < 0.0 {
        return true;
    }
    let mut t = (-b + delta.sqrt()) / (2.0 * a);
    if t < 0.0 {
        return true;
    }
    if t >= 1.0 {
        return false;
    }
    if t < 1e-16 {
        t = 0.01;
    }
    *v *= t;
    true
}

/// Per-vertex values a neighbourhood interpolates: on A, and matched from B.
struct Fields<'a> {
    k_a: &'a [f64],
    lab_a: &'a [[f64; 3]],
    matched_point: &'a [DVec3],
    k_b: &'a [f64],
    lab_b: &'a [[f64; 3]],
}

/// MEPP2 `process_cmdm_per_vertex`: the vertex itself, every vertex reached inside the
/// sphere, and the point where each outgoing edge leaves it, with values interpolated along
/// the edge (on B, between the matched points of the edge's ends).
fn neighbourhood(a: &Surface, f: &Fields, vd: u32, radius: f64, out: &mut Vec<Sample>) {
    out.clear();
    let o = a.positions[vd as usize];
    let at = |v: u32| Sample {
        p1: a.positions[v as usize],
        k1: f.k_a[v as usize],
        c1: f.lab_a[v as usize],
        p2: f.matched_point[v as usize],
        k2: f.k_b[v as usize],
        c2: f.lab_b[v as usize],
    };
    out.push(at(vd));
    let mut visited = std::collections::HashSet::from([vd]);
    let mut stack = vec![vd];
    while let Some(v) = stack.pop() {
        let p = a.positions[v as usize];
        for inc in &a.rings[v as usize] {
            let u = inc.other;
            let mut vec = a.positions[u as usize] - p;
            if !(v == vd || vec.dot(p - o) >= 0.0) {
                continue;
            }
            let len_old = vec.length();
            let isect = sphere_clip(o, radius, p, &mut vec);
            let len_edge = vec.length();
            if !isect {
                if !visited.insert(u) {
                    continue;
                }
                stack.push(u);
            }
            if len_old != 0.0 && isect {
                let t = len_edge / len_old;
                let (sv, su) = (at(v), at(u));
                let mix = |x: f64, y: f64| (1.0 - t) * x + t * y;
                let mix3 =
                    |x: [f64; 3], y: [f64; 3]| [mix(x[0], y[0]), mix(x[1], y[1]), mix(x[2], y[2])];
                out.push(Sample {
                    p1: p + vec,
                    k1: mix(sv.k1, su.k1),
                    c1: mix3(sv.c1, su.c1),
                    p2: sv.p2 + t * (su.p2 - sv.p2),
                    k2: mix(sv.k2, su.k2),
                    c2: mix3(sv.c2, su.c2),
                });
            } else {
                out.push(at(u));
            }
        }
    }
}

/// MEPP2 `compute_geometry_statistics` and `compute_color_statistics`, reduced to the four
/// features with a weight: the weighted local distortion at this scale.
fn local_distortion(samples: &[Sample], centre1: DVec3, centre2: DVec3, radius: f64) -> f64 {
    let sigma = radius / 3.0;
    // MEPP2's weight is this times 1 / (sigma sqrt(2 pi)); every use divides by the sum of
    // the weights, so the constant cancels.
    let gauss = |d: f64| (-(d * d) / 2.0 / sigma / sigma).exp();
    let (mut sw1, mut sw2) = (0.0, 0.0);
    let (mut k1, mut k2, mut l1, mut l2, mut ch1, mut ch2) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let chroma = |c: [f64; 3]| (c[1] * c[1] + c[2] * c[2]).sqrt();
    for s in samples {
        let w1 = gauss((s.p1 - centre1).length());
        let w2 = gauss((s.p2 - centre2).length());
        sw1 += w1;
        sw2 += w2;
        k1 += s.k1 * w1;
        k2 += s.k2 * w2;
        l1 += s.c1[0] * w1;
        l2 += s.c2[0] * w2;
        ch1 += chroma(s.c1) * w1;
        ch2 += chroma(s.c2) * w2;
    }
    let (mk1, mk2) = (k1 / sw1, k2 / sw2);
    let (ml1, ml2) = (l1 / sw1, l2 / sw2);
    let (mch1, mch2) = (ch1 / sw1, ch2 / sw2);
    let (mut vk1, mut vk2, mut vl1, mut vl2, mut cl) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for s in samples {
        let w1 = gauss((s.p1 - centre1).length());
        let w2 = gauss((s.p2 - centre2).length());
        vk1 += w1 * (s.k1 - mk1).powi(2);
        vk2 += w2 * (s.k2 - mk2).powi(2);
        vl1 += w1 * (s.c1[0] - ml1).powi(2);
        vl2 += w2 * (s.c2[0] - ml2).powi(2);
        cl += w1 * (s.c1[0] - ml1) * (s.c2[0] - ml2);
    }
    let (sk1, sk2) = ((vk1 / sw1).sqrt(), (vk2 / sw2).sqrt());
    let curvature_contrast = (sk1 - sk2).abs() / (sk1.max(sk2) + 1.0);
    let sl1 = (vl1 / sw1).max(0.0).sqrt();
    let sl2 = (vl2 / sw2).max(0.0).sqrt();
    let sl12 = (cl / sw1).max(0.0);
    let lightness_contrast = 1.0
        - (2.0 * sl1 * sl2 + C_LIGHTNESS_CONTRAST) / (sl1 * sl1 + sl2 * sl2 + C_LIGHTNESS_CONTRAST);
    let lightness_structure =
        1.0 - (sl12 + C_LIGHTNESS_STRUCTURE) / (sl1 * sl2 + C_LIGHTNESS_STRUCTURE);
    let d_chroma = (mch1 - mch2) * (mch1 - mch2);
    let chroma_comparison = 1.0 - 1.0 / (C_CHROMA * d_chroma + 1.0);
    W_CURVATURE_CONTRAST * curvature_contrast
        + W_LIGHTNESS_CONTRAST * lightness_contrast
        + W_LIGHTNESS_STRUCTURE * lightness_structure
        + W_CHROMA * chroma_comparison
}

/// The local distortion of every vertex of `a` against `b` (their mean over the scales), and
/// the closest-point distance of each vertex of `a` to `b`.
pub(crate) fn direction(
    a: &Surface,
    lab_a: &[[f64; 3]],
    b: &Surface,
    lab_b: &[[f64; 3]],
    bvh_b: &Bvh,
    options: &Options,
) -> Vec<f64> {
    let max_dim = a.max_bb_size();
    let matches: Vec<Match> = a
        .positions
        .par_iter()
        .map(|&p| {
            let (point, face) = bvh_b.closest(p);
            let corners = b.faces[face as usize];
            let weights = heron_weights(corners.map(|v| b.positions[v as usize]), point);
            Match {
                point,
                corners,
                weights,
            }
        })
        .collect();
    let matched_point: Vec<DVec3> = matches.iter().map(|m| m.point).collect();
    let lab_matched: Vec<[f64; 3]> = matches
        .iter()
        .map(|m| {
            let c = m.corners.map(|v| lab_b[v as usize]);
            let [wa, wb, wc] = m.weights;
            [0, 1, 2].map(|k| wa * c[0][k] + wb * c[1][k] + wc * c[2][k])
        })
        .collect();
    let mut sum = vec![0.0f64; a.positions.len()];
    let mut radius = options.first_radius;
    for _ in 0..options.levels {
        // Both curvatures at A's scale (MEPP2 passes A's max_dim for both).
        let k_a = mean_curvature(a, max_dim * radius, max_dim);
        let k_b = mean_curvature(b, max_dim * radius, max_dim);
        let k_matched: Vec<f64> = matches.iter().map(|m| m.blend(&k_b)).collect();
        let fields = Fields {
            k_a: &k_a,
            lab_a,
            matched_point: &matched_point,
            k_b: &k_matched,
            lab_b: &lab_matched,
        };
        let neighbourhood_radius = radius * 3.0 * max_dim;
        sum.par_iter_mut()
            .enumerate()
            .for_each_init(Vec::new, |samples, (v, total)| {
                neighbourhood(a, &fields, v as u32, neighbourhood_radius, samples);
                *total += local_distortion(
                    samples,
                    a.positions[v],
                    matched_point[v],
                    neighbourhood_radius,
                );
            });
        radius += options.radius_step;
    }
    sum.iter().map(|s| s / f64::from(options.levels)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heron_weights_are_barycentric() {
        let x = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let w = heron_weights(x, DVec3::new(0.25, 0.5, 0.0));
        for (got, want) in w.iter().zip([0.25, 0.25, 0.5]) {
            assert!((got - want).abs() < 1e-12, "{w:?}");
        }
        // On a corner the corner takes it all; a zero-area triangle gives the mean.
        let w = heron_weights(x, DVec3::X);
        assert!((w[1] - 1.0).abs() < 1e-12);
        assert_eq!(heron_weights([DVec3::ZERO; 3], DVec3::ZERO), [1.0 / 3.0; 3]);
    }

    #[test]
    fn identical_neighbourhoods_have_no_distortion() {
        let s = |p: DVec3, k: f64, l: f64| Sample {
            p1: p,
            k1: k,
            c1: [l, 3.0, 4.0],
            p2: p,
            k2: k,
            c2: [l, 3.0, 4.0],
        };
        let samples = [
            s(DVec3::ZERO, 1.0, 50.0),
            s(DVec3::X * 0.1, 2.0, 60.0),
            s(DVec3::Y * 0.1, 0.5, 40.0),
        ];
        assert!(local_distortion(&samples, DVec3::ZERO, DVec3::ZERO, 0.3).abs() < 1e-12);
        // A chroma shift of 10 everywhere: only the chroma term, 0.656 * (1 - 1 / (0.002 * 100 + 1)).
        let shifted: Vec<Sample> = samples
            .iter()
            .map(|x| Sample {
                c2: [x.c1[0], 9.0, 12.0],
                ..*x
            })
            .collect();
        let want = W_CHROMA * (1.0 - 1.0 / (0.002 * 100.0 + 1.0));
        assert!((local_distortion(&shifted, DVec3::ZERO, DVec3::ZERO, 0.3) - want).abs() < 1e-12);
    }
}
