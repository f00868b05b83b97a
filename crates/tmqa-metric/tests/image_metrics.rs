//! Baselines and SI against the values of scikit-image, a NumPy transcription of
//! pytorch-msssim and VQEG siti-tools, committed by `tests/vectors/make_vectors.py`.

mod common;

use std::path::PathBuf;

use tmqa_metric::baselines;
use tmqa_metric::spatial::{luma, spatial_information};

fn vectors_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/vectors")
}

fn load(name: &str) -> image::RgbImage {
    image::open(vectors_dir().join(name)).unwrap().to_rgb8()
}

#[test]
fn psnr_ssim_ms_ssim_match_reference_tools() {
    let vectors = common::load_json(&vectors_dir().join("image_metrics.json"));
    for pair in vectors["pairs"].as_array().unwrap() {
        let name = pair["name"].as_str().unwrap();
        let (a, b) = (
            load(&format!("{name}_ref.png")),
            load(&format!("{name}_dist.png")),
        );
        let got = baselines::baselines(&a, &b);
        let want = |key: &str| pair[key].as_f64().unwrap();
        let ms_ssim = got
            .ms_ssim
            .expect("vector images are large enough for five scales");
        println!(
            "{name}: psnr {:.3e} ssim {:.3e} ms-ssim {:.3e} (abs diffs)",
            (got.psnr - want("psnr")).abs(),
            (got.ssim - want("ssim")).abs(),
            (ms_ssim - want("ms_ssim")).abs()
        );
        assert!(
            (got.psnr - want("psnr")).abs() < 1e-4,
            "{name} psnr {} vs {}",
            got.psnr,
            want("psnr")
        );
        assert!(
            (got.ssim - want("ssim")).abs() < 1e-4,
            "{name} ssim {} vs {}",
            got.ssim,
            want("ssim")
        );
        assert!(
            (ms_ssim - want("ms_ssim")).abs() < 1e-4,
            "{name} ms-ssim {ms_ssim} vs {}",
            want("ms_ssim")
        );
    }
}

#[test]
fn identical_images_are_perfect() {
    let a = load("blur_ref.png");
    let got = baselines::baselines(&a, &a);
    assert!(got.psnr.is_infinite());
    assert!((got.ssim - 1.0).abs() < 1e-12);
    assert!((got.ms_ssim.unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn ms_ssim_needs_five_scales() {
    let small = image::RgbImage::new(160, 300);
    assert_eq!(baselines::ms_ssim(&small, &small), None);
}

#[test]
fn si_matches_siti_tools_legacy() {
    let vectors = common::load_json(&vectors_dir().join("image_metrics.json"));
    for pair in vectors["pairs"].as_array().unwrap() {
        let name = pair["name"].as_str().unwrap();
        for (file, key) in [("ref", "si_ref"), ("dist", "si_dist")] {
            let got = spatial_information(&luma(&load(&format!("{name}_{file}.png"))));
            let want = pair[key].as_f64().unwrap();
            let relative = (got - want).abs() / want;
            println!(
                "{name}_{file}: SI {got:.6} vs siti-tools {want:.6}, relative diff {relative:.1e}"
            );
            assert!(relative <= 1e-6);
        }
    }
}
