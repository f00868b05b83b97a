//! GMSD and VIFp against piq 0.8.0: golden values made by `bench/panel/piq_compare.py gmsd
//! --golden` and `... vif --golden` (piq in float64) on the small pairs of tests/golden/ (those
//! of iCID), and bad input.

use image::RgbImage;
use serde_json::Value;
use tmqa_metric::gmsd::gmsd;
use tmqa_metric::vif::vif_p;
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

/// Holds `metric` to piq's values in `tests/golden/<key>.json` (its `key` field per case; a
/// case may crop both images to an odd-sided corner, and at least one does).
fn matches_piq(key: &str, metric: fn(&RgbImage, &RgbImage) -> tmqa_metric::Result<f64>) {
    let path = format!("{GOLDEN}/{key}.json");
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
        let want = case[key].as_f64().unwrap();
        let got = metric(&r, &d).unwrap();
        let rel = (got - want).abs() / want.abs();
        assert!(
            rel < REL_TOL,
            "{key} {}: ours {got} vs piq {want} (relative {rel:.2e})",
            case["reference"]
        );
    }
}

/// Images of different sizes are a clear input error naming both sizes.
fn refuses_different_sizes(metric: fn(&RgbImage, &RgbImage) -> tmqa_metric::Result<f64>) {
    let err = metric(&RgbImage::new(64, 48), &RgbImage::new(48, 64)).unwrap_err();
    assert!(matches!(err, MetricError::Input(_)));
    let msg = err.to_string();
    assert!(msg.contains("64x48") && msg.contains("48x64"), "{msg}");
}

#[test]
fn gmsd_matches_piq_golden_values() {
    matches_piq("gmsd", gmsd);
}

#[test]
fn vif_matches_piq_golden_values() {
    matches_piq("vif", vif_p);
}

#[test]
fn gmsd_of_identical_images_is_zero() {
    let r = load("icid_render_mild_ref.png");
    assert_eq!(gmsd(&r, &r).unwrap(), 0.0);
}

#[test]
fn vif_of_identical_images_is_one_and_the_reference_comes_first() {
    let (r, d) = (
        load("icid_render_severe_ref.png"),
        load("icid_render_severe_dist.png"),
    );
    assert!((vif_p(&r, &r).unwrap() - 1.0).abs() < 1e-6);
    let (rd, dr) = (vif_p(&r, &d).unwrap(), vif_p(&d, &r).unwrap());
    assert!(rd < 1.0 && (rd - dr).abs() > 1e-3, "{rd} vs {dr}");
}

#[test]
fn bad_input_is_a_clear_error() {
    refuses_different_sizes(gmsd);
    refuses_different_sizes(vif_p);
    let small = RgbImage::new(40, 60);
    assert!(vif_p(&small, &small)
        .unwrap_err()
        .to_string()
        .contains("at least 41x41"));
}
