//! The lighting and material options (docs/lighting.md) of `tmqa render`, `tmqa score` and
//! `tmqa score --manifest`: what the outputs record, that the options reach the renderer,
//! and bad values. Procedural models only.

mod common;

use std::path::Path;

use common::{ok, printed_json, text, tmqa, write_textured};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `tmqa render builtin:pebble` at 320 x 240 with `options`: the image and its sidecar.
fn render(dir: &Path, name: &str, options: &[&str]) -> (image::RgbImage, serde_json::Value) {
    let out = dir.join(format!("{name}.png"));
    let mut args = vec![
        "render",
        "builtin:pebble",
        "--width",
        "320",
        "--height",
        "240",
        "-o",
        s(&out),
    ];
    args.extend_from_slice(options);
    ok(tmqa(&args));
    let sidecar = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
    (
        image::open(&out).unwrap().to_rgb8(),
        serde_json::from_str(&sidecar).unwrap(),
    )
}

fn floats(value: &serde_json::Value) -> Vec<f64> {
    value
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Mean green of the left and right thirds of the object (background pixels excluded).
fn left_and_right(image: &image::RgbImage) -> (f64, f64) {
    let background = tmqa_conditions::viewing::CONDITIONS.background_srgb;
    let third = image.width() / 3;
    let mean = |xs: std::ops::Range<u32>| {
        let values: Vec<f64> = xs
            .flat_map(|x| (0..image.height()).map(move |y| (x, y)))
            .map(|(x, y)| image.get_pixel(x, y).0)
            .filter(|p| *p != background)
            .map(|p| p[1] as f64)
            .collect();
        assert!(values.len() > 100);
        values.iter().sum::<f64>() / values.len() as f64
    };
    (mean(0..third), mean(2 * third..image.width()))
}

#[test]
fn canonical_sidecar_has_no_lighting_and_the_canonical_light() {
    let dir = tempfile::tempdir().unwrap();
    let (_, sidecar) = render(dir.path(), "canonical", &[]);
    assert!(sidecar.get("lighting").is_none(), "{sidecar:#}");
    let conditions = &sidecar["conditions"];
    let canonical = tmqa_conditions::viewing::CONDITIONS;
    // The sidecar writes f32s in their shortest form: compare them as f32.
    let direction: Vec<f32> = floats(&conditions["light_direction_view"])
        .into_iter()
        .map(|x| x as f32)
        .collect();
    assert_eq!(direction, canonical.light_direction_view);
    assert_eq!(
        conditions["diffuse"].as_f64().map(|x| x as f32),
        Some(canonical.diffuse)
    );
}

/// The sidecar records a moved, dimmed light and a metallic material, and its conditions
/// give the light actually used; the light from the left lights the left side, the light
/// from the right the right side.
#[test]
fn sidecar_records_the_lighting_and_the_light_reaches_the_render() {
    let dir = tempfile::tempdir().unwrap();
    let (from_left, sidecar) = render(
        dir.path(),
        "left",
        &[
            "--light-yaw",
            "-90",
            "--light-pitch",
            "0",
            "--light-intensity",
            "0.5",
            "--material",
            "metallic",
        ],
    );
    let lighting = &sidecar["lighting"];
    assert_eq!(lighting["light"]["kind"], "directional");
    assert_eq!(lighting["light"]["yaw_degrees"].as_f64(), Some(-90.0));
    assert_eq!(lighting["light"]["pitch_degrees"].as_f64(), Some(0.0));
    assert_eq!(lighting["intensity"].as_f64(), Some(0.5));
    assert_eq!(lighting["surface"]["model"], "metallic-roughness");
    assert!((lighting["surface"]["roughness"].as_f64().unwrap() - 0.4).abs() < 1e-6);
    assert!((lighting["surface"]["metallic"].as_f64().unwrap() - 0.8).abs() < 1e-6);
    let direction = floats(&sidecar["conditions"]["light_direction_view"]);
    for (got, want) in direction.iter().zip([-1.0, 0.0, 0.0]) {
        assert!((got - want).abs() < 1e-6, "{direction:?}");
    }
    assert!((sidecar["conditions"]["diffuse"].as_f64().unwrap() - 0.35).abs() < 1e-6);

    let (from_right, _) = render(
        dir.path(),
        "right",
        &["--light-yaw", "90", "--light-pitch", "0"],
    );
    let (left, right) = left_and_right(&from_left);
    assert!(left > right + 10.0, "light from the left: {left} | {right}");
    let (left, right) = left_and_right(&from_right);
    assert!(
        right > left + 10.0,
        "light from the right: {left} | {right}"
    );
}

#[test]
fn spot_sidecar_records_the_spot_and_its_direction() {
    let dir = tempfile::tempdir().unwrap();
    let (_, sidecar) = render(dir.path(), "spot", &["--spot", "--spot-angle", "20"]);
    let light = &sidecar["lighting"]["light"];
    assert_eq!(light["kind"], "spot");
    assert!(light["position"].is_null(), "at the eye: {light}");
    assert_eq!(light["angle_degrees"].as_f64(), Some(20.0));
    assert_eq!(
        light["falloff"].as_f64(),
        Some(tmqa_render::SPOT_FALLOFF as f64)
    );
    assert_eq!(sidecar["lighting"]["surface"]["model"], "lambert");
    assert_eq!(
        floats(&sidecar["conditions"]["light_direction_view"]),
        [0.0, 0.0, 1.0]
    );
    let (_, placed) = render(
        dir.path(),
        "placed",
        &["--spot", "--spot-position", "0,3,0"],
    );
    assert_eq!(
        floats(&placed["lighting"]["light"]["position"]),
        [0.0, 3.0, 0.0]
    );
    assert_eq!(
        floats(&placed["conditions"]["light_direction_view"]),
        [0.0, 1.0, 0.0]
    );
}

/// Each bad value exits 2 with a message naming what is wrong.
#[test]
fn bad_lighting_values_exit_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bad.png");
    let cases: [(&[&str], &str); 9] = [
        (
            &["--light-intensity", "1.5"],
            "light intensity 1.5 is outside 0..1",
        ),
        (
            &["--light-pitch", "120"],
            "light pitch 120 is outside -90..90",
        ),
        (&["--light-yaw", "nan"], "is not a finite number"),
        (&["--spot-angle", "10"], "--spot"),
        (&["--spot", "--light-yaw", "10"], "cannot be used with"),
        (&["--spot", "--spot-angle", "90"], "spot angle 90"),
        (
            &["--spot", "--spot-position", "0,0,0.5"],
            "outside the bounding sphere",
        ),
        (&["--spot", "--spot-position", "1,2"], "give three"),
        (&["--roughness", "0.3"], "add --material glossy"),
    ];
    for (options, message) in cases {
        let mut args = vec!["render", "builtin:pebble", "-o", s(&out)];
        args.extend_from_slice(options);
        let run = tmqa(&args);
        let stderr = text(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{options:?}: {stderr}");
        assert!(stderr.contains(message), "{options:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let tiny = |material: &str, roughness: &str| {
        let run = tmqa(&[
            "render",
            "builtin:pebble",
            "-o",
            s(&out),
            "--material",
            material,
            "--roughness",
            roughness,
        ]);
        (run.status.code(), text(&run.stderr))
    };
    let (code, stderr) = tiny("glossy", "0.01");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("roughness 0.01 is outside 0.05..1"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing is rendered on bad options");
}

/// `tmqa score` of two meshes records non-canonical conditions in its JSON and leaves the
/// canonical JSON without them; `--images` refuses lighting options.
#[test]
fn score_json_records_the_lighting() {
    let dir = tempfile::tempdir().unwrap();
    let glossy = printed_json(&tmqa(&[
        "score",
        "builtin:pebble",
        "builtin:pebble",
        "--model",
        "lpips-alex",
        "--json",
        "--material",
        "glossy",
    ]));
    assert_eq!(glossy["lighting"]["surface"]["model"], "metallic-roughness");
    assert!((glossy["lighting"]["surface"]["roughness"].as_f64().unwrap() - 0.2).abs() < 1e-6);
    assert_eq!(glossy["score"].as_f64(), Some(0.0), "identical meshes");
    let canonical = printed_json(&tmqa(&[
        "score",
        "builtin:pebble",
        "builtin:pebble",
        "--model",
        "lpips-alex",
        "--json",
    ]));
    assert!(canonical.get("lighting").is_none());

    let (image, _) = render(dir.path(), "a", &[]);
    let png = dir.path().join("a.png");
    assert!(image.width() == 320);
    let run = tmqa(&[
        "score",
        "--images",
        s(&png),
        s(&png),
        "--light-intensity",
        "0.5",
    ]);
    assert_eq!(run.status.code(), Some(2), "{}", text(&run.stderr));
    assert!(text(&run.stderr).contains("do not apply: --images"));
}

/// The scores table says which conditions made its rows, and a canonical rerun refuses a
/// table scored under other conditions instead of mixing them.
#[test]
fn manifest_scores_name_the_lighting_and_are_not_mixed() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = tmqa_mesh::procedural::textured_pebble(32, 16, 64);
    let source = write_textured(&mesh, dir.path(), "pebble");
    let root = dir.path().join("dataset");
    ok(tmqa(&[
        "dataset",
        &format!("pebble={}", source.display()),
        "-o",
        s(&root),
        "--lod",
        "1",
        "--qp",
        "11",
        "--qt",
        "10",
        "--ts",
        "16",
        "--tq",
        "90,50",
    ]));
    let manifest = root.join("manifest.csv");
    let score = |extra: &[&str]| {
        let mut args = vec!["score", "--manifest", s(&manifest), "--model", "lpips-alex"];
        args.extend_from_slice(extra);
        tmqa(&args)
    };
    ok(score(&["--light-yaw", "-90", "--light-pitch", "0"]));
    let table = std::fs::read_to_string(root.join("manifest_scores.csv")).unwrap();
    let rows: Vec<&str> = table.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{table}");
    for row in rows {
        assert!(
            row.ends_with("[light-yaw=-90 light-pitch=0]"),
            "metric column: {row}"
        );
    }
    let rerun = score(&[]);
    assert!(!rerun.status.success());
    assert!(
        text(&rerun.stderr).contains("another metric"),
        "{}",
        text(&rerun.stderr)
    );
}
