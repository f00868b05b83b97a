//! Least squares through the normal equations of a sparse design (the ANOVA's 0/1 columns): the Gram matrix X'X and X'y
//! are accumulated in one pass over the rows (bounded memory: p x p, never n x p), and every
//! nested model's extra sum of squares is the quadratic form of a Schur complement, so a small
//! effect is not the difference of two large residual sums.

/// X'X, X'y and y'y of a design with `p` columns.
pub struct Gram {
    pub p: usize,
    g: Vec<f64>,
    c: Vec<f64>,
    pub yy: f64,
    pub n: usize,
}

/// A Cholesky factor of a symmetric matrix over the columns that are not aliased with
/// earlier ones (a column whose pivot falls below a relative tolerance is left out, as a
/// rank-revealing fit drops a linear combination of the others).
struct Cholesky {
    kept: Vec<usize>,
    /// Lower triangle, row-major, kept.len() squared.
    l: Vec<f64>,
}

/// A pivot below this fraction of its column's squared norm means the column is (numerically)
/// a combination of the columns before it.
const ALIASED: f64 = 1e-9;

impl Cholesky {
    /// Factors the matrix `m(i, j)` over indices `0..size`, in order.
    fn new(size: usize, m: impl Fn(usize, usize) -> f64) -> Cholesky {
        let mut kept: Vec<usize> = Vec::new();
        let mut l: Vec<f64> = Vec::new();
        // Rows of L for the kept columns, grown one at a time.
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for j in 0..size {
            let diagonal = m(j, j);
            let mut row = Vec::with_capacity(rows.len() + 1);
            for (k, &i) in kept.iter().enumerate() {
                let dot: f64 = row.iter().zip(&rows[k]).map(|(a, b)| a * b).sum();
                row.push((m(j, i) - dot) / rows[k][k]);
            }
            let pivot = diagonal - row.iter().map(|v| v * v).sum::<f64>();
            if pivot <= ALIASED * diagonal.abs() || pivot <= 0.0 {
                continue;
            }
            row.push(pivot.sqrt());
            kept.push(j);
            rows.push(row);
        }
        let k = kept.len();
        l.resize(k * k, 0.0);
        for (r, row) in rows.iter().enumerate() {
            l[r * k..r * k + row.len()].copy_from_slice(row);
        }
        Cholesky { kept, l }
    }

    /// L^-1 v, v indexed like `kept`.
    fn solve_lower(&self, v: &[f64]) -> Vec<f64> {
        let k = self.kept.len();
        let mut out = vec![0.0; k];
        for i in 0..k {
            let row = &self.l[i * k..i * k + i];
            let dot: f64 = row.iter().zip(&out).map(|(a, b)| a * b).sum();
            out[i] = (v[i] - dot) / self.l[i * k + i];
        }
        out
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Gram {
    pub fn new(p: usize) -> Gram {
        Gram {
            p,
            g: vec![0.0; p * p],
            c: vec![0.0; p],
            yy: 0.0,
            n: 0,
        }
    }

    /// Adds one row whose design entries are the values at `active` (columns sorted and
    /// distinct) and 0 elsewhere.
    pub fn add(&mut self, active: &[(usize, f64)], y: f64) {
        for (a, &(i, xi)) in active.iter().enumerate() {
            self.c[i] += xi * y;
            let row = &mut self.g[i * self.p..(i + 1) * self.p];
            for &(j, xj) in &active[a..] {
                row[j] += xi * xj;
            }
        }
        self.yy += y * y;
        self.n += 1;
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        // Only the upper triangle is accumulated.
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        self.g[i * self.p + j]
    }

    /// The extra sum of squares of the columns `added` over a model with the columns `base`,
    /// and its degrees of freedom (the added columns not aliased with the base or each other):
    /// with W = L^-1 X_b'X_a, w = L^-1 X_b'y (L L' = X_b'X_b), it is d' C^-1 d for the Schur
    /// complement C = X_a'X_a - W'W and d = X_a'y - W'w.
    pub fn extra_ss(&self, base: &[usize], added: &[usize]) -> (f64, usize) {
        let fb = Cholesky::new(base.len(), |i, j| self.at(base[i], base[j]));
        let kept: Vec<usize> = fb.kept.iter().map(|&i| base[i]).collect();
        let w_cols: Vec<Vec<f64>> = added
            .iter()
            .map(|&j| fb.solve_lower(&kept.iter().map(|&i| self.at(i, j)).collect::<Vec<_>>()))
            .collect();
        let wy = fb.solve_lower(&kept.iter().map(|&i| self.c[i]).collect::<Vec<_>>());
        let schur = Cholesky::new(added.len(), |a, b| {
            self.at(added[a], added[b]) - dot(&w_cols[a], &w_cols[b])
        });
        let d: Vec<f64> = schur
            .kept
            .iter()
            .map(|&a| self.c[added[a]] - dot(&w_cols[a], &wy))
            .collect();
        let z = schur.solve_lower(&d);
        (dot(&z, &z), schur.kept.len())
    }

    /// The residual sum of squares of the model with every column, and its rank.
    pub fn residual(&self) -> (f64, usize) {
        let all: Vec<usize> = (0..self.p).collect();
        let (explained, rank) = self.extra_ss(&[], &all);
        (self.yy - explained, rank)
    }

    /// Least-squares coefficients of the model with every column; an aliased column's is NaN
    /// (not estimable from these rows).
    pub fn coefficients(&self) -> Vec<f64> {
        let f = Cholesky::new(self.p, |i, j| self.at(i, j));
        let z = f.solve_lower(&f.kept.iter().map(|&i| self.c[i]).collect::<Vec<_>>());
        // Back substitution L' b = z.
        let k = f.kept.len();
        let mut b = vec![0.0; k];
        for i in (0..k).rev() {
            let s: f64 = ((i + 1)..k).map(|r| f.l[r * k + i] * b[r]).sum();
            b[i] = (z[i] - s) / f.l[i * k + i];
        }
        let mut out = vec![f64::NAN; self.p];
        for (slot, &i) in f.kept.iter().enumerate() {
            out[i] = b[slot];
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_line_is_fitted_and_aliased_columns_are_dropped() {
        // Columns: intercept, x in {0, 1}, and a copy of x (aliased). y = 1 + 2 x exactly,
        // plus one off point.
        let mut gram = Gram::new(3);
        for (x, y) in [(0.0, 1.0), (1.0, 3.0), (1.0, 3.0), (0.0, 2.0)] {
            let active = if x > 0.0 {
                vec![(0, 1.0), (1, 1.0), (2, 1.0)]
            } else {
                vec![(0, 1.0)]
            };
            gram.add(&active, y);
        }
        let (rss, rank) = gram.residual();
        assert_eq!(rank, 2);
        // Group means 1.5 and 3: residuals -0.5, 0, 0, 0.5.
        assert!((rss - 0.5).abs() < 1e-12, "{rss}");
        let (ss, df) = gram.extra_ss(&[0], &[1, 2]);
        assert_eq!(df, 1);
        // Between-group sum of squares: 2 * (1.5 - 2.25)^2 + 2 * (3 - 2.25)^2.
        assert!((ss - 2.25).abs() < 1e-12, "{ss}");
        let b = gram.coefficients();
        assert!((b[0] - 1.5).abs() < 1e-12 && (b[1] - 1.5).abs() < 1e-12 && b[2].is_nan());
    }
}
