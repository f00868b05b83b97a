//! Error quadrics in f64: the 3D plane quadric (Garland & Heckbert 1997), the 5D
//! position + texture-coordinate quadric of Garland & Heckbert 1998, "Simplifying surfaces
//! with color and texture using quadric error metrics", section 3, and the vertex colour's
//! attribute quadric.
//!
//! A quadric is `Q(x) = xᵀ A x + 2 bᵀ x + c`. The 5D one is kept in blocks over
//! `(p, t)` = (position, texture coordinate) so that the texture coordinate can be eliminated
//! in closed form (a Schur complement): that is what lets several wedges (one vertex, several
//! UVs on a seam) share one position while each gets its own optimal UV.

use glam::{DMat2, DMat3, DVec2, DVec3};

/// `Q(p) = pᵀ A p + 2 bᵀ p + c` over positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Quadric3 {
    a: DMat3,
    b: DVec3,
    c: f64,
}

/// The zero quadric (glam's matrices default to the identity, hence no derive).
impl Default for Quadric3 {
    fn default() -> Self {
        Quadric3 {
            a: DMat3::ZERO,
            b: DVec3::ZERO,
            c: 0.0,
        }
    }
}

impl Quadric3 {
    /// `weight` times the squared distance to the plane through `point` with unit `normal`.
    pub(crate) fn plane(normal: DVec3, point: DVec3, weight: f64) -> Self {
        let d = -normal.dot(point);
        Quadric3 {
            a: outer3(normal, normal) * weight,
            b: normal * (d * weight),
            c: d * d * weight,
        }
    }

    pub(crate) fn eval(&self, p: DVec3) -> f64 {
        p.dot(self.a * p) + 2.0 * self.b.dot(p) + self.c
    }

    /// The minimiser of `Q(p) + λ |p - anchor|²`, with a small λ relative to the quadric's
    /// scale. In directions where the quadric is flat (a planar region, a straight crease)
    /// the solution stays at `anchor` instead of running off along a near-singular system;
    /// elsewhere it is the quadric's optimum up to a relative bias of about λ.
    pub(crate) fn regularised_minimum(&self, anchor: DVec3) -> Option<DVec3> {
        /// λ relative to the mean eigenvalue of A.
        const TIKHONOV: f64 = 1e-6;
        let trace = self.a.x_axis.x + self.a.y_axis.y + self.a.z_axis.z;
        let lambda = TIKHONOV * trace / 3.0 + f64::MIN_POSITIVE;
        let m = self.a + DMat3::from_diagonal(DVec3::splat(lambda));
        let det = m.determinant();
        if det.is_nan() || det.abs() <= 1e-30 * (trace / 3.0 + lambda).powi(3) {
            return None;
        }
        let p = m.inverse() * (anchor * lambda - self.b);
        p.is_finite().then_some(p)
    }
}

impl std::ops::Add for Quadric3 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Quadric3 {
            a: self.a + o.a,
            b: self.b + o.b,
            c: self.c + o.c,
        }
    }
}

impl std::ops::AddAssign for Quadric3 {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// `Q(p, t) = pᵀ A p + 2 pᵀ B t + tᵀ C t + 2 b_pᵀ p + 2 b_tᵀ t + c`, B being 3x2 (stored as
/// its two columns, the coupling of p with u and with v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Quadric5 {
    a: DMat3,
    b_u: DVec3,
    b_v: DVec3,
    c_tt: DMat2,
    b_p: DVec3,
    b_t: DVec2,
    c: f64,
}

/// The zero quadric.
impl Default for Quadric5 {
    fn default() -> Self {
        Quadric5 {
            a: DMat3::ZERO,
            b_u: DVec3::ZERO,
            b_v: DVec3::ZERO,
            c_tt: DMat2::ZERO,
            b_p: DVec3::ZERO,
            b_t: DVec2::ZERO,
            c: 0.0,
        }
    }
}

impl Quadric5 {
    /// `weight` times the squared 5D distance of `(p, t)` to the affine plane through the
    /// triangle's three `(position, uv)` corners (GH98 section 3.2). Zero for a triangle
    /// degenerate in 5D.
    pub(crate) fn triangle(corners: [(DVec3, DVec2); 3], weight: f64) -> Self {
        let lift = |(p, t): (DVec3, DVec2)| [p.x, p.y, p.z, t.x, t.y];
        let [p, q, r] = corners.map(lift);
        let sub = |x: &[f64; 5], y: &[f64; 5]| std::array::from_fn::<f64, 5, _>(|i| x[i] - y[i]);
        let dot = |x: &[f64; 5], y: &[f64; 5]| (0..5).map(|i| x[i] * y[i]).sum::<f64>();
        let e1 = sub(&q, &p);
        let len1 = dot(&e1, &e1).sqrt();
        if len1 == 0.0 {
            return Quadric5::default();
        }
        let e1 = e1.map(|x| x / len1);
        let pr = sub(&r, &p);
        let along = dot(&e1, &pr);
        let e2: [f64; 5] = std::array::from_fn(|i| pr[i] - along * e1[i]);
        let len2 = dot(&e2, &e2).sqrt();
        if len2 <= 1e-12 * len1 {
            return Quadric5::default();
        }
        let e2 = e2.map(|x| x / len2);
        // A = I - e1 e1ᵀ - e2 e2ᵀ, b = (p·e1) e1 + (p·e2) e2 - p, c = p·p - (p·e1)² - (p·e2)².
        let a =
            |i: usize, j: usize| weight * ((i == j) as u8 as f64 - e1[i] * e1[j] - e2[i] * e2[j]);
        let (pe1, pe2) = (dot(&p, &e1), dot(&p, &e2));
        let b: [f64; 5] = std::array::from_fn(|i| weight * (pe1 * e1[i] + pe2 * e2[i] - p[i]));
        let c = weight * (dot(&p, &p) - pe1 * pe1 - pe2 * pe2);
        Quadric5 {
            a: DMat3::from_cols_array_2d(&std::array::from_fn(|j| {
                std::array::from_fn(|i| a(i, j))
            })),
            b_u: DVec3::new(a(0, 3), a(1, 3), a(2, 3)),
            b_v: DVec3::new(a(0, 4), a(1, 4), a(2, 4)),
            c_tt: DMat2::from_cols_array(&[a(3, 3), a(4, 3), a(3, 4), a(4, 4)]),
            b_p: DVec3::new(b[0], b[1], b[2]),
            b_t: DVec2::new(b[3], b[4]),
            c,
        }
    }

    pub(crate) fn eval(&self, p: DVec3, t: DVec2) -> f64 {
        let bt = self.b_u * t.x + self.b_v * t.y;
        p.dot(self.a * p)
            + 2.0 * p.dot(bt)
            + t.dot(self.c_tt * t)
            + 2.0 * self.b_p.dot(p)
            + 2.0 * self.b_t.dot(t)
            + self.c
    }

    /// The point of the UV segment from `from` to `to` minimising `Q(p, ·)`, and its error.
    /// Along the segment the error is a parabola in the parameter; its vertex, clamped to
    /// the segment, or the cheaper end when it opens downwards (rounding on a flat one).
    pub(crate) fn best_uv_on_segment(&self, p: DVec3, from: DVec2, to: DVec2) -> (f64, DVec2) {
        // Q(p, t) = tᵀ C t + 2 gᵀ t + k for this p.
        let g = DVec2::new(self.b_u.dot(p), self.b_v.dot(p)) + self.b_t;
        let k = p.dot(self.a * p) + 2.0 * self.b_p.dot(p) + self.c;
        let at = |t: DVec2| t.dot(self.c_tt * t) + 2.0 * g.dot(t) + k;
        let d = to - from;
        let curvature = d.dot(self.c_tt * d);
        let half_slope = d.dot(self.c_tt * from) + g.dot(d);
        let s = if curvature > 0.0 {
            (-half_slope / curvature).clamp(0.0, 1.0)
        } else if at(to) < at(from) {
            1.0
        } else {
            0.0
        };
        let uv = from + d * s;
        (at(uv), uv)
    }

    /// `C⁻¹`, or `None` when the texture block carries no information (every face of the
    /// wedge degenerate): then the wedge's UV cannot be improved and is kept.
    fn texture_block_inverse(&self) -> Option<DMat2> {
        let trace = self.c_tt.x_axis.x + self.c_tt.y_axis.y;
        let det = self.c_tt.determinant();
        (trace > 0.0 && det > 1e-14 * trace * trace).then(|| self.c_tt.inverse())
    }

    /// The UV minimising `Q(p, ·)`; `fallback` when the texture block is singular.
    pub(crate) fn optimal_uv(&self, p: DVec3, fallback: DVec2) -> DVec2 {
        match self.texture_block_inverse() {
            Some(inv) => -(inv * (DVec2::new(self.b_u.dot(p), self.b_v.dot(p)) + self.b_t)),
            None => fallback,
        }
    }

    /// `min over t of Q(p, t)` as a quadric in `p` (the Schur complement of C), or, when the
    /// texture block is singular, `Q(p, fixed_uv)`.
    pub(crate) fn eliminate_uv(&self, fixed_uv: DVec2) -> Quadric3 {
        match self.texture_block_inverse() {
            Some(inv) => {
                // B C⁻¹ Bᵀ and B C⁻¹ b_t, with B = [b_u b_v].
                let bc_u = self.b_u * inv.x_axis.x + self.b_v * inv.x_axis.y;
                let bc_v = self.b_u * inv.y_axis.x + self.b_v * inv.y_axis.y;
                let bcbt = outer3(bc_u, self.b_u) + outer3(bc_v, self.b_v);
                let bcb = bc_u * self.b_t.x + bc_v * self.b_t.y;
                Quadric3 {
                    a: self.a - bcbt,
                    b: self.b_p - bcb,
                    c: self.c - self.b_t.dot(inv * self.b_t),
                }
            }
            None => self.fix_uv(fixed_uv),
        }
    }

    /// `Q(p, t)` with `t` fixed, as a quadric in `p`.
    pub(crate) fn fix_uv(&self, t: DVec2) -> Quadric3 {
        let bt = self.b_u * t.x + self.b_v * t.y;
        Quadric3 {
            a: self.a,
            b: self.b_p + bt,
            c: t.dot(self.c_tt * t) + 2.0 * self.b_t.dot(t) + self.c,
        }
    }
}

/// The error of a vertex colour (RGB) as meshoptimizer's attribute-aware simplifier measures
/// it (Hoppe 1999's attribute quadrics, Kapoulkine's `meshopt_simplifyWithAttributes`): each
/// face interpolates its corners' colours linearly, `c(p) = G p + d` over its plane, and adds
/// `weight |G p + d - c|²` for a vertex at `p` with colour `c`. The colour enters linearly
/// per channel, so it is eliminated in closed form: the best colour at `p` is the weighted
/// mean of what the faces predict there.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct ColourQuadric {
    /// `Σ weight |G p + d|²` as a quadric in `p`.
    predicted: Quadric3,
    /// Per channel, `Σ weight g_k` (the rows of G) and `Σ weight d_k`.
    gradient: [DVec3; 3],
    offset: DVec3,
    /// `Σ weight`.
    weight: f64,
}

impl ColourQuadric {
    /// `weight` times the squared distance of a colour to the triangle's linear interpolation
    /// of its corners' `colours` at the corners' `positions`; zero for a degenerate triangle.
    pub(crate) fn triangle(positions: [DVec3; 3], colours: [DVec3; 3], weight: f64) -> Self {
        let [p0, p1, p2] = positions;
        let (e1, e2) = (p1 - p0, p2 - p0);
        let normal = e1.cross(e2);
        let area2 = normal.length_squared();
        if area2 == 0.0 || weight == 0.0 {
            return ColourQuadric::default();
        }
        // The in-plane gradient of a linear function with values 0 at p0, v1 at p1, v2 at p2:
        // g = (v1 (e2 x n) + v2 (n x e1)) / |n|².
        let (g1, g2) = (e2.cross(normal) / area2, normal.cross(e1) / area2);
        let [c0, c1, c2] = colours;
        let mut quadric = ColourQuadric {
            weight,
            ..Default::default()
        };
        for k in 0..3 {
            let g = g1 * (c1[k] - c0[k]) + g2 * (c2[k] - c0[k]);
            let d = c0[k] - g.dot(p0);
            quadric.predicted += Quadric3 {
                a: outer3(g, g) * weight,
                b: g * (d * weight),
                c: d * d * weight,
            };
            quadric.gradient[k] = g * weight;
            quadric.offset[k] = d * weight;
        }
        quadric
    }

    /// The error of colour `c` at `p`.
    pub(crate) fn eval(&self, p: DVec3, c: DVec3) -> f64 {
        let predicted = self.predicted_sum(p);
        self.predicted.eval(p) - 2.0 * c.dot(predicted) + self.weight * c.length_squared()
    }

    /// `Σ weight (G p + d)` per channel.
    fn predicted_sum(&self, p: DVec3) -> DVec3 {
        DVec3::new(
            self.gradient[0].dot(p),
            self.gradient[1].dot(p),
            self.gradient[2].dot(p),
        ) + self.offset
    }

    /// The colour minimising the error at `p` (`fallback` for an empty quadric).
    pub(crate) fn optimal_colour(&self, p: DVec3, fallback: DVec3) -> DVec3 {
        if self.weight > 0.0 {
            self.predicted_sum(p) / self.weight
        } else {
            fallback
        }
    }

    /// `min over c of Q(p, c)` as a quadric in `p`.
    pub(crate) fn eliminate_colour(&self) -> Quadric3 {
        if self.weight <= 0.0 {
            return self.predicted;
        }
        let mut reduced = self.predicted;
        for k in 0..3 {
            let (g, d) = (self.gradient[k], self.offset[k]);
            reduced.a -= outer3(g, g) / self.weight;
            reduced.b -= g * (d / self.weight);
            reduced.c -= d * d / self.weight;
        }
        reduced
    }
}

impl std::ops::AddAssign<&ColourQuadric> for ColourQuadric {
    fn add_assign(&mut self, o: &Self) {
        self.predicted += o.predicted;
        for k in 0..3 {
            self.gradient[k] += o.gradient[k];
        }
        self.offset += o.offset;
        self.weight += o.weight;
    }
}

/// In place and by reference: a Quadric5 is 25 floats, and the decimator adds them up for
/// every collapse it evaluates (by value, each addition copied three of them).
impl std::ops::AddAssign<&Quadric5> for Quadric5 {
    #[inline]
    fn add_assign(&mut self, o: &Self) {
        self.a += o.a;
        self.b_u += o.b_u;
        self.b_v += o.b_v;
        self.c_tt += o.c_tt;
        self.b_p += o.b_p;
        self.b_t += o.b_t;
        self.c += o.c;
    }
}

/// `x yᵀ`.
fn outer3(x: DVec3, y: DVec3) -> DMat3 {
    DMat3::from_cols(x * y.x, x * y.y, x * y.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners() -> [(DVec3, DVec2); 3] {
        [
            (DVec3::new(0.0, 0.0, 0.0), DVec2::new(0.0, 0.0)),
            (DVec3::new(1.0, 0.0, 0.0), DVec2::new(0.5, 0.0)),
            (DVec3::new(0.0, 1.0, 0.0), DVec2::new(0.0, 0.5)),
        ]
    }

    #[test]
    fn triangle_quadric_vanishes_on_its_plane_and_measures_distance_off_it() {
        let q = Quadric5::triangle(corners(), 1.0);
        // A point of the 5D plane: position (0.4, 0.2, 0) has uv (0.2, 0.1).
        assert!(
            q.eval(DVec3::new(0.4, 0.2, 0.0), DVec2::new(0.2, 0.1))
                .abs()
                < 1e-12
        );
        // Off the surface by 0.3 along z, uv consistent: squared distance 0.09.
        assert!((q.eval(DVec3::new(0.4, 0.2, 0.3), DVec2::new(0.2, 0.1)) - 0.09).abs() < 1e-12);
        // The optimal uv of an in-plane point is its parametric uv.
        let t = q.optimal_uv(DVec3::new(0.4, 0.2, 0.0), DVec2::ZERO);
        assert!((t - DVec2::new(0.2, 0.1)).length() < 1e-12);
    }

    /// The quadrics of `corners()` and of a tilted copy of it, weights 1 and 2, and a point
    /// on neither, so that no (position, UV) has zero error.
    fn two_triangles_and_a_point_off_them() -> (Quadric5, DVec3) {
        let [c0, c1, c2] = corners();
        let tilted = [
            (c0.0, c0.1),
            (c1.0 + DVec3::Z * 0.2, c1.1),
            (c2.0, c2.1 + DVec2::X * 0.1),
        ];
        let mut q = Quadric5::triangle(corners(), 1.0);
        q += &Quadric5::triangle(tilted, 2.0);
        (q, DVec3::new(0.3, 0.1, 0.05))
    }

    #[test]
    fn best_uv_on_a_segment_is_the_minimum_of_sampled_points() {
        let (q, p) = two_triangles_and_a_point_off_them();
        // A segment through the free optimum, one that stops short of it, one beside it.
        let optimum = q.optimal_uv(p, DVec2::ZERO);
        for (from, to) in [
            (
                optimum - DVec2::new(0.2, 0.1),
                optimum + DVec2::new(0.3, 0.15),
            ),
            (DVec2::ZERO, optimum * 0.5),
            (DVec2::new(0.0, 0.4), DVec2::new(0.4, 0.4)),
        ] {
            let (error, uv) = q.best_uv_on_segment(p, from, to);
            assert!((error - q.eval(p, uv)).abs() < 1e-12);
            let sampled = (0..=1000)
                .map(|i| q.eval(p, from + (to - from) * (i as f64 / 1000.0)))
                .fold(f64::INFINITY, f64::min);
            assert!(
                error <= sampled + 1e-12 && error >= sampled - 1e-6,
                "{from} {to}: {error} vs sampled {sampled}"
            );
        }
        let (error, uv) = q.best_uv_on_segment(
            p,
            optimum - DVec2::new(0.2, 0.1),
            optimum + DVec2::new(0.3, 0.15),
        );
        assert!((uv - optimum).length() < 1e-9 && (error - q.eval(p, optimum)).abs() < 1e-12);
    }

    #[test]
    fn eliminating_uv_gives_the_minimum_over_uv() {
        let (q, p) = two_triangles_and_a_point_off_them();
        let t = q.optimal_uv(p, DVec2::ZERO);
        let reduced = q.eliminate_uv(DVec2::ZERO);
        assert!((reduced.eval(p) - q.eval(p, t)).abs() < 1e-12);
        for step in [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y] {
            assert!(q.eval(p, t + step * 1e-3) > q.eval(p, t));
        }
    }

    #[test]
    fn colour_quadric_vanishes_on_the_interpolated_colour_and_eliminates_to_its_minimum() {
        let positions = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let colours = [
            DVec3::new(0.0, 0.5, 1.0),
            DVec3::new(1.0, 0.5, 0.0),
            DVec3::new(0.0, 1.0, 0.2),
        ];
        let q = ColourQuadric::triangle(positions, colours, 2.0);
        // At (0.25, 0.5, 0): barycentric (0.25, 0.25, 0.5) of the corners.
        let p = DVec3::new(0.25, 0.5, 0.0);
        let expected = colours[0] * 0.25 + colours[1] * 0.25 + colours[2] * 0.5;
        assert!((q.optimal_colour(p, DVec3::ZERO) - expected).length() < 1e-12);
        assert!(q.eval(p, expected).abs() < 1e-12);
        // Off by 0.1 in red: weight times 0.01.
        assert!((q.eval(p, expected + DVec3::X * 0.1) - 0.02).abs() < 1e-12);
        // The gradient lies in the plane: moving off it along z changes nothing.
        assert!(q.eval(p + DVec3::Z * 0.3, expected).abs() < 1e-12);
        // Two faces that disagree: the eliminated quadric is the error at the best colour.
        let mut both = q;
        both += &ColourQuadric::triangle(positions, [DVec3::ONE; 3], 1.0);
        let best = both.optimal_colour(p, DVec3::ZERO);
        assert!((both.eliminate_colour().eval(p) - both.eval(p, best)).abs() < 1e-12);
        for step in [DVec3::X, DVec3::Y, DVec3::Z] {
            assert!(both.eval(p, best + step * 1e-3) > both.eval(p, best));
        }
    }

    #[test]
    fn default_quadrics_are_zero() {
        let (p, t) = (DVec3::new(1.0, 2.0, 3.0), DVec2::new(4.0, 5.0));
        assert_eq!(Quadric3::default().eval(p), 0.0);
        assert_eq!(Quadric5::default().eval(p, t), 0.0);
    }

    #[test]
    fn plane_quadric_is_squared_distance_and_regularised_minimum_stays_at_anchor_in_flat_directions(
    ) {
        let q = Quadric3::plane(DVec3::Z, DVec3::new(0.0, 0.0, 1.0), 2.0);
        assert!((q.eval(DVec3::new(5.0, -3.0, 4.0)) - 18.0).abs() < 1e-12);
        let anchor = DVec3::new(0.5, 0.25, 3.0);
        let p = q.regularised_minimum(anchor).unwrap();
        assert!((p - DVec3::new(0.5, 0.25, 1.0)).length() < 1e-5, "{p}");
    }
}
