//! A 2-D array of f64, row-major; row `y` is the reference's (MATLAB's) row index.

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Plane {
    pub h: usize,
    pub w: usize,
    pub d: Vec<f64>,
}

impl Plane {
    pub fn new(h: usize, w: usize, value: f64) -> Plane {
        Plane {
            h,
            w,
            d: vec![value; h * w],
        }
    }

    pub fn at(&self, y: usize, x: usize) -> f64 {
        self.d[y * self.w + x]
    }

    pub fn map(&self, f: impl Fn(f64) -> f64) -> Plane {
        Plane {
            h: self.h,
            w: self.w,
            d: self.d.iter().map(|&v| f(v)).collect(),
        }
    }

    /// Element-wise `f(self, other)`; the sizes must match.
    pub fn zip(&self, other: &Plane, f: impl Fn(f64, f64) -> f64) -> Plane {
        debug_assert_eq!((self.h, self.w), (other.h, other.w));
        Plane {
            h: self.h,
            w: self.w,
            d: self
                .d
                .iter()
                .zip(&other.d)
                .map(|(&a, &b)| f(a, b))
                .collect(),
        }
    }

    pub fn mean(&self) -> f64 {
        self.d.iter().sum::<f64>() / self.d.len() as f64
    }

    pub fn max(&self) -> f64 {
        self.d.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }
}
