//! `tmqa score` on what glTF pipelines ship: a gltfpack-compressed file (quantized,
//! meshopt, texture transform) scores as its decoded copy (gltf-transform dequantize) does,
//! to 1e-6. Runs the npm tools that scripts/gltf-tools installs; a procedural quad always,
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

#[test]
fn gltfpack_output_scores_as_its_decoded_copy() {
    let Some(tools) = tools() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (json, bin) = tmqa_mesh::procedural::quad_gltf("quad.bin", "quad.png");
    std::fs::write(dir.path().join("quad.gltf"), json).unwrap();
    std::fs::write(dir.path().join("quad.bin"), bin).unwrap();
    tmqa_mesh::procedural::checker(64, 8)
        .save(dir.path().join("quad.png"))
        .unwrap();
    compressed_scores_as_decoded(&tools, &dir.path().join("quad.gltf"), dir.path());

    let nefertiti = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/models/nefertiti/gltf/Nefertiti.glb");
    if nefertiti.exists() {
        println!("ran on shared model {}", nefertiti.display());
        compressed_scores_as_decoded(&tools, &nefertiti, dir.path());
    } else {
        println!(
            "ran without the shared model: {} is not there (../shared missing)",
            nefertiti.display()
        );
    }
}
