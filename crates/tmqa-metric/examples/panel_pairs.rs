//! One panel metric on the pairs of a pairs.csv (columns `pair`, `reference_png`,
//! `distorted_png`, among others), for the reference comparisons of `bench/panel/`: prints
//! `pair,value,seconds` per pair, the time being the metric alone (images already decoded).
//!
//! cargo run --release -p tmqa-metric --example panel_pairs -- icid /work/panel-pairs/pairs.csv 50

use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(metric), Some(csv)) = (args.next(), args.next()) else {
        eprintln!("usage: panel_pairs METRIC PAIRS.csv [LIMIT]   (METRIC: icid, gmsd, vif)");
        std::process::exit(2);
    };
    let limit: usize = args
        .next()
        .map_or(usize::MAX, |a| a.parse().expect("LIMIT is a count"));
    let text = std::fs::read_to_string(&csv).unwrap_or_else(|e| panic!("{csv}: {e}"));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header line").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{csv}: no column {name}"))
    };
    let (c_pair, c_ref, c_dist) = (col("pair"), col("reference_png"), col("distorted_png"));
    println!("pair,value,seconds");
    for line in lines.filter(|l| !l.is_empty()).take(limit) {
        let f: Vec<&str> = line.split(',').collect();
        let load = |p: &str| {
            image::open(p)
                .unwrap_or_else(|e| panic!("{p}: {e}"))
                .to_rgb8()
        };
        let (r, d) = (load(f[c_ref]), load(f[c_dist]));
        let start = Instant::now();
        let value = match metric.as_str() {
            "icid" => tmqa_metric::icid::icid(&r, &d),
            "gmsd" => tmqa_metric::gmsd::gmsd(&r, &d),
            "vif" => tmqa_metric::vif::vif_p(&r, &d),
            other => panic!("unknown metric {other}"),
        }
        .unwrap_or_else(|e| panic!("pair {}: {e}", f[c_pair]));
        let secs = start.elapsed().as_secs_f64();
        println!("{},{value:.15e},{secs:.6}", f[c_pair]);
    }
}
