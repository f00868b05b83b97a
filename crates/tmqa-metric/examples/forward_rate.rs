//! Patch forwards per second of the default model's feature graph, for
//! `bench/speed/inference.sh` (which turns them into GFLOP/s against a GEMM of the same run).
//!
//! `alone`: one caller, as a reference's features or one pair's score run (the backend may
//! thread each run over every core). `workers`: one caller per core on a rayon pool, as
//! manifest scoring runs its stimuli.
//!
//! cargo run --release -p tmqa-metric --example forward_rate -- ort alone 158 10

mod bench_args;

use std::time::Instant;

use image::RgbImage;
use rayon::prelude::*;
use tmqa_conditions::contract::PATCH_SIZE;
use tmqa_metric::patches::Patch;
use tmqa_metric::Timings;

fn main() {
    let mut args = bench_args::BenchArgs::parse();
    let mode = args.next::<String>("mode: alone or workers", "alone".into());
    let patches: u32 = args.next("patch count", 158);
    let calls: usize = args.next("call count", 10);
    let metric = args.metric;

    // A strip of patches side by side, every pixel different, so nothing is constant.
    let image = RgbImage::from_fn(PATCH_SIZE * patches, PATCH_SIZE, |x, y| {
        image::Rgb([
            (x * 7 % 256) as u8,
            (y * 13 % 256) as u8,
            ((x ^ y) % 256) as u8,
        ])
    });
    let positions: Vec<Patch> = (0..patches)
        .map(|i| Patch {
            x: PATCH_SIZE * i,
            y: 0,
            coverage: 1.0,
        })
        .collect();
    let forward = || {
        metric
            .features(&image, &positions, &mut Timings::default())
            .expect("features");
    };
    let cores = rayon::current_num_threads();
    let (callers, seconds) = match mode.as_str() {
        "alone" => {
            forward();
            let start = Instant::now();
            (0..calls).for_each(|_| forward());
            (1, start.elapsed().as_secs_f64())
        }
        "workers" => {
            // Every worker's first run makes its session; those are not timed.
            rayon::broadcast(|_| forward());
            let start = Instant::now();
            (0..calls * cores).into_par_iter().for_each(|_| forward());
            (cores, start.elapsed().as_secs_f64())
        }
        other => panic!("mode {other:?}: alone or workers"),
    };
    let forwards = callers * calls * patches as usize;
    println!(
        "{{\"what\": \"tmqa {} {mode}\", \"callers\": {callers}, \"forwards\": {forwards}, \"seconds\": {seconds:.4}, \"forwards_per_s\": {:.1}}}",
        metric.backend_name(),
        forwards as f64 / seconds
    );
}
