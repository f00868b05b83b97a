//! Uniform quantization of positions (`qp`), texture coordinates (`qt`) and vertex colours
//! (fixed [`COLOUR_QUANTIZATION_BITS`], with the positions) with Draco's
//! semantics (paper section 3.3), reproduced in Rust so that a stimulus's dequantized values are
//! bit for bit what Google's decoder returns.
//!
//! Draco (1.5.5, `attributes/attribute_quantization_transform.cc` and
//! `core/quantization_utils.{h,cc}`) quantizes each attribute over its own bounding box with
//! a single range for all components, the largest extent, and does all of it in `f32`:
//!
//! - encoder: `inverse_delta = max_q as f32 / range`, then per component
//!   `q = floor((v - min) * inverse_delta + 0.5)`, with `max_q = 2^bits - 1`;
//! - decoder: `delta = range / max_q as f32`, then `v' = q as f32 * delta + min`
//!   (a multiplication rounded to `f32`, then an addition: no fused multiply-add).
//!
//! A constant attribute gets `range = 1` so that every value maps to 0. The box covers only
//! the values that faces use, as Draco's encoder only ever sees those.

use glam::{Vec2, Vec3};
use tmqa_mesh::Mesh;

use crate::{DistortError, QuantizationBits};

/// Bits of Draco's COLOR attribute, quantized whenever the positions are (a colour belongs to
/// its vertex; the paper's grid has no colour parameter, section 3.3). The colours are linear
/// light, where 8 bits band visibly in the shadows: one step of 1/255 near black is 12.9
/// steps of the 8-bit sRGB image the viewer sees (the sRGB curve's slope there is 12.92).
/// At 10 bits it is 3.2 steps near black and under one step above 1% linear light (sRGB
/// code 25), which is where scans' colours lie; 12 bits would cost more colour data for
/// steps nobody sees.
pub const COLOUR_QUANTIZATION_BITS: u32 = 10;

/// The quantization grid of one attribute with `N` components: what Draco stores in the
/// bitstream (`min_values`, `range`, `quantization_bits`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid<const N: usize> {
    pub bits: QuantizationBits,
    pub min: [f32; N],
    pub range: f32,
}

impl<const N: usize> Grid<N> {
    /// The grid Draco's encoder computes for these values (`ComputeParameters`); `None` when
    /// there are no values.
    pub fn fit(values: impl IntoIterator<Item = [f32; N]>, bits: QuantizationBits) -> Option<Self> {
        let mut values = values.into_iter();
        let first = values.next()?;
        let (mut min, mut max) = (first, first);
        for v in values {
            for c in 0..N {
                min[c] = min[c].min(v[c]);
                max[c] = max[c].max(v[c]);
            }
        }
        let extent = (0..N).map(|c| max[c] - min[c]).fold(0.0f32, f32::max);
        Some(Grid {
            bits,
            min,
            range: if extent == 0.0 { 1.0 } else { extent },
        })
    }

    pub fn max_quantized_value(&self) -> u32 {
        (1u32 << self.bits.get()) - 1
    }

    /// The integer grid coordinates of `v` (Draco's `Quantizer::QuantizeFloat`).
    pub fn quantize(&self, v: [f32; N]) -> [i32; N] {
        let inverse_delta = self.max_quantized_value() as f32 / self.range;
        std::array::from_fn(|c| ((v[c] - self.min[c]) * inverse_delta + 0.5).floor() as i32)
    }

    /// The value Draco's decoder returns for grid coordinates `q` (`Dequantizer` followed by
    /// `InverseTransformAttribute`).
    pub fn dequantize(&self, q: [i32; N]) -> [f32; N] {
        let delta = self.range / self.max_quantized_value() as f32;
        std::array::from_fn(|c| q[c] as f32 * delta + self.min[c])
    }

    /// Quantize then dequantize: where Draco moves `v`.
    pub fn snap(&self, v: [f32; N]) -> [f32; N] {
        self.dequantize(self.quantize(v))
    }

    /// The largest per-component error of [`Grid::snap`] in exact arithmetic: half a step,
    /// `0.5 * range / (2^bits - 1)`.
    pub fn max_error(&self) -> f64 {
        0.5 * self.range as f64 / self.max_quantized_value() as f64
    }
}

/// Quantization grids for the positions and texture coordinates that `mesh`'s faces use.
pub fn position_grid(mesh: &Mesh, bits: QuantizationBits) -> Result<Grid<3>, DistortError> {
    let used = used_indices(
        mesh.positions.len(),
        mesh.triangles.iter().flat_map(|t| t.position),
    );
    Grid::fit(used.map(|i| mesh.positions[i].to_array()), bits).ok_or(DistortError::EmptyMesh)
}

pub fn uv_grid(mesh: &Mesh, bits: QuantizationBits) -> Result<Grid<2>, DistortError> {
    let used = used_indices(mesh.uvs.len(), mesh.triangles.iter().flat_map(|t| t.uv));
    Grid::fit(used.map(|i| mesh.uvs[i].to_array()), bits).ok_or(DistortError::EmptyMesh)
}

/// The grid of the colours of the positions that faces use ([`COLOUR_QUANTIZATION_BITS`]);
/// `None` for a mesh without colours.
pub fn colour_grid(mesh: &Mesh) -> Option<Grid<3>> {
    if mesh.colors.is_empty() {
        return None;
    }
    let used = used_indices(
        mesh.positions.len(),
        mesh.triangles.iter().flat_map(|t| t.position),
    );
    let bits = QuantizationBits::new(COLOUR_QUANTIZATION_BITS).expect("a valid bit count");
    Grid::fit(used.map(|i| mesh.colors[i].to_array()), bits)
}

/// `mesh` with positions quantized to `qp` bits and texture coordinates to `qt` bits (either
/// may be left out), and, with the positions, vertex colours to [`COLOUR_QUANTIZATION_BITS`]. Connectivity, normals and materials are untouched; every value is
/// replaced by its Draco-decoded counterpart, including values no face uses (snapped to
/// the grid of the used ones).
pub fn quantize_mesh(
    mesh: &Mesh,
    qp: Option<QuantizationBits>,
    qt: Option<QuantizationBits>,
) -> Result<Mesh, DistortError> {
    let mut out = mesh.clone();
    if let Some(bits) = qp {
        let grid = position_grid(mesh, bits)?;
        for p in &mut out.positions {
            *p = Vec3::from_array(grid.snap(p.to_array()));
        }
        if let Some(grid) = colour_grid(mesh) {
            for c in &mut out.colors {
                *c = Vec3::from_array(grid.snap(c.to_array()));
            }
        }
    }
    if let Some(bits) = qt {
        let grid = uv_grid(mesh, bits)?;
        for t in &mut out.uvs {
            *t = Vec2::from_array(grid.snap(t.to_array()));
        }
    }
    Ok(out)
}

/// The distinct indices below `len` that occur in `indices`, in increasing order.
fn used_indices(len: usize, indices: impl Iterator<Item = u32>) -> impl Iterator<Item = usize> {
    let mut used = vec![false; len];
    for i in indices {
        used[i as usize] = true;
    }
    used.into_iter()
        .enumerate()
        .filter_map(|(i, u)| u.then_some(i))
}
