//! iCID, the improved colour-image-difference measure of Preiss, Fernandes and Urban,
//! "Color-image quality assessment: from prediction to optimization" (IEEE TIP 23(3), 2014),
//! computed as the authors' MATLAB code `iCID_Metric` version 1.00 (2014/02/27) computes it
//! (`iCID.m` and its `ColorSpaceTransformations/` helpers). TMQA's paper reports it in
//! section 5.3 beside SSIM and HDR-VDP-2.
//!
//! **Direction: higher = more different (worse); 0 for identical images.** The score is
//! `1 - mean(product of the seven similarity maps)`, in [0, 1] in practice.
//!
//! The chain, each step named after the reference file it follows:
//! 1. 8-bit sRGB / 255; with `downsampling`, a box filter of side
//!    `f = max(1, round(min(H, W) / 256))` (`imfilter`, symmetric borders, MATLAB's centre
//!    for even sides) and every f-th pixel (`iCID.m`): a 650 x 550 render becomes 325 x 275.
//! 2. sRGB -> XYZ with Getreuer's `colorspace.m` (its gamma and the inverse of its
//!    XYZ -> sRGB matrix, D65).
//! 3. `FilterImageCSF.m` (iCAM, YCC-RIT opponent space, 20 cycles per degree): each channel
//!    padded to 3 H x 3 W by mirroring, multiplied in the Fourier domain by the luminance
//!    (low-pass clipped at 13.3395 cpd), red-green and blue-yellow contrast sensitivity
//!    functions, centre cut out, back to XYZ.
//! 4. XYZ -> CIELAB (`colorspace.m`, white point 0.950456, 1, 1.088754) -> LAB2000HL
//!    (`LAB2LAB2000HL.m`: clipping to L in [0, 100], a, b in [-128, 128], linear lookup
//!    of L on a 0.001 grid and bilinear lookup of a, b on the integer grid).
//! 5. The seven maps of `iCID.m` (lightness difference, contrast, structure; chroma
//!    difference; hue difference; chroma contrast and structure) from 11 x 11 Gaussian
//!    (sigma 2) local statistics over the window positions fully inside the image, the
//!    structure term of lightness raised to alpha = 3.
//!
//! Two tables come from the reference: the a, b table of LAB2000HL.mat is embedded as f32
//! (`data/lab2000hl_ab.f32le`, written by `bench/panel/icid_table.sh`); its lightness
//! table is the integral of 1/S_L of CIEDE2000, which is computed here instead.
//! Agreement with iCID.m under GNU Octave is measured by `bench/panel/icid_compare.sh`
//! (`bench/panel/icid_results.md`) and held by the golden values of `tests/icid.rs`.

use std::sync::OnceLock;

use image::RgbImage;
use rayon::prelude::*;
use rustfft::{num_complex::Complex64, FftPlanner};
use serde::Serialize;

use crate::{MetricError, Result};

/// The reference release this module follows.
pub const ICID_VERSION: &str = "iCID_Metric 1.00 (2014/02/27)";

/// Prediction intent (`Intent` of iCID.m): the constants of the chroma and hue terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum IcidIntent {
    /// Equal weight of lightness, chroma and hue (the default).
    #[default]
    Perceptual,
    /// Stronger weight of hue.
    HuePreserving,
    /// Stronger weight of chroma and hue.
    Chromatic,
}

/// Image-appearance model applied before the maps (`IAM` of iCID.m).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum IcidAppearance {
    /// Contrast-sensitivity filtering in the YCC-RIT space of iCAM (the default).
    #[default]
    #[serde(rename = "iCAM_YCC")]
    IcamYcc,
    /// No spatial filtering.
    #[serde(rename = "NONE")]
    None,
}

/// The options of iCID.m; `Default` is the reference's default call `iCID(Img1, Img2)`.
/// Fixed by the reference and not options: alpha = 3, an 11 x 11 Gaussian window of
/// sigma 2, 20 cycles per degree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct IcidParams {
    pub intent: IcidIntent,
    pub iam: IcidAppearance,
    /// Leave out chroma contrast and chroma structure (maps 6 and 7).
    pub omit_maps67: bool,
    /// Box-filter and subsample images whose shorter side is 384 px or more.
    pub downsampling: bool,
}

impl Default for IcidParams {
    fn default() -> Self {
        Self {
            intent: IcidIntent::Perceptual,
            iam: IcidAppearance::IcamYcc,
            omit_maps67: false,
            downsampling: true,
        }
    }
}

/// iCID of a pair with the reference's default options (higher = worse, 0 when identical).
pub fn icid(reference: &RgbImage, distorted: &RgbImage) -> Result<f64> {
    icid_with(reference, distorted, &IcidParams::default())
}

/// iCID of a pair with the given options. The two images are symmetric in the measure;
/// they must have the same size, at least 11 x 11 pixels after downsampling.
pub fn icid_with(reference: &RgbImage, distorted: &RgbImage, params: &IcidParams) -> Result<f64> {
    if reference.dimensions() != distorted.dimensions() {
        return Err(MetricError::Input(format!(
            "iCID needs images of the same size: reference {}x{}, distorted {}x{}",
            reference.width(),
            reference.height(),
            distorted.width(),
            distorted.height()
        )));
    }
    let (w, h) = reference.dimensions();
    let (w, h) = (w as usize, h as usize);
    let f = if params.downsampling {
        // MATLAB's round is half away from zero, as f64::round.
        ((w.min(h) as f64 / 256.0).round() as usize).max(1)
    } else {
        1
    };
    let (ws, hs) = (w.div_ceil(f), h.div_ceil(f));
    if ws < WINDOW || hs < WINDOW {
        return Err(MetricError::Input(format!(
            "iCID needs at least {WINDOW}x{WINDOW} pixels after downsampling by {f}: \
             the images are {w}x{h}"
        )));
    }
    let (xyz1, xyz2) = rayon::join(|| srgb_to_xyz(reference, f), || srgb_to_xyz(distorted, f));
    let (xyz1, xyz2) = match params.iam {
        IcidAppearance::IcamYcc => filter_csf_pair(&xyz1, &xyz2),
        IcidAppearance::None => (xyz1, xyz2),
    };
    let (lab1, lab2) = rayon::join(|| xyz_to_lab2000hl(&xyz1), || xyz_to_lab2000hl(&xyz2));
    Ok(prediction(&lab1, &lab2, params))
}

/// One channel, row-major.
#[derive(Clone)]
struct Plane {
    w: usize,
    h: usize,
    v: Vec<f64>,
}

impl Plane {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            v: vec![0.0; w * h],
        }
    }
}

/// Index into a side of length n after symmetric extension with the edge repeated
/// (MATLAB's 'symmetric'): -1 -> 0, n -> n - 1. Valid for -n <= i < 2n.
fn mirror(i: isize, n: usize) -> usize {
    let n = n as isize;
    let j = if i < 0 {
        -i - 1
    } else if i >= n {
        2 * n - 1 - i
    } else {
        i
    };
    j as usize
}

/// Sums of the f x f blocks iCID.m averages when downsampling, per channel:
/// `imfilter(ones(f)/f^2, 'symmetric', 'same')` is a correlation whose origin is element
/// floor((f + 1) / 2), followed by rows and columns 1:f:end. With f = 1, the pixels.
fn block_sums(img: &RgbImage, f: usize) -> (usize, usize, [Vec<u32>; 3]) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (ws, hs) = (w.div_ceil(f), h.div_ceil(f));
    let origin = (f.div_ceil(2) - 1) as isize;
    let raw = img.as_raw();
    let mut out = [
        vec![0u32; ws * hs],
        vec![0u32; ws * hs],
        vec![0u32; ws * hs],
    ];
    for y in 0..hs {
        for x in 0..ws {
            for dy in 0..f {
                let sy = mirror((y * f + dy) as isize - origin, h);
                for dx in 0..f {
                    let sx = mirror((x * f + dx) as isize - origin, w);
                    let p = &raw[3 * (sy * w + sx)..3 * (sy * w + sx) + 3];
                    for c in 0..3 {
                        out[c][y * ws + x] += p[c] as u32;
                    }
                }
            }
        }
    }
    (ws, hs, out)
}

fn apply3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

fn inverse3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let cof = |r: usize, c: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
        m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]
    };
    let det = m[0][0] * cof(0, 0) + m[0][1] * cof(0, 1) + m[0][2] * cof(0, 2);
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = cof(c, r) / det;
        }
    }
    inv
}

/// Maps every pixel of three planes through `op`.
fn map_pixels(src: &[Plane; 3], op: impl Fn([f64; 3]) -> [f64; 3]) -> [Plane; 3] {
    let (w, h) = (src[0].w, src[0].h);
    let mut out = [Plane::new(w, h), Plane::new(w, h), Plane::new(w, h)];
    for i in 0..w * h {
        let o = op([src[0].v[i], src[1].v[i], src[2].v[i]]);
        for c in 0..3 {
            out[c].v[i] = o[c];
        }
    }
    out
}

/// iCID.m's sRGB in [0, 1] (downsampled by `f`) through colorspace.m's 'RGB->XYZ': its
/// inverse sRGB gamma and the inverse of its XYZ -> sRGB matrix. A block mean takes one of
/// 255 f^2 + 1 values, so the gamma is tabulated.
fn srgb_to_xyz(img: &RgbImage, f: usize) -> [Plane; 3] {
    const XYZ_TO_RGB: [[f64; 3]; 3] = [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.057],
    ];
    let m = inverse3(&XYZ_TO_RGB);
    let full = (255 * f * f) as f64;
    let linear: Vec<f64> = (0..=255 * f * f)
        .map(|s| {
            let v = s as f64 / full;
            if v <= 0.040_448_236_277_107_6 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        })
        .collect();
    let (w, h, sums) = block_sums(img, f);
    let mut out = [Plane::new(w, h), Plane::new(w, h), Plane::new(w, h)];
    for i in 0..w * h {
        let rgb = [0, 1, 2].map(|c| linear[sums[c][i] as usize]);
        let xyz = apply3(&m, rgb);
        for c in 0..3 {
            out[c].v[i] = xyz[c];
        }
    }
    out
}

/// XYZ -> YCC-RIT of FilterImageCSF.m ("Color Imaging: Fundamentals and Applications").
const XYZ_TO_YCC: [[f64; 3]; 3] = [
    [0.0556, 0.9981, -0.0254],
    [0.9510, -0.9038, 0.0000],
    [0.0386, 1.0822, -1.0276],
];
const CYCLES_PER_DEGREE: f64 = 20.0;

/// FilterImageCSF's luminance CSF (Reinhard et al.), made low-pass: 1 up to its second
/// crossing of 1 at 13.3395 cpd.
fn csf_lum(f: f64) -> f64 {
    if f <= 13.3395 {
        1.0
    } else {
        0.63 * f.powf(0.616) * (-0.085 * f).exp()
    }
}

/// FilterImageCSF's red-green CSF, normalised to 1 at DC.
fn csf_rg(f: f64) -> f64 {
    let (a1, b1, c1, a2, b2, c2) = (91.228, 0.0003, 2.803, 74.907, 0.0038, 2.601);
    (a1 * (-b1 * f.powf(c1)).exp() + a2 * (-b2 * f.powf(c2)).exp()) / (a1 + a2)
}

/// FilterImageCSF's blue-yellow CSF, normalised to 1 at DC.
fn csf_by(f: f64) -> f64 {
    let (a1, b1, c1, a2, b2, c2) = (5.623, 0.00001, 3.4066, 41.9363, 0.083, 1.3684);
    (a1 * (-b1 * f.powf(c1)).exp() + a2 * (-b2 * f.powf(c2)).exp()) / (a1 + a2)
}

/// The three CSFs of FilterImageCSF.m on the spectrum of a `wf` x `hf` padded image, for the
/// frequencies (kx, ky) with kx <= wf / 2, ky <= hf / 2 (the others mirror them): FilterImageCSF's
/// distance from DC, each axis normalised by its largest (DistX / max(DistX)), times 20 cpd.
struct CsfTable {
    wf: usize,
    hf: usize,
    /// Per channel, (hf / 2 + 1) rows of (wf / 2 + 1).
    gain: [Vec<f64>; 3],
}

impl CsfTable {
    fn new(wf: usize, hf: usize) -> Self {
        let (qw, qh) = (wf / 2 + 1, hf / 2 + 1);
        let (mx, my) = ((wf / 2) as f64, (hf / 2) as f64);
        let dist: Vec<f64> = (0..qh * qw)
            .map(|i| {
                let (dy, dx) = ((i / qw) as f64 / my, (i % qw) as f64 / mx);
                (dx * dx + dy * dy).sqrt() * CYCLES_PER_DEGREE
            })
            .collect();
        let gain = [csf_lum as fn(f64) -> f64, csf_rg, csf_by]
            .map(|csf| dist.iter().map(|&d| csf(d)).collect());
        Self { wf, hf, gain }
    }

    /// The table for one padded size, kept for the next pair (a study scores one size).
    fn for_size(wf: usize, hf: usize) -> std::sync::Arc<Self> {
        static LAST: std::sync::Mutex<Option<std::sync::Arc<CsfTable>>> =
            std::sync::Mutex::new(None);
        let mut last = LAST.lock().unwrap_or_else(|e| e.into_inner());
        match &*last {
            Some(t) if t.wf == wf && t.hf == hf => t.clone(),
            _ => {
                let t = std::sync::Arc::new(Self::new(wf, hf));
                *last = Some(t.clone());
                t
            }
        }
    }

    /// Gains of channel `c` along the column of frequency `kx`, for ky = 0..hf.
    fn column(&self, c: usize, kx: usize) -> impl Iterator<Item = f64> + '_ {
        let qw = self.wf / 2 + 1;
        let kx = kx.min(self.wf - kx);
        (0..self.hf).map(move |ky| self.gain[c][ky.min(self.hf - ky) * qw + kx])
    }
}

/// FilterImageCSF.m with 'cpd' 20, 'wrk_space' 'YCC-RIT', 'pad_image' 'both', on both
/// images at once. Each CSF is real and even in frequency, so filtering `a + i b` gives
/// `filtered(a) + i filtered(b)`: one complex transform serves the two images.
/// The padded image is the original mirrored on every side (3 H x 3 W); its rows repeat
/// the H original rows, so only those are transformed along x, and only the H centre rows
/// are transformed back along x.
fn filter_csf_pair(xyz1: &[Plane; 3], xyz2: &[Plane; 3]) -> ([Plane; 3], [Plane; 3]) {
    let (w, h) = (xyz1[0].w, xyz1[0].h);
    let (wf, hf) = (3 * w, 3 * h);
    let to_ycc = |xyz: &[Plane; 3]| map_pixels(xyz, |p| apply3(&XYZ_TO_YCC, p));
    let (ycc1, ycc2) = (to_ycc(xyz1), to_ycc(xyz2));

    let mut planner = FftPlanner::<f64>::new();
    let (row_fwd, row_inv) = (planner.plan_fft_forward(wf), planner.plan_fft_inverse(wf));
    let (col_fwd, col_inv) = (planner.plan_fft_forward(hf), planner.plan_fft_inverse(hf));
    let csf = CsfTable::for_size(wf, hf);
    let scale = 1.0 / (wf * hf) as f64;
    let zero = Complex64::new(0.0, 0.0);

    let mut out1 = [Plane::new(w, h), Plane::new(w, h), Plane::new(w, h)];
    let mut out2 = out1.clone();
    for c in 0..3 {
        let (p1, p2) = (&ycc1[c], &ycc2[c]);
        // The luminance channel is filtered without its mean (FilterImageCSF.m); the CSF
        // is 1 at DC, so this only keeps the transform's rounding small.
        let mean = |p: &Plane| p.v.iter().sum::<f64>() / p.v.len() as f64;
        let (m1, m2) = if c == 0 {
            (mean(p1), mean(p2))
        } else {
            (0.0, 0.0)
        };

        // Forward along x, for the h distinct rows of the padded image.
        let mut rows = vec![zero; h * wf];
        rows.par_chunks_mut(wf).enumerate().for_each(|(y, row)| {
            for (xp, z) in row.iter_mut().enumerate() {
                let x = mirror(xp as isize - w as isize, w);
                *z = Complex64::new(p1.v[y * w + x] - m1, p2.v[y * w + x] - m2);
            }
            let mut scratch = vec![zero; row_fwd.get_inplace_scratch_len()];
            row_fwd.process_with_scratch(row, &mut scratch);
        });
        let cols = transpose(&rows, wf, h);
        // Along y: forward, CSF, inverse; keep the h centre rows (stored column by column).
        let mut centre = vec![zero; wf * h];
        centre.par_chunks_mut(h).enumerate().for_each(|(kx, keep)| {
            let src = &cols[kx * h..(kx + 1) * h];
            let mut col: Vec<Complex64> = (0..hf)
                .map(|yp| src[mirror(yp as isize - h as isize, h)])
                .collect();
            let len = col_fwd
                .get_inplace_scratch_len()
                .max(col_inv.get_inplace_scratch_len());
            let mut scratch = vec![zero; len];
            col_fwd.process_with_scratch(&mut col, &mut scratch);
            for (z, g) in col.iter_mut().zip(csf.column(c, kx)) {
                *z *= g;
            }
            col_inv.process_with_scratch(&mut col, &mut scratch);
            keep.copy_from_slice(&col[h..2 * h]);
        });
        // Inverse along x for the centre rows; keep the centre columns.
        let mut back = transpose(&centre, h, wf);
        back.par_chunks_mut(wf).for_each(|row| {
            let mut scratch = vec![zero; row_inv.get_inplace_scratch_len()];
            row_inv.process_with_scratch(row, &mut scratch);
        });
        for y in 0..h {
            for (x, z) in back[y * wf + w..y * wf + 2 * w].iter().enumerate() {
                out1[c].v[y * w + x] = z.re * scale + m1;
                out2[c].v[y * w + x] = z.im * scale + m2;
            }
        }
    }
    let ycc_to_xyz = inverse3(&XYZ_TO_YCC);
    let back = |ycc: &[Plane; 3]| map_pixels(ycc, |p| apply3(&ycc_to_xyz, p));
    (back(&out1), back(&out2))
}

/// `src` holds `rows` rows of `w`; the result holds `w` rows of `rows`.
fn transpose(src: &[Complex64], w: usize, rows: usize) -> Vec<Complex64> {
    const B: usize = 32;
    let mut out = vec![Complex64::new(0.0, 0.0); src.len()];
    for y0 in (0..rows).step_by(B) {
        for x0 in (0..w).step_by(B) {
            for y in y0..(y0 + B).min(rows) {
                for x in x0..(x0 + B).min(w) {
                    out[x * rows + y] = src[y * w + x];
                }
            }
        }
    }
    out
}

/// colorspace.m's 'XYZ->Lab' (its D65 white point and its cube-root threshold 0.008856).
fn xyz_to_lab(p: [f64; 3]) -> [f64; 3] {
    const WHITE: [f64; 3] = [0.950456, 1.0, 1.088754];
    let f = |t: f64| {
        if t < 0.008856 {
            t * (841.0 / 108.0) + 4.0 / 29.0
        } else {
            t.cbrt()
        }
    };
    let (fx, fy, fz) = (f(p[0] / WHITE[0]), f(p[1] / WHITE[1]), f(p[2] / WHITE[2]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// LAB2000HL lightness on L* = 0, 0.001, ..., 100: the integral of 1/S_L, S_L being
/// CIEDE2000's lightness weighting (Lissner and Urban 2012), by 3-point Gauss-Legendre on
/// each step. LAB2000HL.mat's `L` holds the same values to 7e-10.
pub fn lightness_table() -> &'static [f64] {
    static TABLE: OnceLock<Vec<f64>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let inv_sl = |l: f64| {
            let d2 = (l - 50.0) * (l - 50.0);
            1.0 / (1.0 + 0.015 * d2 / (20.0 + d2).sqrt())
        };
        let step = 0.001;
        let node = 0.5 * (0.6f64).sqrt();
        let mut table = Vec::with_capacity(100_001);
        let mut acc = 0.0;
        table.push(acc);
        for k in 0..100_000 {
            let mid = (k as f64 + 0.5) * step;
            acc += step / 18.0
                * (5.0 * inv_sl(mid - node * step)
                    + 8.0 * inv_sl(mid)
                    + 5.0 * inv_sl(mid + node * step));
            table.push(acc);
        }
        table
    })
}

/// LAB2000HL.mat's RegularGrid: a and b of LAB2000HL at CIELAB (a*, b*) on the integer grid
/// -128..128, channel-major, then b*, then a*.
pub fn chroma_table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        include_bytes!("../data/lab2000hl_ab.f32le")
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    })
}

/// The side of [`chroma_table`]'s grid: a* and b* from -128 to 128.
pub const CHROMA_SIDE: usize = 257;

/// ImageXYZ2LAB2000HL.m: CIELAB, clipped, then LAB2LAB2000HL.m's interp1 / interp2.
fn xyz_to_lab2000hl(xyz: &[Plane; 3]) -> [Plane; 3] {
    let lt = lightness_table();
    let ct = chroma_table();
    map_pixels(xyz, |p| {
        let [l, a, b] = xyz_to_lab(p);
        let l = l.clamp(0.0, 100.0) * 1000.0;
        let k = (l.floor() as usize).min(lt.len() - 2);
        let t = l - k as f64;
        let l_hl = lt[k] + t * (lt[k + 1] - lt[k]);

        let u = a.clamp(-128.0, 128.0) + 128.0;
        let v = b.clamp(-128.0, 128.0) + 128.0;
        let (j, i) = (
            (u.floor() as usize).min(CHROMA_SIDE - 2),
            (v.floor() as usize).min(CHROMA_SIDE - 2),
        );
        let (fu, fv) = (u - j as f64, v - i as f64);
        let bilinear = |chan: usize| {
            let at = |ii: usize, jj: usize| {
                ct[chan * CHROMA_SIDE * CHROMA_SIDE + ii * CHROMA_SIDE + jj] as f64
            };
            (1.0 - fv) * ((1.0 - fu) * at(i, j) + fu * at(i, j + 1))
                + fv * ((1.0 - fu) * at(i + 1, j) + fu * at(i + 1, j + 1))
        };
        [l_hl, bilinear(0), bilinear(1)]
    })
}

/// iCID.m's window: fspecial('gaussian', 11, 2), which is the outer product of this
/// normalised 1-D Gaussian.
const WINDOW: usize = 11;
fn window_1d() -> [f64; WINDOW] {
    let mut g = [0.0; WINDOW];
    let r = (WINDOW / 2) as f64;
    for (i, v) in g.iter_mut().enumerate() {
        let x = i as f64 - r;
        *v = (-x * x / (2.0 * 2.0 * 2.0)).exp();
    }
    let sum: f64 = g.iter().sum();
    g.map(|v| v / sum)
}

/// filter2(window, p, 'valid'), separably.
fn filter_valid(p: &[f64], w: usize, h: usize, g: &[f64; WINDOW]) -> Vec<f64> {
    let (wo, ho) = (w + 1 - WINDOW, h + 1 - WINDOW);
    let mut horiz = vec![0.0; wo * h];
    for y in 0..h {
        let row = &p[y * w..(y + 1) * w];
        for x in 0..wo {
            horiz[y * wo + x] = g.iter().zip(&row[x..x + WINDOW]).map(|(a, b)| a * b).sum();
        }
    }
    let mut out = vec![0.0; wo * ho];
    for y in 0..ho {
        let o = &mut out[y * wo..(y + 1) * wo];
        for (k, gk) in g.iter().enumerate() {
            let src = &horiz[(y + k) * wo..(y + k + 1) * wo];
            for (a, b) in o.iter_mut().zip(src) {
                *a += gk * b;
            }
        }
    }
    out
}

/// The maps and the prediction of iCID.m ("CALCULATE PREMAPS" to "CALCULATE PREDICTION").
fn prediction(lab1: &[Plane; 3], lab2: &[Plane; 3], params: &IcidParams) -> f64 {
    let (w, h) = (lab1[0].w, lab1[0].h);
    let n = w * h;
    let (l1, a1, b1) = (&lab1[0].v, &lab1[1].v, &lab1[2].v);
    let (l2, a2, b2) = (&lab2[0].v, &lab2[1].v, &lab2[2].v);
    let c1: Vec<f64> = (0..n)
        .map(|i| (a1[i] * a1[i] + b1[i] * b1[i]).sqrt())
        .collect();
    let c2: Vec<f64> = (0..n)
        .map(|i| (a2[i] * a2[i] + b2[i] * b2[i]).sqrt())
        .collect();
    // The hue difference's local magnitude; rounding can make the radicand a hair below 0
    // where the reference's sqrt turns imaginary and its result keeps the real part.
    let dh: Vec<f64> = (0..n)
        .map(|i| {
            let (da, db, dc) = (a1[i] - a2[i], b1[i] - b2[i], c1[i] - c2[i]);
            (da * da + db * db - dc * dc).max(0.0).sqrt()
        })
        .collect();
    let prod = |x: &[f64], y: &[f64]| -> Vec<f64> { x.iter().zip(y).map(|(a, b)| a * b).collect() };
    let inputs: Vec<Vec<f64>> = vec![
        l1.clone(),
        c1.clone(),
        l2.clone(),
        c2.clone(),
        prod(l1, l1),
        prod(l2, l2),
        prod(&c1, &c1),
        prod(&c2, &c2),
        dh,
        prod(l1, l2),
        prod(&c1, &c2),
    ];
    let g = window_1d();
    let f: Vec<Vec<f64>> = inputs
        .par_iter()
        .map(|p| filter_valid(p, w, h, &g))
        .collect();
    let [mu_l1, mu_c1, mu_l2, mu_c2, l1_sq, l2_sq, c1_sq, c2_sq, dh_mean, l12, c12] =
        <[Vec<f64>; 11]>::try_from(f).expect("eleven filtered planes");

    let consts = match params.intent {
        IcidIntent::Perceptual => [0.002, 10.0, 10.0, 0.002, 0.002, 10.0, 10.0],
        IcidIntent::HuePreserving => [0.002, 10.0, 10.0, 0.002, 0.02, 10.0, 10.0],
        IcidIntent::Chromatic => [0.002, 10.0, 10.0, 0.02, 0.02, 10.0, 10.0],
    };
    const ALPHA: i32 = 3;
    let total: f64 = (0..mu_l1.len())
        .map(|i| {
            let var = |sq: f64, mu: f64| (sq - mu * mu).max(0.0);
            let (sl1_sq, sl2_sq) = (var(l1_sq[i], mu_l1[i]), var(l2_sq[i], mu_l2[i]));
            let (sc1_sq, sc2_sq) = (var(c1_sq[i], mu_c1[i]), var(c2_sq[i], mu_c2[i]));
            let (sl1, sl2, sc1, sc2) = (sl1_sq.sqrt(), sl2_sq.sqrt(), sc1_sq.sqrt(), sc2_sq.sqrt());
            let dl_sq = (mu_l1[i] - mu_l2[i]).powi(2);
            let dc_sq = (mu_c1[i] - mu_c2[i]).powi(2);
            let dh_sq = dh_mean[i] * dh_mean[i];
            let sl12 = l12[i] - mu_l1[i] * mu_l2[i];
            let sc12 = c12[i] - mu_c1[i] * mu_c2[i];

            let lightness_diff = 1.0 / (consts[0] * dl_sq + 1.0);
            let lightness_contrast = (consts[1] + 2.0 * sl1 * sl2) / (consts[1] + sl1_sq + sl2_sq);
            let lightness_structure = (consts[2] + sl12.abs()) / (consts[2] + sl1 * sl2);
            let chroma_diff = 1.0 / (consts[3] * dc_sq + 1.0);
            let hue_diff = 1.0 / (consts[4] * dh_sq + 1.0);
            let mut sim = lightness_diff
                * lightness_contrast
                * lightness_structure.powi(ALPHA)
                * chroma_diff
                * hue_diff;
            if !params.omit_maps67 {
                let chroma_contrast = (consts[5] + 2.0 * sc1 * sc2) / (consts[5] + sc1_sq + sc2_sq);
                let chroma_structure = (consts[6] + sc12.abs()) / (consts[6] + sc1 * sc2);
                sim *= chroma_contrast * chroma_structure;
            }
            sim
        })
        .sum();
    1.0 - total / mu_l1.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lightness_table_matches_lab2000hl_mat() {
        // Values of LAB2000HL.mat's `L` (iCID_Metric 1.00) at L* = 0.001, 25, 50, 100.
        let t = lightness_table();
        for (k, want) in [
            (1, 0.000_572_406_453_812_413_1),
            (25_000, 16.121_422_654_203_403),
            (50_000, 37.576_593_209_068_4),
            (100_000, 75.153_186_418_341_66),
        ] {
            assert!((t[k] - want).abs() < 1e-9, "L[{k}] = {} vs {want}", t[k]);
        }
    }

    #[test]
    fn chroma_table_is_the_lab2000hl_grid() {
        // RegularGrid(1, 1, :) and (1, 2, :) of LAB2000HL.mat: (a*, b*) = (-128, -128), (-127, -128).
        let t = chroma_table();
        assert_eq!(t.len(), 2 * CHROMA_SIDE * CHROMA_SIDE);
        assert!((t[0] as f64 + 40.615_128_73).abs() < 1e-5);
        assert!((t[1] as f64 + 40.457_458_64).abs() < 1e-5);
        assert!((t[CHROMA_SIDE * CHROMA_SIDE] as f64 + 36.343_124).abs() < 1e-5);
    }

    #[test]
    fn downsampling_sums_f_by_f_blocks_from_the_matlab_origin() {
        // 2 x 2 blocks starting at the first pixel (origin element 1 of a side-2 kernel),
        // the last odd row mirrored onto itself.
        let img = RgbImage::from_fn(4, 3, |x, y| image::Rgb([(10 * y + x) as u8, 0, 255]));
        let (w, h, [r, _, b]) = block_sums(&img, 2);
        assert_eq!((w, h), (2, 2));
        assert_eq!(
            r,
            vec![
                1 + 10 + 11,
                2 + 3 + 12 + 13,
                20 + 21 + 20 + 21,
                22 + 23 + 22 + 23
            ]
        );
        assert_eq!(b, vec![4 * 255; 4]);
        // f = 3: origin element 2, so the first block mirrors row and column -1 onto 0:
        // rows 0, 0, 1 and columns 0, 0, 1, i.e. twice (0, 0, 1) plus once (10, 10, 11).
        let (_, _, [r, ..]) = block_sums(&img, 3);
        assert_eq!(r[0], 2 + 31);
    }
}
