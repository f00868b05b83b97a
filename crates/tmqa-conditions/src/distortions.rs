//! The distortions (paper section 3.3): what each parameter may be, the Draco encoder's
//! setting, and the paper's grid of levels.

use std::ops::RangeInclusive;

/// Draco's compression level for every stimulus (`draco_encoder -cl 7`, its default, which
/// the authors' sizes come from).
pub const DRACO_COMPRESSION_LEVEL: u32 = 7;
/// Quantization bits Draco accepts for an attribute.
pub const QUANTIZATION_BITS: RangeInclusive<u32> = 1..=30;
/// Simplification levels `L1..L10`: level k keeps F0 - k (F0 - F10) / 10 of a source's F0
/// faces, F10 being [`FACES_AT_LAST_LEVEL`].
pub const LEVELS_OF_DETAIL: RangeInclusive<u8> = 1..=10;
pub const FACES_AT_LAST_LEVEL: usize = 2000;
/// The side of a resampled (square) texture, in pixels.
pub const TEXTURE_SIZE: RangeInclusive<u32> = 1..=16384;
/// JPEG quality on libjpeg's scale.
pub const JPEG_QUALITY: RangeInclusive<u8> = 1..=100;

/// The paper's grid: 10 x 5 x 5 x 5 x 5 = 6250 stimuli per source. Simplification levels,
/// position and texture-coordinate quantization bits, texture sides, JPEG qualities.
pub const GRID_LOD: [u8; 10] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10];
pub const GRID_QP: [u32; 5] = [7, 8, 9, 10, 11];
pub const GRID_QT: [u32; 5] = [6, 7, 8, 9, 10];
pub const GRID_TS: [u32; 5] = [2048, 1440, 1024, 712, 512];
pub const GRID_TQ: [u8; 5] = [90, 75, 50, 25, 10];

/// `levels` joined by `separator`, for help texts: `list(&GRID_QP, ",")` is `7,8,9,10,11`.
pub fn list<T: std::fmt::Display>(levels: &[T], separator: &str) -> String {
    levels
        .iter()
        .map(T::to_string)
        .collect::<Vec<_>>()
        .join(separator)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{conditions, numbers};

    fn range(value: &serde_json::Value) -> (f64, f64) {
        let bounds = numbers(value);
        (bounds[0], bounds[1])
    }

    fn bounds<T: Copy + Into<f64>>(range: RangeInclusive<T>) -> (f64, f64) {
        ((*range.start()).into(), (*range.end()).into())
    }

    fn floats<T: Copy + Into<f64>>(levels: &[T]) -> Vec<f64> {
        levels.iter().map(|&v| v.into()).collect()
    }

    #[test]
    fn constants_equal_the_conditions_file() {
        let c = conditions();
        let d = &c["distortions"];
        assert_eq!(
            d["draco_compression_level"].as_u64(),
            Some(DRACO_COMPRESSION_LEVEL as u64)
        );
        assert_eq!(range(&d["quantization_bits"]), bounds(QUANTIZATION_BITS));
        assert_eq!(range(&d["levels_of_detail"]), bounds(LEVELS_OF_DETAIL));
        assert_eq!(
            d["faces_at_last_level"].as_u64(),
            Some(FACES_AT_LAST_LEVEL as u64)
        );
        assert_eq!(range(&d["texture_size"]), bounds(TEXTURE_SIZE));
        assert_eq!(range(&d["jpeg_quality"]), bounds(JPEG_QUALITY));

        let g = &c["grid"];
        assert_eq!(numbers(&g["lod"]), floats(&GRID_LOD));
        assert_eq!(numbers(&g["qp"]), floats(&GRID_QP));
        assert_eq!(numbers(&g["qt"]), floats(&GRID_QT));
        assert_eq!(numbers(&g["ts"]), floats(&GRID_TS));
        assert_eq!(numbers(&g["tq"]), floats(&GRID_TQ));
    }

    #[test]
    fn the_grid_lies_within_the_ranges() {
        assert!(GRID_LOD.iter().all(|l| LEVELS_OF_DETAIL.contains(l)));
        assert_eq!(GRID_LOD.len(), LEVELS_OF_DETAIL.len());
        assert!(GRID_QP
            .iter()
            .chain(&GRID_QT)
            .all(|b| QUANTIZATION_BITS.contains(b)));
        assert!(GRID_TS.iter().all(|s| TEXTURE_SIZE.contains(s)));
        assert!(GRID_TQ.iter().all(|q| JPEG_QUALITY.contains(q)));
        assert_eq!(list(&GRID_QP, ","), "7,8,9,10,11");
    }
}
