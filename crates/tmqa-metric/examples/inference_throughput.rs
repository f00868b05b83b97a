//! Inference throughput of the embedded model on one backend, for `bench/score_bench.sh`
//! (which runs onnxruntime-python on the same graphs and prints the ratio).
//!
//! A "pair" is what scoring one patch of an uncached stimulus costs: features of the
//! reference patch, features of the distorted patch, and the head on the two.
//!
//! cargo run --release -p tmqa-metric --example inference_throughput -- ort 64 5

mod bench_args;

use std::time::Instant;

use image::RgbImage;
use tmqa_metric::patches::Patch;
use tmqa_metric::Timings;

fn main() {
    let mut args = bench_args::BenchArgs::parse();
    let pairs: u32 = args.next("pair count", 64);
    let repeats: u32 = args.next("repeat count", 5);
    let metric = args.metric;

    // Deterministic patches side by side: a smooth pattern and a noisy copy of it.
    let mut state = 1u32;
    let mut noise = move || {
        state = state.wrapping_mul(1664525).wrapping_add(1013904223);
        (state >> 24) as i32 - 128
    };
    let reference = RgbImage::from_fn(64 * pairs, 64, |x, y| {
        image::Rgb([(x % 256) as u8, (y * 4 % 256) as u8, ((x + y) % 256) as u8])
    });
    let distorted = RgbImage::from_fn(64 * pairs, 64, |x, y| {
        image::Rgb(
            reference
                .get_pixel(x, y)
                .0
                .map(|v| (v as i32 + noise() / 8).clamp(0, 255) as u8),
        )
    });
    let patches: Vec<Patch> = (0..pairs)
        .map(|i| Patch {
            x: 64 * i,
            y: 0,
            coverage: 1.0,
        })
        .collect();

    // Best of the repeats, of the backend calls alone (what onnxruntime-python is timed on)
    // and of the whole, which adds cutting the patches out of the images.
    let (mut best, mut best_with_patches) = (f64::MAX, f64::MAX);
    for _ in 0..repeats {
        let mut timings = Timings::default();
        let start = Instant::now();
        let r = metric
            .features(&reference, &patches, &mut timings)
            .expect("features");
        let d = metric
            .features(&distorted, &patches, &mut timings)
            .expect("features");
        metric.distances(&r, &d, &mut timings).expect("head");
        best_with_patches = best_with_patches.min(start.elapsed().as_secs_f64());
        best = best.min(timings.inference_s);
    }
    println!(
        "{{\"backend\": \"{}\", \"pairs\": {pairs}, \"repeats\": {repeats}, \"best_s\": {best:.6}, \"pairs_per_s\": {:.1}, \"with_patch_cutting_pairs_per_s\": {:.1}}}",
        metric.backend_name(),
        pairs as f64 / best,
        pairs as f64 / best_with_patches
    );
}
