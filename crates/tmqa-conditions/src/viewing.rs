//! How a mesh is shown (paper sections 4.2 and 5.1, which give the qualitative setup:
//! Lambertian, one directional light from the top right, a light-grey neutral room, no
//! shadows, mipmapping): the numbers are ours and every render's JSON sidecar records them.

use serde::Serialize;

/// The fixed viewing conditions of every render.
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
    /// The mask render's threshold on the resolved sample coverage (alpha, 0..255, linear):
    /// 96 lies between 1/4 (64) and 2/4 (128) of the samples, so a pixel is object when at
    /// least half its samples are. Not the patch rule's mask threshold
    /// ([`crate::contract::MASK_THRESHOLD`]), which reads the mask render this makes.
    pub coverage_alpha_threshold: u8,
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
    coverage_alpha_threshold: 96,
    texture_filter: "trilinear, full mip chain (box filter in linear light)",
    texture_wrap: "repeat",
    normals: "smooth area-weighted from geometry, two-sided",
};

/// The main view, the one every score uses by default: yaw and pitch in degrees; yaw 0,
/// pitch 0 looks along -z, the OBJ front view.
pub const MAIN_VIEW_YAW_DEGREES: f32 = 0.0;
pub const MAIN_VIEW_PITCH_DEGREES: f32 = 0.0;
/// The paper's view-independent score (section 5.4) averages this many views placed
/// regularly around the vertical axis.
pub const VIEW_INDEPENDENT_VIEWS: u32 = 4;
/// `--view auto` (ours): of this many yaws at each of [`AUTO_VIEW_PITCHES_DEGREES`], the view
/// where the reference covers the most pixels; the pitches are level and from above, for
/// the flat objects (boards, plates) that a level camera sees edge-on.
pub const AUTO_VIEW_YAWS: u32 = 8;
pub const AUTO_VIEW_PITCHES_DEGREES: [f32; 2] = [0.0, 30.0];

/// The subjective study's turntable videos (paper section 4.2): the render size
/// ([`crate::contract::RENDER_WIDTH`] x [`crate::contract::RENDER_HEIGHT`]), one turn in
/// 8 s at 30 fps, H.264 at 5 Mbps.
pub const VIDEO_FPS: u32 = 30;
pub const VIDEO_SECONDS: f64 = 8.0;
pub const VIDEO_BITRATE_KBPS: u32 = 5000;

/// The largest side of a render or video frame, in pixels: the one limit that `tmqa render`,
/// `tmqa videos` (a playlist file's video size) and the renderer itself enforce. Not a fact
/// of the paper (its renders are 1920 x 1080) but a bound on memory: at 8192 x 8192 the 4x
/// MSAA colour and depth targets alone take 2 GiB.
pub const MAX_RENDER_SIDE: u32 = 8192;

/// The screen and viewing distance assumed for the crowdsourced study (ours: paper section
/// 4.2 only asks for at least 1920 x 1080, the size that shows the two 650 x 550 videos side
/// by side): a common 24-inch full-HD monitor seen from 0.6 m, a usual desktop distance.
/// `pixels_per_degree` follows from them by `hdrvdp_pix_per_deg.m` (the screen height's
/// pixels over the angle it subtends); it sets HDR-VDP-2's angular resolution
/// (`docs/metrics.md`, section HDR-VDP-2).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Screen {
    pub width_px: u32,
    pub height_px: u32,
    pub diagonal_inches: f64,
    pub distance_m: f64,
    pub pixels_per_degree: f64,
}

pub const STUDY_SCREEN: Screen = Screen {
    width_px: 1920,
    height_px: 1080,
    diagonal_inches: 24.0,
    distance_m: 0.6,
    pixels_per_degree: 38.61238790594677,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{conditions, numbers};

    #[test]
    fn constants_equal_the_conditions_file() {
        let c = conditions();
        let v = &c["viewing"];
        let single = |value: &serde_json::Value| value.as_f64().map(|x| x as f32);
        let singles = |value: &serde_json::Value| {
            numbers(value)
                .into_iter()
                .map(|x| x as f32)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            singles(&v["light_direction_view"]),
            CONDITIONS.light_direction_view
        );
        assert_eq!(single(&v["ambient"]), Some(CONDITIONS.ambient));
        assert_eq!(single(&v["diffuse"]), Some(CONDITIONS.diffuse));
        assert_eq!(
            numbers(&v["background_srgb"]),
            CONDITIONS.background_srgb.map(f64::from)
        );
        assert_eq!(single(&v["fov_y_degrees"]), Some(CONDITIONS.fov_y_degrees));
        assert_eq!(single(&v["sphere_fill"]), Some(CONDITIONS.sphere_fill));
        assert_eq!(
            v["msaa_samples"].as_u64(),
            Some(CONDITIONS.msaa_samples as u64)
        );
        assert_eq!(
            v["coverage_alpha_threshold"].as_u64(),
            Some(CONDITIONS.coverage_alpha_threshold as u64)
        );
        assert_eq!(
            single(&v["main_view"]["yaw_degrees"]),
            Some(MAIN_VIEW_YAW_DEGREES)
        );
        assert_eq!(
            single(&v["main_view"]["pitch_degrees"]),
            Some(MAIN_VIEW_PITCH_DEGREES)
        );
        assert_eq!(
            v["view_independent_views"].as_u64(),
            Some(VIEW_INDEPENDENT_VIEWS as u64)
        );
        assert_eq!(v["auto_view"]["yaws"].as_u64(), Some(AUTO_VIEW_YAWS as u64));
        assert_eq!(
            singles(&v["auto_view"]["pitches_degrees"]),
            AUTO_VIEW_PITCHES_DEGREES
        );
        assert_eq!(v["video"]["fps"].as_u64(), Some(VIDEO_FPS as u64));
        assert_eq!(v["video"]["seconds"].as_f64(), Some(VIDEO_SECONDS));
        assert_eq!(
            v["video"]["bitrate_kbps"].as_u64(),
            Some(VIDEO_BITRATE_KBPS as u64)
        );
        let screen = &v["study_screen"];
        assert_eq!(
            screen["width_px"].as_u64(),
            Some(STUDY_SCREEN.width_px as u64)
        );
        assert_eq!(
            screen["height_px"].as_u64(),
            Some(STUDY_SCREEN.height_px as u64)
        );
        assert_eq!(
            screen["diagonal_inches"].as_f64(),
            Some(STUDY_SCREEN.diagonal_inches)
        );
        assert_eq!(screen["distance_m"].as_f64(), Some(STUDY_SCREEN.distance_m));
        assert_eq!(
            screen["pixels_per_degree"].as_f64(),
            Some(STUDY_SCREEN.pixels_per_degree)
        );
    }

    #[test]
    fn study_screen_shows_both_videos_and_its_angle_gives_its_ppd() {
        let (w, h) = (
            crate::contract::RENDER_WIDTH,
            crate::contract::RENDER_HEIGHT,
        );
        assert!(STUDY_SCREEN.width_px >= 2 * w && STUDY_SCREEN.height_px >= h);
        // 24" 16:9: 298.86 mm high; at 0.6 m that subtends 27.97 degrees.
        let aspect = STUDY_SCREEN.width_px as f64 / STUDY_SCREEN.height_px as f64;
        let height_mm = STUDY_SCREEN.diagonal_inches * 25.4 / (1.0 + aspect * aspect).sqrt();
        let degrees = 2.0
            * (height_mm / 2.0 / (STUDY_SCREEN.distance_m * 1000.0))
                .atan()
                .to_degrees();
        assert!((height_mm - 298.863).abs() < 1e-3);
        let ppd = STUDY_SCREEN.height_px as f64 / degrees;
        assert!((ppd - STUDY_SCREEN.pixels_per_degree).abs() < 1e-9, "{ppd}");
    }

    #[test]
    fn ambient_and_diffuse_sum_to_one() {
        assert_eq!(CONDITIONS.ambient + CONDITIONS.diffuse, 1.0);
    }
}
