//! Dev-only bench helper (`bench/panel/cmdm_compare.sh`): loads a reference and a distorted
//! mesh, writes each as a coloured OFF that MEPP2 reads (the used vertices only, in order,
//! with the colours `tmqa_cmdm::vertex_colours` gives, so both sides see the same input),
//! computes CMDM, writes its per-vertex maps in the OFF's vertex order, and prints one JSON
//! line with the scores and the time.
//!
//! `cargo run --release -p tmqa-cmdm --example cmdm_pair -- REF DIST OUT_PREFIX [--manifold]`
//!
//! `--manifold` first drops the triangles MEPP2 would have to copy vertices for
//! (`tmqa_cmdm::manifold_triangles`), from both meshes, so both sides score the same clean
//! meshes (MEPP2 crashes on some meshes whose extra faces it cannot build at all).

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use tmqa_mesh::{load_mesh, LoadOptions, Mesh};

fn used(mesh: &Mesh) -> Vec<usize> {
    let mut used = vec![false; mesh.positions.len()];
    for t in &mesh.triangles {
        for &i in &t.position {
            used[i as usize] = true;
        }
    }
    (0..used.len()).filter(|&i| used[i]).collect()
}

fn write_off(mesh: &Mesh, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let colours = tmqa_cmdm::vertex_colours(mesh)?;
    let keep = used(mesh);
    let mut index = vec![u32::MAX; mesh.positions.len()];
    for (k, &v) in keep.iter().enumerate() {
        index[v] = k as u32;
    }
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "COFF\n{} {} 0", keep.len(), mesh.triangles.len())?;
    for &v in &keep {
        let p = mesh.positions[v];
        let c = colours[v];
        // Each f32 printed as the f64 it equals (shortest round-trip form): MEPP2 reads
        // positions as double and colours as float, both exactly these values.
        let [x, y, z, r, g, b] = [p.x, p.y, p.z, c[0], c[1], c[2]].map(f64::from);
        writeln!(w, "{x} {y} {z} {r} {g} {b}")?;
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.position.map(|i| index[i as usize]);
        writeln!(w, "3 {a} {b} {c}")?;
    }
    Ok(())
}

fn write_map(map: &[f64], mesh: &Mesh, path: &Path) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    for v in used(mesh) {
        writeln!(w, "{:.17e}", map[v])?;
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (manifold, args): (Vec<&String>, Vec<&String>) =
        args.iter().partition(|a| *a == "--manifold");
    let [reference, distorted, prefix] = args.as_slice() else {
        return Err("usage: cmdm_pair REFERENCE DISTORTED OUT_PREFIX [--manifold]".into());
    };
    let t0 = Instant::now();
    let mut r = load_mesh(Path::new(reference.as_str()), LoadOptions::default())?;
    let mut d = load_mesh(Path::new(distorted.as_str()), LoadOptions::default())?;
    if !manifold.is_empty() {
        for m in [&mut r, &mut d] {
            let keep = tmqa_cmdm::manifold_triangles(m);
            let mut k = keep.iter();
            m.triangles.retain(|_| *k.next().unwrap_or(&false));
        }
    }
    let load_s = t0.elapsed().as_secs_f64();
    write_off(&r, Path::new(&format!("{prefix}.reference.off")))?;
    write_off(&d, Path::new(&format!("{prefix}.distorted.off")))?;
    let t1 = Instant::now();
    let result = tmqa_cmdm::cmdm(&r, &d, &tmqa_cmdm::Options::default())?;
    let cmdm_s = t1.elapsed().as_secs_f64();
    write_map(
        &result.distorted_map,
        &d,
        Path::new(&format!("{prefix}.ours.distorted_map.txt")),
    )?;
    write_map(
        &result.reference_map,
        &r,
        Path::new(&format!("{prefix}.ours.reference_map.txt")),
    )?;
    println!(
        "{{\"cmdm\":{:e},\"d2r\":{:e},\"r2d\":{:e},\"copied\":[{},{}],\"faces\":[{},{}],\"seconds_load\":{load_s:.6},\"seconds_cmdm\":{cmdm_s:.6}}}",
        result.score,
        result.distorted_to_reference,
        result.reference_to_distorted,
        result.copied_vertices.0,
        result.copied_vertices.1,
        r.triangles.len(),
        d.triangles.len(),
    );
    Ok(())
}
