//! The release's default model parameters (`hdrvdp_parse_options.m`) and its closed-form
//! models of the eye: optical MTF (`hdrvdp_mtf.m`), neural CSF (`hdrvdp_ncsf.m`), cone and
//! rod sensitivities (`hdrvdp_joint_rod_cone_sens.m`, `hdrvdp_rod_sens.m`) and the
//! photoreceptor non-linearity tables (`create_pn_jnd` in `hdrvdp_visual_pathway.m`).

use crate::fft::linspace;

/// The release's default `sensitivity_correction`: the peak contrast sensitivity of Daly's
/// CSF at 30 cd/m^2 (0.006894596) over 10^-2.4 (its default peak sensitivity 2.4).
fn sensitivity_correction() -> f64 {
    0.006894596 / 10f64.powf(-2.4)
}

pub(crate) const MASK_P: f64 = 0.544068;
pub(crate) const MASK_SELF: f64 = 0.189065;
pub(crate) const MASK_XO: f64 = 0.449199;
pub(crate) const MASK_XN: f64 = 1.52512;
pub(crate) const MASK_Q: f64 = 0.49576;
/// `psych_func_slope = log10(3.5)`.
pub(crate) fn psych_func_slope() -> f64 {
    3.5f64.log10()
}

/// Rows: `csf_lums`; columns: the four CSF parameters used (`csf_params(:, 2:5)`).
const CSF_LUMS: [f64; 6] = [0.002, 0.02, 0.2, 2.0, 20.0, 150.0];
const CSF_PARAMS: [[f64; 4]; 6] = [
    [0.991265, 3.74038, 0.50722, 4.46044],
    [0.800889, 3.54104, 0.682505, 4.94958],
    [0.476505, 4.37453, 0.750315, 5.28678],
    [0.405782, 4.40602, 0.935314, 5.61425],
    [0.334278, 3.79542, 1.07327, 6.4635],
    [0.394533, 2.7755, 1.16577, 7.45665],
];
const CSF_SA: [f64; 4] = [30.162, 4.0627, 1.6596, 0.2712];
const CSF_SR_PAR: [f64; 6] = [1.1732, 1.1478, 1.2167, 0.5547, 2.9899, 1.1414];

/// `quality_band_freq` (decreasing) and `quality_band_w`: the per-band weights of Q.
pub(crate) const QUALITY_BAND_FREQ: [f64; 10] = [
    60.0, 30.0, 15.0, 7.5, 3.75, 1.875, 0.9375, 0.4688, 0.2344, 0.1172,
];
pub(crate) const QUALITY_BAND_W: [f64; 10] = [
    0.0, 0.2832, 0.2832, 0.2142, 0.2690, 0.0398, 0.0003, 0.0003, 0.0, 0.0,
];

/// MATLAB's `interp1(x, y, xi)` (linear) for increasing x, xi inside [x0, xn].
pub(crate) fn interp1(x: &[f64], y: &[f64], xi: f64) -> f64 {
    let n = x.len();
    // Index of the segment [x[k], x[k+1]] holding xi (the last one for xi == x[n-1]).
    let k = x.partition_point(|&v| v <= xi).clamp(1, n - 1) - 1;
    let t = (xi - x[k]) / (x[k + 1] - x[k]);
    y[k] + t * (y[k + 1] - y[k])
}

/// `hdrvdp_mtf(rho)`: optical modulation transfer of the eye at rho cycles per degree.
pub(crate) fn mtf(rho: f64) -> f64 {
    let (p0, p1) = (0.061466549455263, 0.9972737002377707);
    let a = [
        p1 * 0.426,
        p1 * 0.574,
        (1.0 - p1) * p0,
        (1.0 - p1) * (1.0 - p0),
    ];
    let b = [0.028, 0.37, 37.0, 360.0];
    (0..4).map(|k| a[k] * (-b[k] * rho).exp()).sum()
}

/// The CSF parameters interpolated in log luminance (clamped to the table), for
/// [`ncsf`].
pub(crate) fn csf_params(lum: f64) -> [f64; 4] {
    let lut: Vec<f64> = CSF_LUMS.iter().map(|l| l.log10()).collect();
    let ll = lum.log10().clamp(lut[0], lut[5]);
    let mut p = [0.0; 4];
    for (k, pk) in p.iter_mut().enumerate() {
        let col: Vec<f64> = CSF_PARAMS.iter().map(|r| r[k]).collect();
        *pk = interp1(&lut, &col, ll);
    }
    p
}

/// `hdrvdp_ncsf(rho, lum)`: neural contrast sensitivity; 0 at rho = 0 (the formula's
/// 1/(1 - exp(0)) is infinite there, as in the reference).
pub(crate) fn ncsf(rho: f64, p: &[f64; 4]) -> f64 {
    let high = 1.0 / (1.0 - (-(rho / 7.0).powi(2)).exp()).powf(p[2]);
    p[3] * 1.0 / ((1.0 + (p[0] * rho).powf(p[1])) * high).powf(0.5)
}

fn joint_rod_cone_sens(la: f64) -> f64 {
    CSF_SA[0] * ((CSF_SA[1] / la).powf(CSF_SA[2]) + 1.0).powf(-CSF_SA[3])
}

fn rod_sens(la: f64) -> f64 {
    let [peak_l, low_s, low_exp, high_s, high_exp, rod_sens] = CSF_SR_PAR;
    let d = (la / peak_l).log10().abs();
    let s = if la > peak_l {
        (-d.powf(high_exp) / high_s).exp()
    } else {
        (-d.powf(low_exp) / low_s).exp()
    };
    s * 10f64.powf(rod_sens)
}

/// A photoreceptor non-linearity: response (in JND) at log10 luminances `y0, y0 + dy, ...`.
pub(crate) struct Transducer {
    y0: f64,
    dy: f64,
    /// The luminance range of the table, `10^y0 ..= 10^y_last`.
    l_min: f64,
    l_max: f64,
    jnd: Vec<f64>,
}

impl Transducer {
    /// `pointOp(log10(clamp(l, 10^y0, 10^y_last)), jnd, y0, dy)` (MEX `pointOp.c`): linear
    /// interpolation in the table, the index truncated and kept inside it.
    pub fn apply(&self, l: f64) -> f64 {
        let x = l.clamp(self.l_min, self.l_max).log10();
        let pos = (x - self.y0) / self.dy;
        let idx = (pos as isize).clamp(0, self.jnd.len() as isize - 2) as usize;
        self.jnd[idx] + (self.jnd[idx + 1] - self.jnd[idx]) * (pos - idx as f64)
    }
}

/// `build_jndspace_from_S`: cumulative trapezoidal integral of S ln 10 over log luminance.
fn jnd_space(l: &[f64], s: &[f64]) -> Transducer {
    let mut jnd = vec![0.0; l.len()];
    for k in 1..l.len() {
        let (a, b) = (
            s[k - 1] * std::f64::consts::LN_10,
            s[k] * std::f64::consts::LN_10,
        );
        jnd[k] = jnd[k - 1] + 0.5 * (l[k] - l[k - 1]) * (a + b);
    }
    let correction = sensitivity_correction();
    for v in &mut jnd {
        *v *= correction;
    }
    Transducer {
        y0: l[0],
        dy: l[1] - l[0],
        l_min: 10f64.powf(l[0]),
        l_max: 10f64.powf(l[l.len() - 1]),
        jnd,
    }
}

/// `create_pn_jnd`: the cone (L = M) and rod transducers, with the release's
/// `sensitivity_correction` applied.
pub(crate) fn transducers() -> (Transducer, Transducer) {
    let c_l: Vec<f64> = linspace(-5.0, 5.0, 2048)
        .into_iter()
        .map(|e| 10f64.powf(e))
        .collect();
    let s_a: Vec<f64> = c_l.iter().map(|&l| joint_rod_cone_sens(l)).collect();
    let s_r: Vec<f64> = c_l.iter().map(|&l| rod_sens(l)).collect();
    let diff: Vec<f64> = s_a
        .iter()
        .zip(&s_r)
        .map(|(a, r)| (a - r).max(1e-3))
        .collect();
    let last = c_l[c_l.len() - 1];
    let s_c: Vec<f64> = c_l
        .iter()
        .map(|&l| 0.5 * interp1(&c_l, &diff, (2.0 * l).min(last)))
        .collect();
    let log_l: Vec<f64> = c_l.iter().map(|l| l.log10()).collect();
    (jnd_space(&log_l, &s_c), jnd_space(&log_l, &s_r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interp1_is_linear_and_exact_at_knots() {
        let x = [0.0, 1.0, 3.0];
        let y = [1.0, 3.0, -1.0];
        assert_eq!(interp1(&x, &y, 0.5), 2.0);
        assert_eq!(interp1(&x, &y, 3.0), -1.0);
        assert_eq!(interp1(&x, &y, 2.0), 1.0);
    }

    #[test]
    fn mtf_passes_dc_and_csf_matches_the_reference() {
        assert!((mtf(0.0) - 1.0).abs() < 1e-12);
        assert_eq!(ncsf(0.0, &csf_params(100.0)), 0.0);
        // hdrvdp_ncsf(4, 100, ...) and hdrvdp_ncsf(0.5, 0.1, ...) under Octave.
        assert!((ncsf(4.0, &csf_params(100.0)) - 1.63448801468467).abs() < 1e-12);
        assert!((ncsf(0.5, &csf_params(0.1)) - 0.75256807949427).abs() < 1e-12);
    }
}
