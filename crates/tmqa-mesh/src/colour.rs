//! The sRGB transfer function (IEC 61966-2-1) on values in [0, 1]: how 8-bit textures, and
//! OBJ's `v x y z r g b` colours (see [`crate::load_obj`]), are turned into the linear light
//! that shading and interpolation work in, and back.

/// sRGB-encoded [0, 1] to linear [0, 1].
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear [0, 1] to sRGB-encoded [0, 1] (clamped to [0, 1] first).
pub fn linear_to_srgb(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    if l <= 0.0031308 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_function_has_its_known_values_and_round_trips() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        // sRGB 0.5 is about 21.4% linear light; 0.04045 / 12.92 at the knee.
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
        assert!((srgb_to_linear(0.04045) - 0.003_130_8).abs() < 1e-6);
        for k in 0..=100 {
            let c = k as f32 / 100.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5, "{c}");
        }
    }
}
