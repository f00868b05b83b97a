//! Writes LoD levels of an OBJ source, for the comparison and benchmark scripts in `bench/`.
//!
//! `cargo run --release -p tmqa-distort --example simplify_levels -- SRC.obj OUT_DIR [K...]`
//! writes `OUT_DIR/L<K>.obj` (+ `.mtl` naming the source's textures by absolute path) for
//! each level K (default 1..10), or `OUT_DIR/F<N>.obj` for an argument `fN` (a face count, to
//! compare with another tool's mesh of N faces), all from one progressive pass, and prints one
//! JSON line with the face counts and the load and simplification times in seconds.

use std::path::{Path, PathBuf};
use std::time::Instant;

use tmqa_distort::simplify::{lod_face_targets, simplify_progressive};
use tmqa_mesh::{load_obj, write_obj, LoadOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [source, out_dir, levels @ ..] = &args[..] else {
        return Err("usage: simplify_levels SRC.obj OUT_DIR [LEVEL | fFACES ...]".into());
    };
    let requests: Vec<String> = if levels.is_empty() {
        (1..=10).map(|k| k.to_string()).collect()
    } else {
        levels.to_vec()
    };
    let started = Instant::now();
    let mesh = load_obj(Path::new(source), LoadOptions::default())?;
    let load_s = started.elapsed().as_secs_f64();
    let all_targets = lod_face_targets(mesh.triangles.len());
    // (file stem, JSON "level" value, target faces) per request.
    let mut outputs: Vec<(String, String, usize)> = Vec::new();
    for request in &requests {
        if let Some(faces) = request.strip_prefix('f') {
            let faces: usize = faces
                .parse()
                .map_err(|_| format!("bad face count {request:?}"))?;
            outputs.push((format!("F{faces}"), "null".into(), faces));
        } else {
            let level: usize = request
                .parse()
                .map_err(|_| format!("bad level {request:?}"))?;
            if !(1..=10).contains(&level) {
                return Err(format!("level {level} is not in 1..=10").into());
            }
            outputs.push((
                format!("L{level}"),
                level.to_string(),
                all_targets[level - 1],
            ));
        }
    }
    let targets: Vec<usize> = outputs.iter().map(|o| o.2).collect();
    let started = Instant::now();
    let meshes = simplify_progressive(&mesh, &targets);
    let simplify_s = started.elapsed().as_secs_f64();

    std::fs::create_dir_all(out_dir)?;
    let texture_names: Vec<Option<String>> = mesh
        .materials
        .iter()
        .map(|m| {
            m.texture.as_ref().map(|t| {
                std::fs::canonicalize(&t.path)
                    .unwrap_or_else(|_| t.path.clone())
                    .display()
                    .to_string()
            })
        })
        .collect();
    let mut report = Vec::new();
    for ((stem, level, target), simplified) in outputs.iter().zip(&meshes) {
        let path: PathBuf = Path::new(out_dir).join(format!("{stem}.obj"));
        write_obj(simplified, &path, &texture_names, false)?;
        report.push(format!(
            "{{\"level\":{level},\"target\":{target},\"faces\":{}}}",
            simplified.triangles.len()
        ));
    }
    println!(
        "{{\"faces0\":{},\"load_s\":{load_s:.4},\"simplify_s\":{simplify_s:.4},\"levels\":[{}]}}",
        mesh.triangles.len(),
        report.join(",")
    );
    Ok(())
}
