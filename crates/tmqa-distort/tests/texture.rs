//! Texture distortions against Pillow (committed vectors from bench/texture_compare.py):
//! the Lanczos resize bit for bit, the JPEG within 40 dB and 5% in size; and the JPEG
//! settings themselves (IJG tables scaled by quality, 4:2:0).

use image::{RgbImage, RgbaImage};
use tmqa_distort::texture::{decode_jpeg, encode_jpeg, resize_lanczos, rgba_to_rgb};
use tmqa_distort::{JpegQuality, TextureSize};

/// The test image of bench/texture_compare.py (`test_image`), as RGBA.
fn test_image() -> RgbaImage {
    RgbaImage::from_fn(97, 83, |x, y| {
        image::Rgba([
            ((x * 7 + y * 3) % 256) as u8,
            (((x ^ y) * 5) % 256) as u8,
            ((x * y) % 256) as u8,
            255,
        ])
    })
}

fn data(name: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

fn psnr(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let mse = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.as_raw().len() as f64;
    10.0 * (255.0f64 * 255.0 / mse).log10()
}

#[test]
fn resize_is_pillows_lanczos_bit_for_bit() {
    // Shrinking both ways, shrinking one way and enlarging the other, and one pass only.
    for (w, h) in [(40, 40), (30, 60), (97, 40)] {
        let ours = resize_lanczos(&rgba_to_rgb(&test_image()), w, h);
        assert_eq!(
            ours.as_raw(),
            &data(&format!("pillow_lanczos_{w}x{h}.rgb")),
            "{w} x {h}"
        );
    }
}

#[test]
fn enlarging_keeps_a_constant_image_constant() {
    let grey = RgbaImage::from_pixel(13, 7, image::Rgba([77, 128, 200, 255]));
    let up = resize_lanczos(&rgba_to_rgb(&grey), 50, 50);
    assert_eq!(up.dimensions(), (50, 50));
    assert!(up.pixels().all(|p| p.0 == [77, 128, 200]));
}

#[test]
fn jpeg_matches_pillows_within_40_db_and_5_percent() {
    let rgb = rgba_to_rgb(&test_image());
    for q in [90u8, 75, 25, 10] {
        let ours = encode_jpeg(&rgb, JpegQuality::new(q).unwrap()).unwrap();
        let pillow = data(&format!("pillow_q{q}.jpg"));
        let decode = |b: &[u8]| image::load_from_memory(b).unwrap().into_rgb8();
        let p = psnr(&decode(&ours), &decode(&pillow));
        let size = (ours.len() as f64 - pillow.len() as f64).abs() / pillow.len() as f64;
        eprintln!(
            "q {q}: {} bytes vs Pillow {} ({}), PSNR {p:.1} dB",
            ours.len(),
            pillow.len(),
            if ours == pillow {
                "identical"
            } else {
                "differ"
            }
        );
        assert!(p >= 40.0, "q {q}: {p} dB");
        assert!(
            size <= 0.05,
            "q {q}: {} vs {} bytes",
            ours.len(),
            pillow.len()
        );
    }
}

/// The marker segments of a JPEG: (marker, payload).
fn segments(jpeg: &[u8]) -> Vec<(u8, &[u8])> {
    let mut out = Vec::new();
    let mut i = 2;
    while i + 4 <= jpeg.len() && jpeg[i] == 0xFF {
        let marker = jpeg[i + 1];
        let len = u16::from_be_bytes([jpeg[i + 2], jpeg[i + 3]]) as usize;
        out.push((marker, &jpeg[i + 4..i + 2 + len]));
        if marker == 0xDA {
            break;
        }
        i += 2 + len;
    }
    out
}

#[test]
fn jpeg_is_baseline_420_with_ijg_scaled_tables() {
    let rgb = rgba_to_rgb(&test_image());
    let jpeg = encode_jpeg(&rgb, JpegQuality::new(50).unwrap()).unwrap();
    let segs = segments(&jpeg);
    let (_, sof) = segs
        .iter()
        .find(|(m, _)| *m == 0xC0)
        .expect("baseline SOF0");
    assert_eq!(sof[5], 3, "three components");
    assert_eq!(
        [sof[7], sof[10], sof[13]],
        [0x22, 0x11, 0x11],
        "4:2:0: luma 2x2, chroma 1x1"
    );
    // At quality 50 the IJG scaling leaves the standard tables (Annex K) as they are.
    let (_, dqt) = segs.iter().find(|(m, _)| *m == 0xDB).unwrap();
    assert_eq!(
        &dqt[1..5],
        &[16, 11, 12, 14],
        "standard luminance table in zigzag order"
    );
    let q90 = encode_jpeg(&rgb, JpegQuality::new(90).unwrap()).unwrap();
    let (_, dqt90) = segments(&q90)
        .into_iter()
        .find(|(m, _)| *m == 0xDB)
        .unwrap();
    // quality 90: scale 20%, (16 * 20 + 50) / 100 = 3
    assert_eq!(dqt90[1], 3);
    assert!(q90.len() > jpeg.len());
}

#[test]
fn bad_texture_parameters_are_refused() {
    assert!(TextureSize::new(0)
        .unwrap_err()
        .to_string()
        .contains("texture size"));
    assert!(JpegQuality::new(0).is_err());
    assert!(JpegQuality::new(101).is_err());
}

#[test]
fn jpeg_decoding_round_trips_through_libjpeg() {
    let rgb = rgba_to_rgb(&test_image());
    let jpeg = encode_jpeg(&rgb, JpegQuality::new(90).unwrap()).unwrap();
    let decoded = decode_jpeg(&jpeg).unwrap();
    assert_eq!(decoded.dimensions(), rgb.dimensions());
    // The image crate's own decoder differs only by its rounding.
    assert!(
        psnr(
            &decoded,
            &image::load_from_memory(&jpeg).unwrap().into_rgb8()
        ) > 40.0
    );
    assert!(decode_jpeg(b"not a jpeg").is_err());
}
