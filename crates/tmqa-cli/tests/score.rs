//! `tmqa score`, `tmqa characterize` and `tmqa demo` as a user runs them.

mod common;

use std::path::PathBuf;

use common::{assert_ok, command, printed_json, text};

fn vectors(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tmqa-metric/tests/vectors")
        .join(name)
}

#[test]
fn score_images_json_names_the_model_and_is_zero_for_identical() {
    let out = command(&[
        "score",
        "--images",
        "--json",
        "--metrics",
        "--backend",
        "tract",
        "--model",
        "lpips-alex",
    ])
    .arg(vectors("blur_ref.png"))
    .arg(vectors("blur_dist.png"))
    .output()
    .unwrap();
    let json = printed_json(&out);
    assert_eq!(json["model"]["name"], "lpips-alex-v0.1");
    assert_eq!(json["backend"], "tract");
    let score = json["score"].as_f64().unwrap();
    assert!(score > 0.05 && score <= 1.0, "{score}");
    // 220 x 190: floor((220 - 64) / 32) + 1 = 5 by floor((190 - 64) / 32) + 1 = 4 patch
    // positions (the last of each axis flush with the border), all kept without a mask.
    assert_eq!(json["patch_count"], 20);
    assert!(json["baselines"][0]["ssim"].as_f64().unwrap() < 1.0);

    let same = command(&["score", "--images", "--json", "--backend", "tract"])
        .arg(vectors("blur_ref.png"))
        .arg(vectors("blur_ref.png"))
        .output()
        .unwrap();
    let json = printed_json(&same);
    assert_eq!(json["score"].as_f64(), Some(0.0));
}

#[test]
fn bad_model_directory_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("features.onnx"), b"junk").unwrap();
    std::fs::write(dir.path().join("head.onnx"), b"junk").unwrap();
    let out = command(&["score", "--images"])
        .arg(vectors("blur_ref.png"))
        .arg(vectors("blur_dist.png"))
        .arg("--model")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("features.onnx"), "{stderr}");
}

#[test]
fn images_of_different_sizes_are_bad_input() {
    let out = command(&["score", "--images", "--backend", "tract"])
        .arg(vectors("blur_ref.png"))
        .arg(vectors("jpeg_odd_ref.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
}

#[test]
fn demo_table_rises_with_strength() {
    let out = command(&["demo", "--backend", "tract"]).output().unwrap();
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", text(&out.stderr));
    println!("{stdout}");
    let mut by_kind: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for line in stdout.lines() {
        for kind in ["position quantization", "texture JPEG", "simplification"] {
            if let Some(rest) = line.strip_prefix(kind) {
                // "<kind> <level...> <score> <MOS> <PSNR>": the score is the third field from the end.
                let fields: Vec<&str> = rest.split_whitespace().rev().collect();
                let (score, mos): (f64, f64) =
                    (fields[2].parse().unwrap(), fields[1].parse().unwrap());
                assert!((1.0..=5.0).contains(&mos), "{line}");
                by_kind.entry(kind.into()).or_default().push(score);
            }
        }
    }
    assert_eq!(by_kind.len(), 3, "{stdout}");
    for (kind, scores) in by_kind {
        // Printed to 4 decimals, so the weakest levels may tie; the series still has to rise.
        assert!(
            scores.windows(2).all(|w| w[1] >= w[0]) && scores[scores.len() - 1] > scores[0],
            "{kind}: {scores:?}"
        );
    }
}

/// The three LPIPS example patches of the test vectors, as PNGs.
fn lpips_example_pngs(dir: &std::path::Path) -> Vec<PathBuf> {
    let vectors: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../tests/vectors/lpips_alex_v0.1.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let names: Vec<&str> = vectors["patch_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    ["ex_ref", "ex_p0", "ex_p1"]
        .iter()
        .map(|name| {
            let i = names.iter().position(|n| n == name).unwrap();
            let bytes: Vec<u8> = vectors["patches_u8"][i]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as u8)
                .collect();
            let path = dir.join(format!("{name}.png"));
            image::RgbImage::from_raw(64, 64, bytes)
                .unwrap()
                .save(&path)
                .unwrap();
            path
        })
        .collect()
}

#[test]
fn lpips_alex_keeps_the_published_lpips_values() {
    let dir = tempfile::tempdir().unwrap();
    let [reference, p0, p1]: [PathBuf; 3] = lpips_example_pngs(dir.path()).try_into().unwrap();
    for (distorted, published) in [(p0, 0.722), (p1, 0.137)] {
        let out = command(&["score", "--images", "--json", "--model", "lpips-alex"])
            .arg(&reference)
            .arg(&distorted)
            .output()
            .unwrap();
        let json = printed_json(&out);
        assert_eq!(json["model"]["name"], "lpips-alex-v0.1");
        let score = json["score"].as_f64().unwrap();
        assert!(
            (score - published).abs() < 1e-3,
            "{} scores {score}, LPIPS published {published}",
            distorted.display()
        );
    }
}

#[test]
fn default_model_prints_distance_mos_and_label() {
    let dir = tempfile::tempdir().unwrap();
    let made = command(&["distort", "builtin:pebble", "--qp", "7", "--json", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_ok(&made);
    let stimulus = dir.path().join("builtin:pebble_qp7.obj");

    let out = command(&["score", "builtin:pebble"])
        .arg(&stimulus)
        .output()
        .unwrap();
    assert_ok(&out);
    let printed = text(&out.stdout);
    let lines: Vec<&str> = printed.lines().collect();
    assert!(lines[0].starts_with("score "), "{printed}");
    let mos_line = lines[1];
    assert!(
        mos_line.starts_with("mos ") && mos_line.contains("on the 1..5 impairment scale"),
        "{printed}"
    );
    assert!(
        [
            "imperceptible",
            "perceptible but not annoying",
            "slightly annoying",
            "annoying",
            "very annoying"
        ]
        .iter()
        .any(|l| mos_line.contains(l)),
        "{printed}"
    );

    let out = command(&["score", "--json", "builtin:pebble"])
        .arg(&stimulus)
        .output()
        .unwrap();
    let json = printed_json(&out);
    let default = tmqa_metric::model::DEFAULT_MODEL;
    assert_eq!(json["model"]["name"], default);
    assert!(!json["model"]["version"].as_str().unwrap().is_empty());
    let (score, mos) = (
        json["score"].as_f64().unwrap(),
        json["mos"].as_f64().unwrap(),
    );
    assert!(score > 0.0 && (1.0..=5.0).contains(&mos), "{json}");
    assert!(
        json["views"][0]["measures"]["rmse"].as_f64().unwrap() > 0.0,
        "the fused default computes the measures"
    );

    // identical: distance 0, and the mapping puts 0 at the top of the scale
    let out = command(&["score", "--json", "builtin:pebble", "builtin:pebble"])
        .output()
        .unwrap();
    let json = printed_json(&out);
    assert_eq!(json["score"].as_f64(), Some(0.0));
    assert!(json["mos"].as_f64().unwrap() > mos);
}

#[test]
fn auto_view_is_deterministic_and_reported() {
    let camera = || {
        let out = command(&[
            "score",
            "--json",
            "--view",
            "auto",
            "--model",
            "lpips-alex",
            "builtin:pebble",
            "builtin:pebble",
        ])
        .output()
        .unwrap();
        let json = printed_json(&out);
        json["views"][0]["camera"].clone()
    };
    let first = camera();
    assert!(
        first["yaw_degrees"].is_number() && first["pitch_degrees"].is_number(),
        "{first}"
    );
    assert_eq!(first, camera());
}

#[test]
fn closed_stdout_ends_quietly() {
    use std::process::Stdio;
    let mut child = command(&[
        "score",
        "--images",
        "--json",
        "--model",
        "lpips-alex",
        "--backend",
        "tract",
    ])
    .arg(vectors("blur_ref.png"))
    .arg(vectors("blur_dist.png"))
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    drop(child.stdout.take()); // the reader goes away before anything is printed
    let out = child.wait_with_output().unwrap();
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
}
