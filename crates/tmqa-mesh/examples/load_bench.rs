//! Times `tmqa_mesh::load_mesh` of one file (bench/speed/load.sh runs it from two builds side by
//! side) and prints a digest of the loaded mesh, so that two builds can be shown to load the
//! same mesh bit for bit.
//!
//!     cargo run --release -p tmqa-mesh --example load_bench -- MESH [RUNS=5]

use std::hash::{Hash, Hasher};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = std::path::PathBuf::from(args.next().expect("usage: load_bench MESH [RUNS]"));
    let runs: usize = args
        .next()
        .map_or(5, |r| r.parse().expect("RUNS is a number"));
    // As the `tmqa` executable loads: large files mapped, freed memory kept.
    tmqa_io::mapped::map_large_files();
    tmqa_io::keep_freed_memory();
    let mut times = Vec::new();
    let mut mesh = None;
    for _ in 0..runs {
        let start = Instant::now();
        let loaded =
            tmqa_mesh::load_mesh(&path, Default::default()).unwrap_or_else(|e| panic!("{e}"));
        times.push(start.elapsed().as_secs_f64());
        mesh = Some(loaded);
    }
    let mesh = mesh.expect("at least one run");
    // Every stream as bits, in order: the same digest means the same mesh.
    let mut digest = std::collections::hash_map::DefaultHasher::new();
    for p in &mesh.positions {
        p.to_array().map(f32::to_bits).hash(&mut digest);
    }
    for c in &mesh.colors {
        c.to_array().map(f32::to_bits).hash(&mut digest);
    }
    for t in &mesh.uvs {
        t.to_array().map(f32::to_bits).hash(&mut digest);
    }
    for n in &mesh.normals {
        n.to_array().map(f32::to_bits).hash(&mut digest);
    }
    for t in &mesh.triangles {
        (t.position, t.uv, t.normal, t.material).hash(&mut digest);
    }
    for m in &mesh.materials {
        (&m.name, m.diffuse.map(f32::to_bits)).hash(&mut digest);
        m.texture.as_ref().map(|t| &t.path).hash(&mut digest);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"median_s\": {:.4}, \"best_s\": {:.4}, \"faces\": {}, \"positions\": {}, \"uvs\": {}, \"normals\": {}, \"digest\": \"{:016x}\"}}",
        times[times.len() / 2],
        times[0],
        mesh.triangles.len(),
        mesh.positions.len(),
        mesh.uvs.len(),
        mesh.normals.len(),
        digest.finish()
    );
}
