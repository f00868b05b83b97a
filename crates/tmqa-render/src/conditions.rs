use serde::Serialize;

/// What a render shows. The one list of render modes: the CLI's `--mode` values are their
/// [`Mode::name`]s and the shader's mode constants are made from [`Mode::ALL`].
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

    /// The mode of `name` (as [`Mode::name`] gives it).
    pub fn from_name(name: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|mode| mode.name() == name)
    }

    /// The mode's number in the shader (its index in [`Mode::ALL`]), sent as a float.
    pub(crate) fn shader_id(self) -> f32 {
        Mode::ALL.iter().position(|&mode| mode == self).unwrap() as f32
    }

    /// WGSL constants `MODE_<NAME>: u32` of every mode, put before the shader's source.
    pub(crate) fn wgsl_constants() -> String {
        Mode::ALL
            .iter()
            .map(|mode| {
                format!(
                    "const MODE_{}: u32 = {}u;\n",
                    mode.name().to_uppercase(),
                    mode.shader_id()
                )
            })
            .collect()
    }
}

/// The fixed viewing conditions (paper sections 4.2 and 5.1), owned by `tmqa-conditions`.
pub use tmqa_conditions::viewing::{Conditions, CONDITIONS};

/// sRGB transfer function, 8-bit code to linear [0, 1].
pub(crate) fn srgb_to_linear(v: u8) -> f32 {
    tmqa_mesh::srgb_to_linear(v as f32 / 255.0)
}

/// Linear [0, 1] to the nearest 8-bit sRGB code.
pub(crate) fn linear_to_srgb(l: f32) -> u8 {
    (tmqa_mesh::linear_to_srgb(l) * 255.0 + 0.5) as u8
}
