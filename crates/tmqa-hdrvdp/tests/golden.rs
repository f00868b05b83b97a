//! tmqa-hdrvdp against outputs of the reference HDR-VDP 2.2.2 MATLAB code run under GNU
//! Octave (`tests/golden/values.json`; `tests/golden/README.md` has the command that made
//! them): Q, P_det and P_map to 1e-3 (1e-6 with feature `octave-imresize`), and the errors
//! for bad input.

use serde_json::Value;
use std::path::Path;
use tmqa_hdrvdp::{hdrvdp, Display, Error};

fn golden() -> Value {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/values.json"),
    )
    .expect("tests/golden/values.json");
    serde_json::from_str(&text).expect("golden JSON parses")
}

fn load(name: &str) -> image::RgbImage {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// The tolerance: 1e-3 as shipped (MATLAB's imresize, which the Octave run lacks); built with
/// Octave's imresize (feature `octave-imresize`) the crate must match the run to rounding.
const TOL: f64 = if cfg!(feature = "octave-imresize") {
    1e-6
} else {
    1e-3
};

/// |ours - reference| within TOL of the reference's magnitude (TOL * 1e-3 near zero).
fn close(ours: f64, reference: f64) -> bool {
    (ours - reference).abs() <= TOL * reference.abs().max(1e-3)
}

#[test]
fn agrees_with_the_reference_on_the_golden_pairs() {
    let g = golden();
    let pairs = g["pairs"].as_array().expect("pairs");
    assert!(pairs.len() >= 5);
    for p in pairs {
        let name = p["name"].as_str().unwrap();
        let test = load(p["test"].as_str().unwrap());
        let reference = load(p["reference"].as_str().unwrap());
        let display = Display::srgb(p["pixels_per_degree"].as_f64().unwrap());
        let out = hdrvdp(&test, &reference, &display).unwrap();
        assert_eq!(
            (out.width as u64, out.height as u64),
            (p["width"].as_u64().unwrap(), p["height"].as_u64().unwrap())
        );
        let (q, p_det) = (p["q"].as_f64().unwrap(), p["p_det"].as_f64().unwrap());
        assert!(close(out.q, q), "{name}: Q {} vs reference {q}", out.q);
        assert!(
            close(out.p_det, p_det),
            "{name}: P_det {} vs reference {p_det}",
            out.p_det
        );
        let mean = out.p_map.iter().map(|&v| v as f64).sum::<f64>() / out.p_map.len() as f64;
        let ref_mean = p["p_map_mean"].as_f64().unwrap();
        assert!(
            close(mean, ref_mean),
            "{name}: mean P_map {mean} vs {ref_mean}"
        );
        let step = 8;
        let w = out.width as usize;
        let grid: Vec<f64> = (0..out.height as usize)
            .step_by(step)
            .flat_map(|y| (0..w).step_by(step).map(move |x| (y, x)))
            .map(|(y, x)| out.p_map[y * w + x] as f64)
            .collect();
        let ref_grid: Vec<f64> = p["p_map_grid"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(grid.len(), ref_grid.len(), "{name}: grid size");
        let worst = grid
            .iter()
            .zip(&ref_grid)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= TOL, "{name}: P_map differs by {worst}");
    }
}

#[test]
fn identical_images_score_100_and_zero_detection() {
    let img = load("synthetic_ref.png");
    let out = hdrvdp(&img, &img, &Display::srgb(38.6)).unwrap();
    assert_eq!(out.q, 100.0);
    assert_eq!(out.p_det, 0.0);
    assert!(out.p_map.iter().all(|&v| v == 0.0));
}

#[test]
fn bad_input_is_an_error() {
    let a = image::RgbImage::new(40, 30);
    let b = image::RgbImage::new(30, 40);
    let display = Display::srgb(30.0);
    assert_eq!(
        hdrvdp(&a, &b, &display).unwrap_err(),
        Error::SizeMismatch {
            test_width: 40,
            test_height: 30,
            reference_width: 30,
            reference_height: 40
        }
    );
    let tiny = image::RgbImage::new(40, 16);
    let err = hdrvdp(&tiny, &tiny, &display).unwrap_err();
    assert_eq!(
        err,
        Error::TooSmall {
            width: 40,
            height: 16,
            min: 17
        }
    );
    assert!(err.to_string().contains("40x16"), "{err}");
    let dark = Display {
        peak_luminance: 1.0,
        ..display
    };
    assert!(matches!(
        hdrvdp(&a, &a, &dark),
        Err(Error::InvalidDisplay(_))
    ));
}

#[test]
fn study_screen_gives_the_stated_pixels_per_degree() {
    let s = tmqa_conditions::viewing::STUDY_SCREEN;
    let d = Display::from_screen(s.diagonal_inches, s.width_px, s.height_px, s.distance_m);
    assert!(
        (d.pixels_per_degree - s.pixels_per_degree).abs() < 1e-9,
        "{d:?}"
    );
    assert_eq!((d.peak_luminance, d.black_level), (100.0, 1.0));
    // hdrvdp_pix_per_deg(30, [1920 1080], 0.5) under Octave: 30-inch screen at half a metre.
    let d30 = Display::from_screen(30.0, 1920, 1080, 0.5);
    assert!(
        (d30.pixels_per_degree - 26.361220713655).abs() < 1e-9,
        "{d30:?}"
    );
}
