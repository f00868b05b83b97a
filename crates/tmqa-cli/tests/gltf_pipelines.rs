//! `tmqa score` on what glTF pipelines ship: a gltfpack-compressed file (quantized,
//! meshopt, texture transform) scores as its decoded copy (gltf-transform dequantize) does,
//! and a file with WebP textures (gltf-transform webp) as its copy with the textures decoded
//! to PNG by libwebp (gltf-transform png), to 1e-6. Runs the npm tools that scripts/gltf-tools installs; a procedural quad always,
//! ../shared's Nefertiti when it is there.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tools() -> Option<PathBuf> {
    let out = Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/gltf-tools"))
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).trim().to_string();
    out.status
        .success()
        .then(|| PathBuf::from(&said))
        .or_else(|| {
            println!("{said}");
            None
        })
}

fn run(program: &Path, args: &[&Path]) -> std::process::Output {
    let out = Command::new(program)
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{} {args:?}: {}",
        program.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn score(reference: &Path, distorted: &Path) -> f64 {
    let out = run(
        Path::new(env!("CARGO_BIN_EXE_tmqa")),
        &[
            Path::new("score"),
            Path::new("--json"),
            reference,
            distorted,
        ],
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    json["score"].as_f64().unwrap()
}

/// Compresses `source` with gltfpack (`-si 0.3 -cc`), decodes it with gltf-transform, and
/// checks that both score the same against the source.
fn compressed_scores_as_decoded(tools: &Path, source: &Path, dir: &Path) {
    let (compressed, decoded) = (dir.join("compressed.glb"), dir.join("decoded.glb"));
    run(
        &tools.join("gltfpack"),
        &[
            Path::new("-i"),
            source,
            Path::new("-o"),
            &compressed,
            Path::new("-si"),
            Path::new("0.3"),
            Path::new("-cc"),
        ],
    );
    run(
        &tools.join("gltf-transform"),
        &[Path::new("dequantize"), &compressed, &decoded],
    );
    let (of_compressed, of_decoded) = (score(source, &compressed), score(source, &decoded));
    println!(
        "{}: score of gltfpack -si 0.3 -cc {of_compressed:.7}, of its decoded copy {of_decoded:.7}",
        source.display()
    );
    assert!(
        (of_compressed - of_decoded).abs() <= 1e-6,
        "{of_compressed} vs {of_decoded}"
    );
}

/// Re-encodes `source`'s textures as lossy WebP (gltf-transform webp), decodes them back to
/// PNG with libwebp (gltf-transform png), and checks that both score the same.
fn webp_scores_as_its_png_copy(tools: &Path, source: &Path, dir: &Path) {
    let (webp, png) = (dir.join("webp.glb"), dir.join("webp_png.glb"));
    let transform = tools.join("gltf-transform");
    run(&transform, &[Path::new("webp"), source, &webp]);
    run(
        &transform,
        &[
            Path::new("png"),
            Path::new("--formats"),
            Path::new("webp"),
            &webp,
            &png,
        ],
    );
    let bytes = std::fs::read(&png).unwrap();
    assert!(
        !bytes.windows(10).any(|w| w == b"image/webp"),
        "gltf-transform png left WebP images in {}",
        png.display()
    );
    let (of_webp, of_png) = (score(source, &webp), score(source, &png));
    println!(
        "{}: score of gltf-transform webp {of_webp:.9}, of its PNG copy {of_png:.9}",
        source.display()
    );
    assert!((of_webp - of_png).abs() <= 1e-6, "{of_webp} vs {of_png}");
}

/// Both checks on the procedural quad, then on ../shared's Nefertiti when it is there.
fn on_quad_and_nefertiti(check: fn(&Path, &Path, &Path)) {
    let Some(tools) = tools() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (json, bin) = tmqa_mesh::procedural::quad_gltf("quad.bin", "quad.png");
    std::fs::write(dir.path().join("quad.gltf"), json).unwrap();
    std::fs::write(dir.path().join("quad.bin"), bin).unwrap();
    // The pebble's texture: gradients and fine detail that a lossy codec changes.
    let pebble = tmqa_mesh::procedural::textured_pebble(8, 4, 128);
    (pebble.materials[0].texture.as_ref().unwrap().image)
        .save(dir.path().join("quad.png"))
        .unwrap();
    check(&tools, &dir.path().join("quad.gltf"), dir.path());

    let nefertiti = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/models/nefertiti/gltf/Nefertiti.glb");
    if nefertiti.exists() {
        println!("ran on shared model {}", nefertiti.display());
        check(&tools, &nefertiti, dir.path());
    } else {
        println!(
            "skipped: {} is not there (../shared missing)",
            nefertiti.display()
        );
    }
}

#[test]
fn gltfpack_output_scores_as_its_decoded_copy() {
    on_quad_and_nefertiti(compressed_scores_as_decoded);
}

#[test]
fn webp_textures_score_as_their_png_copy() {
    on_quad_and_nefertiti(webp_scores_as_its_png_copy);
}
