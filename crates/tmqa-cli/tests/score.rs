//! `tmqa score`, `tmqa characterize` and `tmqa demo` as a user runs them.

use std::path::PathBuf;
use std::process::Command;

fn tmqa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tmqa"))
}

fn vectors(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tmqa-metric/tests/vectors").join(name)
}

#[test]
fn score_images_json_names_the_model_and_is_zero_for_identical() {
    let out = tmqa()
        .args(["score", "--images", "--json", "--metrics", "--backend", "tract", "--model", "lpips-alex"])
        .arg(vectors("blur_ref.png"))
        .arg(vectors("blur_dist.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["model"]["name"], "lpips-alex-v0.1");
    assert_eq!(json["backend"], "tract");
    let score = json["score"].as_f64().unwrap();
    assert!(score > 0.05 && score <= 1.0, "{score}");
    // 220 x 190: floor((220 - 64) / 32) + 1 = 5 by floor((190 - 64) / 32) + 1 = 4 patch
    // positions (the last of each axis flush with the border), all kept without a mask.
    assert_eq!(json["patch_count"], 20);
    assert!(json["baselines"][0]["ssim"].as_f64().unwrap() < 1.0);

    let same = tmqa().args(["score", "--images", "--json", "--backend", "tract"]).arg(vectors("blur_ref.png")).arg(vectors("blur_ref.png")).output().unwrap();
    let json: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert_eq!(json["score"].as_f64(), Some(0.0));
}

#[test]
fn bad_model_directory_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("features.onnx"), b"junk").unwrap();
    std::fs::write(dir.path().join("head.onnx"), b"junk").unwrap();
    let out = tmqa().args(["score", "--images"]).arg(vectors("blur_ref.png")).arg(vectors("blur_dist.png")).arg("--model").arg(dir.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("features.onnx"), "{stderr}");
}

#[test]
fn images_of_different_sizes_are_bad_input() {
    let out = tmqa().args(["score", "--images", "--backend", "tract"]).arg(vectors("blur_ref.png")).arg(vectors("jpeg_odd_ref.png")).output().unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn demo_table_rises_with_strength() {
    let out = tmqa().args(["demo", "--backend", "tract"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    println!("{stdout}");
    let mut by_kind: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for line in stdout.lines() {
        for kind in ["position quantization", "texture JPEG", "simplification"] {
            if let Some(rest) = line.strip_prefix(kind) {
                // "<kind> <level...> <score> <PSNR>": the score is the second field from the end.
                let score: f64 = rest.split_whitespace().rev().nth(1).unwrap().parse().unwrap();
                by_kind.entry(kind.into()).or_default().push(score);
            }
        }
    }
    assert_eq!(by_kind.len(), 3, "{stdout}");
    for (kind, scores) in by_kind {
        // Printed to 4 decimals, so the weakest levels may tie; the series still has to rise.
        assert!(scores.windows(2).all(|w| w[1] >= w[0]) && scores[scores.len() - 1] > scores[0], "{kind}: {scores:?}");
    }
}
