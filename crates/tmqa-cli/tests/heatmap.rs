//! `tmqa score --heatmap`: on a pebble distorted on one half only (noise on the vertices of
//! x > 0, which the main view shows on the right), the map's hot region is in that half; the
//! legend's end colours are the map's extreme colours; the map reaches the silhouette; the
//! panel, the overlay and the .npy are written where asked, parent folders made, and named in
//! --json.

mod common;

use std::path::Path;

use common::{printed_json, tmqa, write_textured};
use tmqa_mesh::procedural::textured_pebble;

/// The .npy `tmqa` writes: (height, width, values).
fn read_npy(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    let shape = header.split("'shape': (").nth(1).unwrap();
    let dims: Vec<usize> = shape
        .split(')')
        .next()
        .unwrap()
        .split(',')
        .filter_map(|d| d.trim().parse().ok())
        .collect();
    let values = bytes[10 + len..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (dims[0], dims[1], values)
}

#[test]
fn the_hot_region_is_the_distorted_half_and_the_legend_ends_are_the_maps_extremes() {
    let dir = tempfile::tempdir().unwrap();
    let source = textured_pebble(96, 48, 256);
    let reference = write_textured(&source, dir.path(), "reference");
    let mut distorted = source.clone();
    for (i, p) in distorted.positions.iter_mut().enumerate() {
        if p.x > 0.05 {
            // Deterministic bumps, as strong as a coarse quantization.
            let n = ((i as f32 * 12.9898).sin() * 43758.547).fract() - 0.5;
            *p *= 1.0 + 0.08 * n;
        }
    }
    distorted.compute_smooth_normals();
    let distorted = write_textured(&distorted, dir.path(), "half");
    let (overlay, panel, npy) = (
        dir.path().join("a/b/overlay.png"),
        dir.path().join("c/panel.png"),
        dir.path().join("c/map.npy"),
    );
    let json = printed_json(&tmqa(&[
        "score",
        "--json",
        reference.to_str().unwrap(),
        distorted.to_str().unwrap(),
        "--heatmap",
        overlay.to_str().unwrap(),
        "--heatmap-panel",
        panel.to_str().unwrap(),
        "--heatmap-npy",
        npy.to_str().unwrap(),
    ]));
    assert!(json["score"].as_f64().unwrap() > 0.0);
    assert_eq!(json["heatmap"]["panel"].as_str(), panel.to_str());
    assert_eq!(json["heatmap"]["npy"].as_str(), npy.to_str());
    assert!(overlay.is_file() && panel.is_file());

    let (h, w, values) = read_npy(&npy);
    let object: Vec<(usize, f32)> = values
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| !v.is_nan())
        .collect();
    let (xs, ys): (Vec<usize>, Vec<usize>) = object.iter().map(|(i, _)| (i % w, i / w)).unzip();
    let centre = (xs.iter().min().unwrap() + xs.iter().max().unwrap()) / 2;
    let (hot, high) = object
        .iter()
        .fold((0, f32::MIN), |b, &(i, v)| if v > b.1 { (i, v) } else { b });
    assert!(
        hot % w > centre,
        "hottest pixel at x {} left of the centre {centre}",
        hot % w
    );
    let mean = |right: bool| {
        let side: Vec<f32> = object
            .iter()
            .filter(|(i, _)| (i % w > centre) == right)
            .map(|p| p.1)
            .collect();
        side.iter().sum::<f32>() / side.len() as f32
    };
    assert!(
        mean(true) > 3.0 * mean(false),
        "right {} left {}",
        mean(true),
        mean(false)
    );
    let low = object.iter().map(|p| p.1).fold(f32::MAX, f32::min);
    let near = |key: &str, v: f32| (json["heatmap"][key].as_f64().unwrap() - v as f64).abs() < 1e-6;
    assert!(
        near("high", high) && near("low", low),
        "{}",
        json["heatmap"]
    );
    // The map covers the silhouette: many object pixels lie in none of the score's patches
    // (coverage >= 0.65), and the map has a value there.
    let kept: Vec<(usize, usize)> = json["views"][0]["patches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["x"].as_u64().unwrap() as usize,
                p["y"].as_u64().unwrap() as usize,
            )
        })
        .collect();
    let outside = xs
        .iter()
        .zip(&ys)
        .filter(|&(&x, &y)| {
            !kept
                .iter()
                .any(|&(px, py)| (px..px + 64).contains(&x) && (py..py + 64).contains(&y))
        })
        .count();
    assert!(
        outside > object.len() / 200,
        "{outside} of {} object pixels outside the patches",
        object.len()
    );

    // The legend: the bar's first and last colours are the map tile's darkest and brightest.
    let image = image::open(&panel).unwrap().to_rgb8();
    let (pw, ph) = image.dimensions();
    let tile = pw / 3;
    // Tiles are halved from 1280 pixels wide.
    let step = if w >= 1280 { 2 } else { 1 };
    assert_eq!(tile as usize, w / step);
    let map_h = (h / step) as u32;
    let row = map_h + (ph - map_h) / 2;
    let bar: Vec<image::Rgb<u8>> = (0..pw)
        .map(|x| *image.get_pixel(x, row))
        .filter(|p| p.0 != [255, 255, 255] && p.0 != [40, 40, 40])
        .collect();
    let luma = |p: &image::Rgb<u8>| 2126 * p[0] as u32 + 7152 * p[1] as u32 + 722 * p[2] as u32;
    let tile_pixels: Vec<image::Rgb<u8>> = (0..map_h)
        .flat_map(|y| (2 * tile..3 * tile).map(move |x| (x, y)))
        .map(|(x, y)| *image.get_pixel(x, y))
        .filter(|p| p.0 != [255, 255, 255])
        .collect();
    let darkest = tile_pixels.iter().min_by_key(|p| luma(p)).unwrap();
    let brightest = tile_pixels.iter().max_by_key(|p| luma(p)).unwrap();
    let close = |a: &image::Rgb<u8>, b: &image::Rgb<u8>| (0..3).all(|c| a[c].abs_diff(b[c]) <= 8);
    assert!(close(&bar[0], darkest), "{:?} vs {darkest:?}", bar[0]);
    assert!(
        close(bar.last().unwrap(), brightest),
        "{:?} vs {brightest:?}",
        bar.last()
    );
    assert_ne!(bar[0], *bar.last().unwrap());
}
