//! iCID against the authors' iCID.m: golden values made by `bench/panel/icid_golden.sh`
//! (iCID_Metric 1.00 under GNU Octave with MATLAB's semantics) on the small pairs committed in
//! tests/golden/, and the measure's bad-input errors.

use image::RgbImage;
use serde_json::Value;
use tmqa_metric::icid::{icid, icid_with, IcidAppearance, IcidIntent, IcidParams};
use tmqa_metric::MetricError;

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden");
/// The target is 1e-3; the golden cases agree to 3e-9 and the 50 render pairs of
/// bench/panel/icid_compare.sh to 5e-8, so a regression far smaller than the target fails.
const REL_TOL: f64 = 1e-6;

fn load(name: &str) -> RgbImage {
    let path = format!("{GOLDEN}/{name}");
    image::open(&path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .to_rgb8()
}

fn params(options: &serde_json::Map<String, Value>) -> IcidParams {
    let mut p = IcidParams::default();
    for (key, value) in options {
        let value = value.as_str().expect("option values are strings");
        match (key.as_str(), value) {
            ("Intent", "hue-preserving") => p.intent = IcidIntent::HuePreserving,
            ("Intent", "chromatic") => p.intent = IcidIntent::Chromatic,
            ("IAM", "NONE") => p.iam = IcidAppearance::None,
            ("Omit_Maps67", v) => p.omit_maps67 = v == "true",
            ("Downsampling", v) => p.downsampling = v == "true",
            other => panic!("golden option {other:?} not handled"),
        }
    }
    p
}

#[test]
fn icid_matches_the_reference_golden_values() {
    let path = format!("{GOLDEN}/icid.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let golden: Value = serde_json::from_str(&text).expect("golden JSON");
    let cases = golden["cases"].as_array().expect("cases");
    assert!(cases.len() >= 6, "{path}: expected the six golden cases");
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let (r, d) = (
            load(case["reference"].as_str().unwrap()),
            load(case["distorted"].as_str().unwrap()),
        );
        let want = case["icid"].as_f64().unwrap();
        let got = icid_with(&r, &d, &params(case["options"].as_object().unwrap())).unwrap();
        let rel = (got - want).abs() / want.abs();
        assert!(
            rel < REL_TOL,
            "{name}: ours {got} vs iCID.m {want} (relative {rel:.2e})"
        );
    }
}

#[test]
fn default_options_are_the_reference_defaults_and_serialise_with_its_names() {
    let p = IcidParams::default();
    let json = serde_json::to_value(p).unwrap();
    assert_eq!(
        json,
        serde_json::json!({"intent": "perceptual", "iam": "iCAM_YCC", "omit_maps67": false, "downsampling": true})
    );
    let (r, d) = (
        load("icid_synthetic_ref.png"),
        load("icid_synthetic_dist.png"),
    );
    assert_eq!(icid(&r, &d).unwrap(), icid_with(&r, &d, &p).unwrap());
}

#[test]
fn identical_images_score_zero_and_the_measure_is_symmetric() {
    let (r, d) = (
        load("icid_render_severe_ref.png"),
        load("icid_render_severe_dist.png"),
    );
    assert!(icid(&r, &r).unwrap().abs() < 1e-12);
    let (ab, ba) = (icid(&r, &d).unwrap(), icid(&d, &r).unwrap());
    assert!(ab > 0.01, "a severe distortion scores {ab}");
    assert!((ab - ba).abs() < 1e-9 * ab, "{ab} vs {ba}");
}

#[test]
fn images_of_different_sizes_are_a_clear_input_error() {
    let a = RgbImage::new(64, 48);
    let b = RgbImage::new(48, 64);
    let err = icid(&a, &b).unwrap_err();
    assert!(matches!(err, MetricError::Input(_)) && err.is_bad_input());
    let msg = err.to_string();
    assert!(msg.contains("64x48") && msg.contains("48x64"), "{msg}");
}

#[test]
fn images_smaller_than_the_window_are_an_input_error() {
    let a = RgbImage::new(10, 40);
    let err = icid(&a, &a).unwrap_err();
    assert!(err.to_string().contains("at least 11x11"), "{err}");
}
