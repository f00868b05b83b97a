use serde::Serialize;

/// What a render shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Texture (or `Kd`) colour, Lambertian shaded: the paper's stimuli.
    Full,
    /// White albedo, shaded: geometry only (the paper's SI_geo input).
    Shading,
    /// Texture colour without shading (the paper's SI_col input).
    Albedo,
    /// Object coverage: 255 where at least half of a pixel's samples hit the object, else 0.
    Mask,
}

impl Mode {
    pub const ALL: [Mode; 4] = [Mode::Full, Mode::Shading, Mode::Albedo, Mode::Mask];

    pub fn name(self) -> &'static str {
        match self {
            Mode::Full => "full",
            Mode::Shading => "shading",
            Mode::Albedo => "albedo",
            Mode::Mask => "mask",
        }
    }

    pub(crate) fn shader_id(self) -> f32 {
        match self {
            Mode::Full => 0.0,
            Mode::Shading => 1.0,
            Mode::Albedo => 2.0,
            Mode::Mask => 3.0,
        }
    }
}

/// The fixed viewing conditions (paper sections 4.2 and 5.1, which give the
/// qualitative setup: Lambertian, one directional light from the top right, a light-grey
/// neutral room, no shadows, mipmapping). The numbers are ours and are recorded in every
/// render's JSON sidecar.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Conditions {
    /// Direction *towards* the light in camera space (x right, y up, z towards the viewer):
    /// top right and somewhat in front, so the visible side is lit. Fixed to the camera, so
    /// every view (and every turntable frame) is lit the same way.
    pub light_direction_view: [f32; 3],
    /// Radiance = albedo x (ambient + diffuse x max(0, n.l)), in linear RGB; they sum to 1 so
    /// a surface facing the light shows its albedo exactly.
    pub ambient: f32,
    pub diffuse: f32,
    /// Background, 8-bit sRGB.
    pub background_srgb: [u8; 3],
    /// Vertical field of view of the perspective camera, degrees.
    pub fov_y_degrees: f32,
    /// The bounding sphere of the reference, scaled to radius 1, is framed so that it fills
    /// this fraction of the image height.
    pub sphere_fill: f32,
    /// Multisample anti-aliasing samples per pixel, the default (`Renderer::with_samples`
    /// takes 1 for speed). pyrender uses 4 on EGL; on OSMesa it renders 1.
    pub msaa_samples: u32,
    /// Mask threshold on the resolved coverage (alpha, 0..255, linear): 96 lies between 1/4
    /// (64) and 2/4 (128) of the samples, so a pixel is object when at least half its
    /// samples are.
    pub mask_threshold: u8,
    /// Texture filtering: trilinear through a full mip chain built in linear light.
    pub texture_filter: &'static str,
    /// Texture addressing: repeat (UVs outside [0, 1] occur in real assets).
    pub texture_wrap: &'static str,
    /// Normals used for shading: smooth, area-weighted, computed from the geometry, so that
    /// reference and stimulus (which has no normals) are shaded by one rule. Back-facing
    /// normals are flipped towards the viewer (two-sided lighting, for open scans).
    pub normals: &'static str,
}

pub const CONDITIONS: Conditions = Conditions {
    light_direction_view: [0.5773503, 0.5773503, 0.5773503],
    ambient: 0.3,
    diffuse: 0.7,
    background_srgb: [204, 204, 204],
    fov_y_degrees: 30.0,
    sphere_fill: 1.0,
    msaa_samples: 4,
    mask_threshold: 96,
    texture_filter: "trilinear, full mip chain (box filter in linear light)",
    texture_wrap: "repeat",
    normals: "smooth area-weighted from geometry, two-sided",
};

/// sRGB transfer function, 8-bit code to linear [0, 1].
pub(crate) fn srgb_to_linear(v: u8) -> f32 {
    tmqa_mesh::srgb_to_linear(v as f32 / 255.0)
}

/// Linear [0, 1] to the nearest 8-bit sRGB code.
pub(crate) fn linear_to_srgb(l: f32) -> u8 {
    (tmqa_mesh::linear_to_srgb(l) * 255.0 + 0.5) as u8
}
