//! `tmqa render` end to end on files the tests write.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use tmqa_conditions::contract::{RENDER_HEIGHT, RENDER_WIDTH};

use common::{assert_ok, printed_json, text, tmqa, write_textured};

/// The procedural pebble as OBJ + MTL + PNG, scaled by `scale`.
fn write_pebble(dir: &Path, name: &str, scale: f32) -> PathBuf {
    let mut mesh = tmqa_mesh::procedural::textured_pebble(64, 32, 64);
    for p in &mut mesh.positions {
        *p *= scale;
    }
    write_textured(&mesh, dir, name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn renders_png_and_sidecar() {
    let tmp = tempfile::tempdir().unwrap();
    let obj = write_pebble(tmp.path(), "pebble", 1.0);
    let png = tmp.path().join("out/pebble.png");
    let out = tmqa(&["render", s(&obj), "-o", s(&png), "--json"]);
    assert_ok(&out);
    let image = image::open(&png).unwrap().into_rgb8();
    assert_eq!(image.dimensions(), (RENDER_WIDTH, RENDER_HEIGHT));
    let printed = printed_json(&out);
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(png.with_extension("json")).unwrap()).unwrap();
    assert_eq!(printed, sidecar);
    assert_eq!(sidecar["mode"], "full");
    assert_eq!(sidecar["conditions"]["ambient"], 0.3);
    assert!((sidecar["normalization"]["radius"].as_f64().unwrap() - 1.0).abs() < 0.2);
    assert_eq!(sidecar["frames"].as_array().unwrap().len(), 1);
}

#[test]
fn reference_gives_the_reference_camera() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = write_pebble(tmp.path(), "ref", 1.0);
    let big = write_pebble(tmp.path(), "big", 2.0);
    let png = |n: &str| tmp.path().join(n);
    for (mesh, refr, out) in [
        (&reference, None, "ref.png"),
        (&reference, Some(&reference), "ref_ref.png"),
        (&big, Some(&reference), "big_ref.png"),
        (&big, None, "big_own.png"),
    ] {
        let mut args = vec!["render", s(mesh), "-o"];
        let out_path = png(out);
        args.push(s(&out_path));
        if let Some(r) = refr {
            args.extend(["--reference", s(r)]);
        }
        let run = tmqa(&args);
        assert_ok(&run);
    }
    let load = |n: &str| image::open(png(n)).unwrap().into_rgb8();
    assert!(
        load("ref.png") == load("ref_ref.png"),
        "the reference rendered with itself as reference is unchanged"
    );
    assert!(
        load("big_own.png") != load("big_ref.png"),
        "a 2x copy is not re-normalised under --reference"
    );
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(png("big_ref.json")).unwrap()).unwrap();
    assert!(
        (sidecar["normalization"]["radius"].as_f64().unwrap() - 1.0).abs() < 0.2,
        "{}",
        sidecar["normalization"]
    );
}

#[test]
fn views_and_turntable_write_numbered_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("v.png");
    let out = tmqa(&[
        "render",
        "builtin:pebble",
        "--views",
        "4",
        "--width",
        "64",
        "--height",
        "48",
        "-o",
        s(&png),
    ]);
    assert_ok(&out);
    for k in 0..4 {
        assert_eq!(
            image::open(tmp.path().join(format!("v_v{k}.png")))
                .unwrap()
                .width(),
            64
        );
    }
    let turn = tmp.path().join("t.png");
    let out = tmqa(&[
        "render",
        "builtin:pebble",
        "--turntable",
        "3",
        "--width",
        "64",
        "--height",
        "48",
        "-o",
        s(&turn),
    ]);
    assert_ok(&out);
    for k in 0..3 {
        assert!(tmp.path().join(format!("t_{k:04}.png")).exists());
    }
    let has_ffmpeg = Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert_eq!(
        tmp.path().join("t.mp4").exists(),
        has_ffmpeg,
        "MP4 exactly when ffmpeg is installed"
    );
    println!("turntable MP4 checked (ffmpeg installed: {has_ffmpeg})");
}

#[test]
fn bad_input_exits_3_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("x.png");
    let missing = tmqa(&["render", "/nonexistent/model.obj", "-o", s(&png)]);
    assert_eq!(missing.status.code(), Some(3));
    assert!(
        text(&missing.stderr).contains("/nonexistent/model.obj"),
        "{}",
        text(&missing.stderr)
    );
    assert_eq!(
        text(&missing.stderr).matches("os error 2").count(),
        1,
        "the cause is said once: {}",
        text(&missing.stderr)
    );

    let bad = tmp.path().join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n").unwrap();
    let out = tmqa(&["render", s(&bad), "-o", s(&png)]);
    assert_eq!(out.status.code(), Some(3));
    assert!(
        text(&out.stderr).contains("bad.obj:4"),
        "{}",
        text(&out.stderr)
    );
    assert!(!png.exists(), "no output after a failure");

    let usage = tmqa(&["render", "builtin:pebble", "-o", s(&png), "--pitch", "120"]);
    assert_ne!(usage.status.code(), Some(0));
    assert!(!png.exists());
}
