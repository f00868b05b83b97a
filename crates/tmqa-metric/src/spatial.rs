//! Spatial information (ITU-T P.910) as VQEG's `siti-tools` computes it in legacy mode, and
//! the paper's colour variant with the silhouette removed (section 3.2).

use image::{GrayImage, Luma, RgbImage};

use crate::patches::ObjectMask;

/// BT.601 luma rounded to 8 bits, the grey plane SI is computed on.
pub fn luma(image: &RgbImage) -> GrayImage {
    GrayImage::from_fn(image.width(), image.height(), |x, y| {
        let [r, g, b] = image.get_pixel(x, y).0.map(u32::from);
        Luma([((299 * r + 587 * g + 114 * b + 500) / 1000) as u8])
    })
}

/// Gradient magnitude of the unnormalised 3 x 3 Sobel pair at every pixel whose window lies
/// inside the image (the border ring is dropped, as `siti-tools` crops `[1:-1, 1:-1]`),
/// row-major, (width - 2) x (height - 2).
fn sobel_magnitude(grey: &GrayImage) -> Vec<f64> {
    let (w, h) = (grey.width() as usize, grey.height() as usize);
    let v = |x: usize, y: usize| grey.as_raw()[y * w + x] as f64;
    let mut out = Vec::with_capacity(w.saturating_sub(2) * h.saturating_sub(2));
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            let gx = (v(x + 1, y - 1) + 2.0 * v(x + 1, y) + v(x + 1, y + 1))
                - (v(x - 1, y - 1) + 2.0 * v(x - 1, y) + v(x - 1, y + 1));
            let gy = (v(x - 1, y + 1) + 2.0 * v(x, y + 1) + v(x + 1, y + 1))
                - (v(x - 1, y - 1) + 2.0 * v(x, y - 1) + v(x + 1, y - 1));
            out.push(gx.hypot(gy));
        }
    }
    out
}

/// Population standard deviation, two-pass like NumPy.
fn std_dev(values: &[f64]) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
}

/// SI of a grey image: standard deviation of the Sobel gradient magnitude.
pub fn spatial_information(grey: &GrayImage) -> f64 {
    std_dev(&sobel_magnitude(grey))
}

/// SI with the silhouette removed: the gradient is zeroed wherever the Sobel window spans
/// both object and background in `mask`, so the outline (geometry, already in SI_geo) does
/// not count as colour detail; the rest is as [`spatial_information`].
pub fn spatial_information_without_silhouette(grey: &GrayImage, mask: &ObjectMask) -> f64 {
    assert_eq!(
        (grey.width(), grey.height()),
        (mask.width(), mask.height()),
        "mask and image of one render"
    );
    let mut magnitude = sobel_magnitude(grey);
    let w = grey.width() as usize;
    for (i, m) in magnitude.iter_mut().enumerate() {
        let (cx, cy) = ((i % (w - 2)) as u32 + 1, (i / (w - 2)) as u32 + 1);
        let centre = mask.is_object(cx, cy);
        let straddles =
            (cy - 1..=cy + 1).any(|y| (cx - 1..=cx + 1).any(|x| mask.is_object(x, y) != centre));
        if straddles {
            *m = 0.0;
        }
    }
    std_dev(&magnitude)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_image_has_no_spatial_information() {
        assert_eq!(
            spatial_information(&GrayImage::from_pixel(20, 10, Luma([77]))),
            0.0
        );
    }

    #[test]
    fn vertical_step_hand_computed() {
        // Columns 0..5 at 0, 5..10 at 100, 4 rows: interior 8 x 2 magnitudes are 400 at
        // x = 4 and 5 (|gx| = 4 * 100), 0 elsewhere: 4 of 16 values at 400, std = sqrt(0.25 *
        // 0.75) * 400.
        let grey = GrayImage::from_fn(10, 4, |x, _| Luma([if x < 5 { 0 } else { 100 }]));
        let expected = (0.25f64 * 0.75).sqrt() * 400.0;
        assert!((spatial_information(&grey) - expected).abs() < 1e-9);
    }

    #[test]
    fn silhouette_edges_do_not_count_as_colour() {
        // A flat object on a differently coloured background: all SI is silhouette.
        let mask = GrayImage::from_fn(30, 30, |x, y| {
            Luma([if (8..22).contains(&x) && (8..22).contains(&y) {
                255
            } else {
                0
            }])
        });
        let grey = GrayImage::from_fn(30, 30, |x, y| {
            Luma([if mask.get_pixel(x, y).0[0] > 0 {
                200
            } else {
                40
            }])
        });
        let mask = ObjectMask::from_gray(&mask);
        assert!(spatial_information(&grey) > 10.0);
        assert_eq!(spatial_information_without_silhouette(&grey, &mask), 0.0);
        // A texture edge inside the object still counts.
        let textured = GrayImage::from_fn(30, 30, |x, y| {
            Luma([if !mask.is_object(x, y) {
                40
            } else if x < 15 {
                200
            } else {
                120
            }])
        });
        assert!(spatial_information_without_silhouette(&textured, &mask) > 10.0);
    }

    #[test]
    fn luma_is_bt601() {
        let image = RgbImage::from_fn(3, 1, |x, _| {
            image::Rgb([[255, 0, 0], [0, 255, 0], [10, 20, 30]][x as usize])
        });
        assert_eq!(luma(&image).as_raw(), &vec![76, 150, 18]);
    }
}
