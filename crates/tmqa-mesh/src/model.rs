use std::path::PathBuf;
use std::sync::Arc;

use glam::{Vec2, Vec3};

/// One triangle: an index into each attribute stream for each of its three corners, plus
/// its material. Corners that share a position but lie on different UV charts have the same
/// `position` index and different `uv` indices: that is how seams are represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Triangle {
    pub position: [u32; 3],
    pub uv: [u32; 3],
    pub normal: [u32; 3],
    pub material: u32,
}

/// A decoded diffuse texture (8-bit sRGB, RGBA) and the file it came from.
#[derive(Clone, Debug)]
pub struct Texture {
    pub path: PathBuf,
    pub image: Arc<image::RgbaImage>,
}

/// A Lambertian material: the diffuse colour `Kd` (linear RGB) and, when present, the
/// diffuse texture `map_Kd`, which replaces `Kd` as the albedo.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub diffuse: [f32; 3],
    pub texture: Option<Texture>,
}

impl Material {
    pub fn flat(name: impl Into<String>, diffuse: [f32; 3]) -> Self {
        Material {
            name: name.into(),
            diffuse,
            texture: None,
        }
    }
}

/// A textured triangle mesh with OBJ-style separate index streams.
///
/// Invariants (checked by [`Mesh::validate`], upheld by the loaders): every index is in
/// range, every coordinate is finite, `uvs` and `normals` are never empty (a mesh without
/// texture coordinates holds one `(0, 0)` UV that all corners use), `colors` is empty or
/// holds one colour per position, each component in [0, 1].
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex colours, one per position, or empty for a mesh without them: linear RGB,
    /// as glTF's `COLOR_0` defines them, multiplying the material's albedo (texture times
    /// diffuse factor). A colour is a vertex attribute here, like the position it belongs to:
    /// where colours change abruptly the readers keep separate positions. Alpha is not kept:
    /// the renders are opaque (paper section 4.2's viewing conditions have no transparency).
    pub colors: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub normals: Vec<Vec3>,
    pub triangles: Vec<Triangle>,
    pub materials: Vec<Material>,
    /// The files the mesh was read from (the mesh file, its material libraries or buffers,
    /// its textures), so that a command can refuse to write over one of its inputs; empty
    /// for a mesh made in memory.
    pub source_files: Vec<std::path::PathBuf>,
}

/// Axis-aligned bounds and the bounding sphere about the box centre, used to normalise
/// every model to the same size on screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
    pub center: Vec3,
    pub radius: f32,
}

impl Mesh {
    /// Bounds of the positions that triangles actually use (unreferenced vertices are ignored,
    /// so that a simplified stimulus that kept stale vertices normalises like its source).
    pub fn bounds(&self) -> Bounds {
        let mut used = vec![false; self.positions.len()];
        for t in &self.triangles {
            for &i in &t.position {
                used[i as usize] = true;
            }
        }
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for (p, _) in self.positions.iter().zip(&used).filter(|(_, u)| **u) {
            min = min.min(*p);
            max = max.max(*p);
        }
        if min.x > max.x {
            min = Vec3::ZERO;
            max = Vec3::ZERO;
        }
        let center = (min + max) * 0.5;
        let radius = self
            .positions
            .iter()
            .zip(&used)
            .filter(|(_, u)| **u)
            .map(|(p, _)| p.distance(center))
            .fold(0.0f32, f32::max);
        Bounds {
            min,
            max,
            center,
            radius,
        }
    }

    /// The power of two that brings the coordinates into a comfortable range for 32-bit
    /// arithmetic: 0 for any model between 2^-64 and 2^64 in size (every real one), else the
    /// binary exponent of its largest coordinate. A model at 3e38 overflows f32 as soon as two
    /// coordinates are added; one at 1e-44 underflows when squared. Renderers scale such a
    /// model by 2^-exponent (exact: only the exponent bits change) before doing arithmetic.
    pub fn position_exponent(&self) -> i32 {
        let largest = self
            .positions
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0f32, f32::max);
        let comfortable = 2f32.powi(-64)..=2f32.powi(64);
        if largest == 0.0 || comfortable.contains(&largest) {
            0
        } else {
            // frexp: largest = m * 2^e with m in [0.5, 1).
            (f64::from(largest)).log2().floor() as i32 + 1
        }
    }

    /// A copy with every position multiplied by 2^`exponent` (computed in f64, so that
    /// factors beyond f32's range work and the result is exact where it is representable).
    pub fn with_positions_scaled(&self, exponent: i32) -> Mesh {
        let factor = 2f64.powi(exponent);
        let scale = |c: f32| (f64::from(c) * factor) as f32;
        let mut scaled = self.clone();
        for p in &mut scaled.positions {
            *p = Vec3::new(scale(p.x), scale(p.y), scale(p.z));
        }
        scaled
    }

    /// Smooth, area-weighted vertex normals, one per position.
    ///
    /// Distorted stimuli carry no normals, so the renderer shades reference and stimulus with
    /// normals from this same rule; that keeps an undistorted stimulus pixel-identical to its
    /// reference.
    pub fn smooth_normals(&self) -> Vec<Vec3> {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.position.map(|i| self.positions[i as usize]);
            // The cross product's length is twice the area: area weighting comes for free.
            let n = (b - a).cross(c - a);
            for &i in &t.position {
                acc[i as usize] += n;
            }
        }
        acc.into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
            .collect()
    }

    /// Replaces the normals by [`Mesh::smooth_normals`].
    pub fn compute_smooth_normals(&mut self) {
        self.normals = self.smooth_normals();
        if self.normals.is_empty() {
            self.normals.push(Vec3::Z);
        }
        for t in &mut self.triangles {
            t.normal = t.position;
        }
    }

    /// Checks the invariants; `Err` holds a sentence saying what is wrong.
    /// Fails when every triangle has zero area (all its vertices on one point or one line):
    /// such a mesh shows nothing and cannot be normalised, simplified or quantized.
    pub fn check_has_area(&self) -> Result<(), String> {
        let has_area = self.triangles.iter().any(|t| {
            let [a, b, c] = t.position.map(|i| self.positions[i as usize].as_dvec3());
            (b - a).cross(c - a).length_squared() > 0.0
        });
        if has_area {
            Ok(())
        } else {
            Err(format!(
                "all {} triangles have zero area",
                self.triangles.len()
            ))
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.triangles.is_empty() {
            return Err("no triangles".into());
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(format!(
                "vertex {} has a non-finite coordinate {:?}",
                i + 1,
                self.positions[i]
            ));
        }
        if let Some(i) = self.uvs.iter().position(|p| !p.is_finite()) {
            return Err(format!(
                "texture coordinate {} is not finite {:?}",
                i + 1,
                self.uvs[i]
            ));
        }
        if !self.colors.is_empty() && self.colors.len() != self.positions.len() {
            return Err(format!(
                "{} vertex colours for {} vertices: every vertex needs one, or none may have one",
                self.colors.len(),
                self.positions.len()
            ));
        }
        if let Some(i) = self
            .colors
            .iter()
            .position(|c| !(c.cmpge(Vec3::ZERO).all() && c.cmple(Vec3::ONE).all()))
        {
            return Err(format!(
                "vertex {} has the colour {:?}; colour components must be numbers from 0 to 1",
                i + 1,
                self.colors[i].to_array()
            ));
        }
        for (k, t) in self.triangles.iter().enumerate() {
            let bad = t
                .position
                .iter()
                .any(|&i| i as usize >= self.positions.len())
                || t.uv.iter().any(|&i| i as usize >= self.uvs.len())
                || t.normal.iter().any(|&i| i as usize >= self.normals.len())
                || t.material as usize >= self.materials.len();
            if bad {
                return Err(format!("triangle {} has an index out of range", k + 1));
            }
        }
        Ok(())
    }

    /// Number of distinct positions referenced by triangles.
    pub fn used_vertex_count(&self) -> usize {
        let mut used = vec![false; self.positions.len()];
        for t in &self.triangles {
            for &i in &t.position {
                used[i as usize] = true;
            }
        }
        used.into_iter().filter(|u| *u).count()
    }
}
