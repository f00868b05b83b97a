//! Dev tool for `bench/panel/hdrvdp_compare.sh`: scores image pairs and writes what the
//! bench compares with the reference.
//!
//! `hdrvdp_pairs LIST PPD OUTDIR`: LIST has one `test.png reference.png` pair per line; for
//! pair i (from 1) it writes `OUTDIR/pmap_i.f32` (P_map, little-endian f32, row-major) and a
//! line `i q p_det seconds` to `OUTDIR/ours.tsv`.

use std::io::Write;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        return Err("usage: hdrvdp_pairs LIST PPD OUTDIR".into());
    }
    let list = std::fs::read_to_string(&args[1]).map_err(|e| format!("{}: {e}", args[1]))?;
    let display = tmqa_hdrvdp::Display::srgb(args[2].parse()?);
    let out = std::path::Path::new(&args[3]);
    let mut tsv = std::fs::File::create(out.join("ours.tsv"))?;
    for (i, line) in list.lines().filter(|l| !l.trim().is_empty()).enumerate() {
        let mut paths = line.split_whitespace();
        let (t, r) = (
            paths.next().ok_or("test path")?,
            paths.next().ok_or("reference path")?,
        );
        let test = image::open(t).map_err(|e| format!("{t}: {e}"))?.to_rgb8();
        let reference = image::open(r).map_err(|e| format!("{r}: {e}"))?.to_rgb8();
        let start = Instant::now();
        let res = tmqa_hdrvdp::hdrvdp(&test, &reference, &display)?;
        let secs = start.elapsed().as_secs_f64();
        let bytes: Vec<u8> = res.p_map.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(out.join(format!("pmap_{}.f32", i + 1)), bytes)?;
        writeln!(
            tsv,
            "{} {:.17e} {:.17e} {:.6}",
            i + 1,
            res.q,
            res.p_det,
            secs
        )?;
    }
    Ok(())
}
