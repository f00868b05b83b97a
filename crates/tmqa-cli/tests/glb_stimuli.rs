//! `tmqa distort --format glb`: one GLB per stimulus (Draco via KHR_draco_mesh_compression,
//! the JPEG embedded), its size the stimulus's size, accepted by the Khronos glTF validator
//! (through `gltf-transform validate`, installed by scripts/gltf-tools) and rendering as the
//! OBJ stimulus of the same grid point: identically on a procedural source, and on
//! ../shared's Nefertiti up to the few triangles Draco's decoder reverses.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tmqa(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_tmqa"))
        .args(args)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "tmqa {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The procedural pebble as OBJ + MTL + PNG.
fn write_pebble(dir: &Path) -> PathBuf {
    let mesh = tmqa_mesh::procedural::textured_pebble(64, 32, 64);
    let obj = dir.join("pebble.obj");
    (mesh.materials[0].texture.as_ref().unwrap().image)
        .save(dir.join("pebble.png"))
        .unwrap();
    tmqa_mesh::write_obj(&mesh, &obj, &[Some("pebble.png".into())], false).unwrap();
    obj
}

/// `tmqa distort` of one grid point in `format`; returns its JSON record.
fn distort(source: &Path, out: &Path, format: &str) -> serde_json::Value {
    let run = tmqa(&[
        "distort",
        source.to_str().unwrap(),
        "--lod",
        "3",
        "--qp",
        "9",
        "--qt",
        "8",
        "--ts",
        "256",
        "--tq",
        "50",
        "-o",
        out.to_str().unwrap(),
        "--format",
        format,
        "--json",
    ]);
    serde_json::from_slice(&run.stdout).unwrap()
}

/// Renders `mesh` with `reference`'s camera; returns the pixels.
fn render(mesh: &str, reference: &str, png: &Path) -> image::RgbImage {
    tmqa(&[
        "render",
        mesh,
        "--reference",
        reference,
        "-o",
        png.to_str().unwrap(),
    ]);
    tmqa_mesh::read_image(png, tmqa_mesh::MAX_TEXTURE_PIXELS)
        .unwrap()
        .into_rgb8()
}

/// The validator's issues of severity error (0) or warning (1), as CSV lines.
fn validator_problems(tools: &Path, glb: &Path) -> Vec<String> {
    let out = Command::new(tools.join("gltf-transform"))
        .args(["validate", glb.to_str().unwrap(), "--format", "csv"])
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        report.starts_with("code,message,severity,pointer"),
        "{report}"
    );
    report
        .lines()
        .skip(1)
        .filter(|l| {
            let fields: Vec<&str> = l.rsplitn(3, ',').collect();
            fields.len() == 3 && matches!(fields[1], "0" | "1")
        })
        .map(str::to_string)
        .collect()
}

/// Writes the same grid point as OBJ and as GLB and compares them; returns the number of
/// pixels whose render differs and the largest difference of a channel.
fn compare_formats(source: &Path, dir: &Path, tools: Option<&Path>) -> (usize, u8) {
    let obj = distort(source, &dir.join("obj"), "obj");
    let glb = distort(source, &dir.join("glb"), "glb");
    let (obj_path, glb_path) = (obj["path"].as_str().unwrap(), glb["path"].as_str().unwrap());
    assert!(glb_path.ends_with(".glb"), "{glb_path}");
    assert_eq!(
        glb["total_bytes"].as_u64().unwrap(),
        std::fs::metadata(glb_path).unwrap().len(),
        "the GLB stimulus's size is its file's"
    );
    assert_eq!(
        glb["mesh_bytes"], obj["mesh_bytes"],
        "the same Draco bitstream"
    );
    assert_eq!(glb["texture_bytes"], obj["texture_bytes"], "the same JPEG");
    let names: Vec<_> = std::fs::read_dir(dir.join("glb"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "one file per GLB stimulus: {names:?}");

    let reference = render(obj_path, obj_path, &dir.join("obj.png"));
    let ours = render(glb_path, obj_path, &dir.join("glb.png"));
    let differing = reference
        .pixels()
        .zip(ours.pixels())
        .filter(|(a, b)| a != b)
        .count();
    let largest = (reference.as_raw().iter())
        .zip(ours.as_raw())
        .map(|(&a, &b)| a.abs_diff(b))
        .max()
        .unwrap_or(0);
    println!(
        "{}: GLB {} bytes (OBJ stimulus: Draco {} + JPEG {}); {differing} of {} pixels of its render differ from the OBJ stimulus's, by at most {largest} levels",
        source.display(),
        glb["total_bytes"],
        obj["mesh_bytes"],
        obj["texture_bytes"],
        reference.pixels().len()
    );
    match tools {
        Some(tools) => {
            let problems = validator_problems(tools, Path::new(glb_path));
            assert!(problems.is_empty(), "glTF validator: {problems:?}");
            println!("the Khronos glTF validator reports no error or warning");
        }
        None => println!("skipped: the glTF validator (npm) cannot be installed"),
    }
    (differing, largest)
}

/// The folder of the npm tools' executables, or `None` (having said why).
fn tools() -> Option<PathBuf> {
    let out = Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/gltf-tools"))
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if out.status.success() {
        Some(PathBuf::from(said))
    } else {
        println!("{said}");
        None
    }
}

#[test]
fn glb_stimuli_hold_the_real_payload_and_render_as_the_obj_stimuli() {
    let tools = tools();
    let dir = tempfile::tempdir().unwrap();
    let pebble = write_pebble(dir.path());
    // The same triangles in Draco's order: the smooth normals are sums taken in another
    // order, which moves a few pixels by one level, nothing more.
    let (differing, largest) =
        compare_formats(&pebble, &dir.path().join("pebble"), tools.as_deref());
    assert!(
        largest <= 1 && differing <= 357,
        "{differing} pixels differ, by up to {largest}"
    );

    let nefertiti =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/models/nefertiti/model.obj");
    if !nefertiti.exists() {
        println!(
            "skipped: {} is not there (../shared missing)",
            nefertiti.display()
        );
        return;
    }
    println!("ran on shared model {}", nefertiti.display());
    let (differing, _) =
        compare_formats(&nefertiti, &dir.path().join("nefertiti"), tools.as_deref());
    // Draco's decoder reverses 5 of the 14237 triangles (tmqa-distort's glb_stimulus test),
    // which changes the smooth normals around them: a few dozen pixels.
    assert!(differing <= 200, "{differing} pixels differ");
}
