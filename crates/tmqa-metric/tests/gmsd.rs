//! GMSD against piq 0.8.0: golden values made by `bench/panel/piq_compare.py gmsd --golden`
//! (piq in float64) on the small pairs of tests/golden/ (those of iCID), and bad input.

use image::RgbImage;
use serde_json::Value;
use tmqa_metric::gmsd::gmsd;
use tmqa_metric::MetricError;

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden");
/// The target is 1e-3; see bench/panel/piq_results.md for what is measured.
const REL_TOL: f64 = 1e-6;

fn load(name: &str) -> RgbImage {
    let path = format!("{GOLDEN}/{name}");
    image::open(&path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .to_rgb8()
}

#[test]
fn gmsd_matches_piq_golden_values() {
    let path = format!("{GOLDEN}/gmsd.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let golden: Value = serde_json::from_str(&text).expect("golden JSON");
    let cases = golden["cases"].as_array().expect("cases");
    assert!(
        cases.iter().any(|c| c["crop"].is_array()),
        "{path}: expected an odd-sided crop among the cases"
    );
    for case in cases {
        let (mut r, mut d) = (
            load(case["reference"].as_str().unwrap()),
            load(case["distorted"].as_str().unwrap()),
        );
        if let Some(crop) = case["crop"].as_array() {
            let (w, h) = (
                crop[0].as_u64().unwrap() as u32,
                crop[1].as_u64().unwrap() as u32,
            );
            r = image::imageops::crop_imm(&r, 0, 0, w, h).to_image();
            d = image::imageops::crop_imm(&d, 0, 0, w, h).to_image();
        }
        let want = case["gmsd"].as_f64().unwrap();
        let got = gmsd(&r, &d).unwrap();
        let rel = (got - want).abs() / want.abs();
        assert!(
            rel < REL_TOL,
            "{}: ours {got} vs piq {want} (relative {rel:.2e})",
            case["reference"]
        );
    }
}

#[test]
fn identical_images_score_zero() {
    let r = load("icid_render_mild_ref.png");
    assert_eq!(gmsd(&r, &r).unwrap(), 0.0);
}

#[test]
fn images_of_different_sizes_are_a_clear_input_error() {
    let err = gmsd(&RgbImage::new(64, 48), &RgbImage::new(48, 64)).unwrap_err();
    assert!(matches!(err, MetricError::Input(_)));
    let msg = err.to_string();
    assert!(msg.contains("64x48") && msg.contains("48x64"), "{msg}");
}
