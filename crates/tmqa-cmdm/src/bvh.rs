//! A bounding-volume hierarchy over triangles for the two queries CMDM needs: the closest
//! point of a surface to a vertex (the matching, MEPP2's CGAL `AABB_tree::
//! closest_point_and_primitive`) and whether a segment hits a triangle (visibility).

use glam::DVec3;

struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first triangle in `order` and count; inner: left child index, count 0.
    first: u32,
    count: u32,
}

pub(crate) struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
    tris: Vec<[DVec3; 3]>,
}

const LEAF: usize = 4;

impl Bvh {
    pub(crate) fn new(tris: Vec<[DVec3; 3]>) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * tris.len() / LEAF + 1),
            order: (0..tris.len() as u32).collect(),
            tris,
        };
        let centroids: Vec<DVec3> = bvh
            .tris
            .iter()
            .map(|t| (t[0] + t[1] + t[2]) / 3.0)
            .collect();
        bvh.nodes.push(Node {
            lo: DVec3::ZERO,
            hi: DVec3::ZERO,
            first: 0,
            count: 0,
        });
        bvh.split(0, 0, bvh.order.len(), &centroids);
        bvh
    }

    fn split(&mut self, node: usize, start: usize, end: usize, centroids: &[DVec3]) {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let (mut clo, mut chi) = (lo, hi);
        for &t in &self.order[start..end] {
            for p in self.tris[t as usize] {
                lo = lo.min(p);
                hi = hi.max(p);
            }
            clo = clo.min(centroids[t as usize]);
            chi = chi.max(centroids[t as usize]);
        }
        self.nodes[node].lo = lo;
        self.nodes[node].hi = hi;
        if end - start <= LEAF {
            self.nodes[node].first = start as u32;
            self.nodes[node].count = (end - start) as u32;
            return;
        }
        let extent = chi - clo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z {
            0
        } else if extent.y >= extent.z {
            1
        } else {
            2
        };
        let mid = (start + end) / 2;
        self.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        let left = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            first: 0,
            count: 0,
        });
        self.nodes.push(Node {
            lo,
            hi,
            first: 0,
            count: 0,
        });
        self.nodes[node].first = left as u32;
        self.split(left, start, mid, centroids);
        self.split(left + 1, mid, end, centroids);
    }

    /// The closest point of the triangles to `p` and its triangle's index.
    pub(crate) fn closest(&self, p: DVec3) -> (DVec3, u32) {
        let mut best = (f64::INFINITY, DVec3::ZERO, u32::MAX);
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            if box_distance2(node, p) >= best.0 {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    let q = closest_on_triangle(p, &self.tris[t as usize]);
                    let d = (q - p).length_squared();
                    if d < best.0 {
                        best = (d, q, t);
                    }
                }
            } else {
                let (a, b) = (node.first as usize, node.first as usize + 1);
                let (da, db) = (
                    box_distance2(&self.nodes[a], p),
                    box_distance2(&self.nodes[b], p),
                );
                // Nearer child last, so it is popped first.
                if da < db {
                    stack.extend([b, a]);
                } else {
                    stack.extend([a, b]);
                }
            }
        }
        (best.1, best.2)
    }

    /// Whether the segment from `from` along `dir` for t in (`t_min`, `t_max`) crosses a
    /// triangle `skip` does not exclude.
    pub(crate) fn segment_hits(
        &self,
        from: DVec3,
        dir: DVec3,
        (t_min, t_max): (f64, f64),
        skip: impl Fn(u32) -> bool,
    ) -> bool {
        let inv = dir.recip();
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            if !ray_box(node, from, inv, t_max) {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    if skip(t) {
                        continue;
                    }
                    if let Some(h) = ray_triangle(from, dir, &self.tris[t as usize]) {
                        if h > t_min && h < t_max {
                            return true;
                        }
                    }
                }
            } else {
                stack.extend([node.first as usize, node.first as usize + 1]);
            }
        }
        false
    }
}

fn box_distance2(n: &Node, p: DVec3) -> f64 {
    let d = (n.lo - p).max(p - n.hi).max(DVec3::ZERO);
    d.length_squared()
}

fn ray_box(n: &Node, from: DVec3, inv: DVec3, t_max: f64) -> bool {
    let t0 = (n.lo - from) * inv;
    let t1 = (n.hi - from) * inv;
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    // NaN (a zero direction component on a slab face) must not cull: compare permissively.
    !(near > far || far < 0.0 || near > t_max)
}

/// Möller-Trumbore; `None` when parallel or outside.
fn ray_triangle(o: DVec3, d: DVec3, t: &[DVec3; 3]) -> Option<f64> {
    let e1 = t[1] - t[0];
    let e2 = t[2] - t[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - t[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(q) * inv)
}

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
pub(crate) fn closest_on_triangle(p: DVec3, t: &[DVec3; 3]) -> DVec3 {
    let [a, b, c] = *t;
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
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    if !(v.is_finite() && w.is_finite()) {
        // A degenerate triangle: its closest vertex.
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| {
                (*x - p)
                    .length_squared()
                    .total_cmp(&(*y - p).length_squared())
            })
            .unwrap_or(a);
    }
    a + ab * v + ac * w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(p: DVec3, tris: &[[DVec3; 3]]) -> f64 {
        tris.iter()
            .map(|t| (closest_on_triangle(p, t) - p).length())
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn closest_points_match_brute_force() {
        let mut tris = Vec::new();
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let c = DVec3::new(rnd(), rnd(), rnd()) * 10.0;
            tris.push([
                c,
                c + DVec3::new(rnd(), rnd(), 0.0),
                c + DVec3::new(0.0, rnd(), rnd()),
            ]);
        }
        let bvh = Bvh::new(tris.clone());
        for _ in 0..100 {
            let p = DVec3::new(rnd(), rnd(), rnd()) * 12.0 - 1.0;
            let (q, t) = bvh.closest(p);
            assert!(((q - p).length() - brute(p, &tris)).abs() < 1e-12);
            assert!((closest_on_triangle(p, &tris[t as usize]) - q).length() < 1e-12);
        }
    }

    #[test]
    fn closest_point_in_each_region() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let near = |p: DVec3, want: DVec3| (closest_on_triangle(p, &t) - want).length() < 1e-15;
        assert!(near(DVec3::new(0.2, 0.2, 1.0), DVec3::new(0.2, 0.2, 0.0)));
        assert!(near(DVec3::new(-1.0, -1.0, 0.0), DVec3::ZERO));
        assert!(near(DVec3::new(0.5, -1.0, 0.0), DVec3::new(0.5, 0.0, 0.0)));
        assert!(near(DVec3::new(1.0, 1.0, 0.0), DVec3::new(0.5, 0.5, 0.0)));
    }

    #[test]
    fn segments_hit_what_lies_between() {
        let bvh = Bvh::new(vec![[
            DVec3::new(-1.0, -1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ]]);
        assert!(bvh.segment_hits(DVec3::ZERO, DVec3::Z, (0.0, 2.0), |_| false));
        assert!(!bvh.segment_hits(DVec3::ZERO, DVec3::Z, (0.0, 0.5), |_| false));
        assert!(!bvh.segment_hits(DVec3::ZERO, DVec3::Z, (0.0, 2.0), |_| true));
        assert!(!bvh.segment_hits(DVec3::ZERO, -DVec3::Z, (0.0, 2.0), |_| false));
    }
}
