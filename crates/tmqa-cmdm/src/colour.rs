//! The colours CMDM compares: one sRGB colour per vertex (the mesh's vertex colours, or its
//! texture sampled at the vertex), taken to CIELAB and then to LAB2000HL (Lissner and Urban
//! 2012), the hue-linear, perceptually uniform space CMDM works in (Nehmé et al. 2021,
//! section 4.2; MEPP2 `CMDM/rgb_to_lab.h` and `CMDM/transfo_lab2lab2000hl.h`).

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use tmqa_metric::icid;

use glam::Vec3;
use tmqa_mesh::{linear_to_srgb, srgb_to_linear, Mesh};

use crate::Error;

/// The sRGB-encoded colour in [0, 1] of every position of `mesh`, as CMDM reads it.
///
/// - A mesh without textures: its vertex colours (linear in [`Mesh::colors`], encoded back to
///   sRGB here, since CMDM's colour transform starts from sRGB). The material's `Kd` is not
///   applied: CMDM compares the meshes' colours, not a lit albedo.
/// - A textured mesh: at each wedge (a distinct UV of the vertex under one material) the
///   texture is sampled bilinearly, in linear light, at the base level, with repeat wrapping
///   and OBJ's V axis (v = 0 at the bottom row), exactly as the renderer's sampler would at
///   full resolution; a vertex on a seam (several wedges) gets the mean of its wedges in
///   linear light. A corner of an untextured material counts with its `Kd`. Vertex colours,
///   when present too, multiply the texture (as the renderer does).
///
/// Positions no triangle uses get black: they take no part in CMDM.
pub fn vertex_colours(mesh: &Mesh) -> Result<Vec<[f32; 3]>, String> {
    let textured = mesh.materials.iter().any(|m| m.texture.is_some());
    let has_colours = !mesh.colors.is_empty();
    if !textured && !has_colours {
        return Err("has neither vertex colours nor a textured material".into());
    }
    let linear: Vec<Vec3> = if textured {
        let mut sum = vec![Vec3::ZERO; mesh.positions.len()];
        let mut count = vec![0u32; mesh.positions.len()];
        let mut wedges = std::collections::HashSet::new();
        for t in &mesh.triangles {
            for c in 0..3 {
                let p = t.position[c];
                if !wedges.insert((p, t.uv[c], t.material)) {
                    continue;
                }
                let material = &mesh.materials[t.material as usize];
                let albedo = match &material.texture {
                    Some(texture) => sample_bilinear(&texture.image, mesh.uvs[t.uv[c] as usize]),
                    None => Vec3::from(material.diffuse),
                };
                sum[p as usize] += albedo;
                count[p as usize] += 1;
            }
        }
        sum.iter()
            .zip(&count)
            .enumerate()
            .map(|(i, (s, &n))| {
                let c = if n == 0 { Vec3::ZERO } else { *s / n as f32 };
                if has_colours {
                    c * mesh.colors[i]
                } else {
                    c
                }
            })
            .collect()
    } else {
        mesh.colors.clone()
    };
    Ok(linear
        .iter()
        .map(|c| c.to_array().map(linear_to_srgb))
        .collect())
}

/// Bilinear sample of an 8-bit sRGB texture at `uv`, in linear light: texel centres at
/// half-integers, repeat wrapping, v = 0 at the bottom (the renderer flips V the same way).
fn sample_bilinear(image: &image::RgbaImage, uv: glam::Vec2) -> Vec3 {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let x = f64::from(uv.x) * w as f64 - 0.5;
    let y = (1.0 - f64::from(uv.y)) * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
    let texel = |i: i64, j: i64| {
        let p = image.get_pixel(i.rem_euclid(w) as u32, j.rem_euclid(h) as u32);
        Vec3::new(
            srgb_to_linear(f32::from(p[0]) / 255.0),
            srgb_to_linear(f32::from(p[1]) / 255.0),
            srgb_to_linear(f32::from(p[2]) / 255.0),
        )
    };
    let (i, j) = (x0 as i64, y0 as i64);
    let top = texel(i, j).lerp(texel(i + 1, j), fx);
    let bottom = texel(i, j + 1).lerp(texel(i + 1, j + 1), fx);
    top.lerp(bottom, fy)
}

/// sRGB (gamma-encoded, [0, 1]) to CIELAB with MATLAB's D65 white, as MEPP2's `rgb_to_lab`
/// does (its own matrix coefficients and white point, kept so the numbers agree).
fn srgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    let decode = |c: f64| {
        if c > 0.040_448_236_277_107_6 {
            ((c + 0.055) / 1.055).powf(2.4)
        } else {
            c / 12.92
        }
    };
    let [r, g, b] = rgb.map(decode);
    let x = 0.412396 * r + 0.357583 * g + 0.180493 * b;
    let y = 0.212586 * r + 0.71517 * g + 0.0722005 * b;
    let z = 0.0192972 * r + 0.119184 * g + 0.950497 * b;
    let f = |t: f64| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            (841.0 / 108.0) * t + 4.0 / 29.0
        }
    };
    let (fx, fy, fz) = (f(x / 0.950456), f(y / 1.0), f(z / 1.088754));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// The LAB2000HL look-up tables: L (0 to 100 by 0.001) to L2000HL, and the (a, b) integer
/// grid from -128 to 128 to (a2000HL, b2000HL).
pub(crate) struct Lab2000hl {
    l_grid: Vec<f64>,
    l_values: Vec<f64>,
    /// `ab[(a + 128) * 257 + (b + 128)]`.
    ab: Vec<(f64, f64)>,
}

const AB_SIDE: usize = 257;
const L_SIZE: usize = 100_001;

/// The files of MEPP2's `FEVV/Filters/CGAL/Surface_mesh/CMDM/resources` folder that hold the
/// tables, as C arrays.
const TABLE_FILES: [&str; 5] = [
    "L_data.h",
    "RegularGridInit_0_0_1.h",
    "RegularGridInit_0_0_2.h",
    "RegularGrid_0_0_1.h",
    "RegularGrid_0_0_2.h",
];

/// The environment variable naming the tables' folder when [`crate::Options::lab2000hl_dir`]
/// does not.
pub const LAB2000HL_ENV: &str = "TMQA_LAB2000HL";

impl Lab2000hl {
    /// The tables from `dir` (or `$TMQA_LAB2000HL`), read once per folder per process; with
    /// neither, the tables tmqa ships for iCID ([`Lab2000hl::embedded`]).
    pub(crate) fn load(dir: Option<&Path>) -> Result<&'static Lab2000hl, Error> {
        let dir: PathBuf = match dir
            .map(Path::to_path_buf)
            .or_else(|| std::env::var_os(LAB2000HL_ENV).map(PathBuf::from))
        {
            Some(dir) => dir,
            None => {
                static EMBEDDED: OnceLock<Lab2000hl> = OnceLock::new();
                return Ok(EMBEDDED.get_or_init(Lab2000hl::embedded));
            }
        };
        static LOADED: OnceLock<Mutex<Vec<(PathBuf, &'static Lab2000hl)>>> = OnceLock::new();
        let mut loaded = LOADED
            .get_or_init(Default::default)
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some((_, t)) = loaded.iter().find(|(d, _)| *d == dir) {
            return Ok(t);
        }
        let tables: &'static Lab2000hl = Box::leak(Box::new(Self::read(&dir)?));
        loaded.push((dir, tables));
        Ok(tables)
    }

    fn read(dir: &Path) -> Result<Lab2000hl, Error> {
        let arrays = TABLE_FILES
            .iter()
            .map(|name| read_c_array(&dir.join(name)))
            .collect::<Result<Vec<_>, _>>()?;
        let [l_values, init_a, init_b, grid_a, grid_b]: [Vec<f64>; 5] =
            arrays.try_into().expect("five tables");
        let bad = |what: String| Error::Lab2000hl(format!("{}: {what}", dir.display()));
        if l_values.len() != L_SIZE {
            return Err(bad(format!(
                "L_data has {} values, expected {L_SIZE}",
                l_values.len()
            )));
        }
        let n = AB_SIDE * AB_SIDE;
        if [&init_a, &init_b, &grid_a, &grid_b]
            .iter()
            .any(|t| t.len() != n)
        {
            return Err(bad(format!("the (a, b) grids must have {n} values each")));
        }
        // MEPP2's initMatLABCH: entry k sits at the integer grid point the Init arrays give.
        let mut ab = vec![(0.0, 0.0); n];
        for k in 0..n {
            let (i, j) = ((init_a[k] + 128.0) as i64, (init_b[k] + 128.0) as i64);
            if !(0..AB_SIDE as i64).contains(&i) || !(0..AB_SIDE as i64).contains(&j) {
                return Err(bad(format!(
                    "grid point {k} ({}, {}) is off the grid",
                    init_a[k], init_b[k]
                )));
            }
            ab[i as usize * AB_SIDE + j as usize] = (grid_a[k], grid_b[k]);
        }
        Ok(Lab2000hl {
            l_grid: (0..L_SIZE).map(|i| i as f64 * 0.001).collect(),
            l_values,
            ab,
        })
    }

    /// The same space from the tables `tmqa-metric` holds for iCID: LAB2000HL.mat's (a, b)
    /// grid, which MEPP2's `RegularGrid_0_0_*.h` print to 4 decimals (they agree to 5.2e-5),
    /// and the lightness integral of CIEDE2000's 1/S_L, which MEPP2's `L_data.h` tabulates.
    fn embedded() -> Lab2000hl {
        let (lightness, chroma) = (icid::lightness_table(), icid::chroma_table());
        let side = icid::CHROMA_SIDE;
        debug_assert_eq!((side, lightness.len()), (AB_SIDE, L_SIZE));
        // The chroma table is channel-major, then b*, then a*; `ab` is a*-major.
        let ab = (0..AB_SIDE * AB_SIDE)
            .map(|k| {
                let (i, j) = (k / AB_SIDE, k % AB_SIDE);
                let at = j * side + i;
                (f64::from(chroma[at]), f64::from(chroma[side * side + at]))
            })
            .collect();
        Lab2000hl {
            l_grid: (0..L_SIZE).map(|i| i as f64 * 0.001).collect(),
            l_values: lightness.to_vec(),
            ab,
        }
    }

    /// sRGB to LAB2000HL: MEPP2's `lab2000hl_conversion` (linear interpolation in L, bilinear
    /// on the integer (a, b) grid).
    pub(crate) fn lab2000hl_of(&self, rgb: [f32; 3]) -> [f64; 3] {
        let [l, a, b] = srgb_to_lab(rgb.map(f64::from));
        // std::upper_bound: the first grid value above l.
        let position = self.l_grid.partition_point(|&g| g <= l).max(1);
        let l_out = if position < self.l_grid.len() {
            let (x0, x1) = (self.l_grid[position - 1], self.l_grid[position]);
            let (y0, y1) = (self.l_values[position - 1], self.l_values[position]);
            y0 + ((l - x0) / (x1 - x0)) * (y1 - y0)
        } else {
            self.l_values[position - 1]
        };
        // sRGB's gamut lies well inside the grid (|a|, |b| < 110), so the cell is in range.
        let cell = |x: f64| ((x.floor() as i64 + 128).clamp(0, AB_SIDE as i64 - 2)) as usize;
        let (i, j) = (cell(a), cell(b));
        let (x0, y0) = (i as f64 - 128.0, j as f64 - 128.0);
        let (x1, y1) = (x0 + 1.0, y0 + 1.0);
        let q = |di: usize, dj: usize| self.ab[(i + di) * AB_SIDE + j + dj];
        let bilinear = |q00: f64, q10: f64, q01: f64, q11: f64| {
            1.0 / ((x1 - x0) * (y1 - y0))
                * (q00 * (x1 - a) * (y1 - b)
                    + q10 * (a - x0) * (y1 - b)
                    + q01 * (x1 - a) * (b - y0)
                    + q11 * (a - x0) * (b - y0))
        };
        let (q00, q10, q01, q11) = (q(0, 0), q(1, 0), q(0, 1), q(1, 1));
        [
            l_out,
            bilinear(q00.0, q10.0, q01.0, q11.0),
            bilinear(q00.1, q10.1, q01.1, q11.1),
        ]
    }
}

/// The numbers between the first `{` and the next `}` of a C array definition.
fn read_c_array(path: &Path) -> Result<Vec<f64>, Error> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Lab2000hl(format!("{}: {e}", path.display())))?;
    let bad = |what: &str| Error::Lab2000hl(format!("{}: {what}", path.display()));
    let start = text
        .find('{')
        .ok_or_else(|| bad("no '{' opening the array"))?;
    let end = start
        + text[start..]
            .find('}')
            .ok_or_else(|| bad("no '}' closing the array"))?;
    text[start + 1..end]
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<f64>()
                .map_err(|_| bad(&format!("'{s}' is not a number")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cielab_of_known_colours() {
        // White is L = 100, a = b = 0 to the precision of MEPP2's matrix and white point
        // (it gives 99.9983, 0.0101, -0.0166); sRGB red is the textbook (53.24, 80.09, 67.20)
        // to 0.05 (MATLAB's white point moves it by 0.03).
        let white = srgb_to_lab([1.0, 1.0, 1.0]);
        assert!(
            (white[0] - 100.0).abs() < 0.01 && white[1].abs() < 0.02 && white[2].abs() < 0.02,
            "{white:?}"
        );
        let red = srgb_to_lab([1.0, 0.0, 0.0]);
        assert!(
            (red[0] - 53.24).abs() < 0.05
                && (red[1] - 80.09).abs() < 0.05
                && (red[2] - 67.20).abs() < 0.05,
            "{red:?}"
        );
        assert_eq!(srgb_to_lab([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn c_arrays_parse_and_bad_ones_are_named() {
        let dir = tempfile_dir();
        let good = dir.join("good.h");
        std::fs::write(
            &good,
            "#pragma once\nconst double X[] = {\n  -1.5, 2,\n 3.25\n};\n",
        )
        .unwrap();
        assert_eq!(read_c_array(&good).unwrap(), vec![-1.5, 2.0, 3.25]);
        let bad = dir.join("bad.h");
        std::fs::write(&bad, "const double X[] = { 1, x };").unwrap();
        let e = read_c_array(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.h") && e.contains("'x'"), "{e}");
    }

    fn tempfile_dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("tmqa-cmdm-colour-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
