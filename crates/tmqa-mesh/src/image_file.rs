//! Decoding image files (textures, and the images `tmqa score --images` compares) with a
//! bound on their size read from the header before anything is allocated, and the checks a
//! decoder does not make: a JPEG cut short decodes "successfully" with its missing rows grey.

use std::io::Cursor;
use std::path::Path;

/// The largest texture read: 16384 x 16384 (1 GiB as RGBA), four times the largest texture of
/// any scan here (8192 x 8192). A header that claims more is refused before decoding.
pub const MAX_TEXTURE_PIXELS: u64 = 16384 * 16384;

/// Decodes `bytes` (the content of `path`; the format is taken from the content, so a PNG
/// named `.jpg` still loads) if its header declares at most `max_pixels` pixels.
pub fn decode_image(bytes: &[u8], max_pixels: u64) -> Result<image::DynamicImage, String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if bytes.starts_with(KTX2_MAGIC) {
        return decode_basis_ktx2(bytes, max_pixels);
    }
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    let format = reader.format().ok_or(
        "not an image in a format tmqa reads (PNG, JPEG, WebP or KTX2 with Basis Universal)",
    )?;
    let (width, height) = image::ImageReader::with_format(Cursor::new(bytes), format)
        .into_dimensions()
        .map_err(|e| e.to_string())?;
    let pixels = u64::from(width) * u64::from(height);
    if pixels > max_pixels {
        return Err(format!("the image is too large: {width} x {height} pixels, more than the {max_pixels} pixels tmqa reads"));
    }
    if pixels == 0 {
        return Err(format!("the image is {width} x {height} pixels: empty"));
    }
    if format == image::ImageFormat::Jpeg && !jpeg_is_complete(bytes) {
        return Err("the JPEG is truncated: its last scan has no end-of-image marker".into());
    }
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    // The decoded RGBA8 image plus the decoder's own buffers.
    limits.max_alloc = Some(pixels.saturating_mul(8).max(1 << 20));
    reader.limits(limits);
    reader.decode().map_err(|e| e.to_string())
}

/// The first 12 bytes of a KTX 2.0 file (its specification, section 3.1 "Identifier").
const KTX2_MAGIC: &[u8] = b"\xABKTX 20\xBB\r\n\x1A\n";

/// A KTX2 texture supercompressed with Basis Universal (ETC1S or UASTC, as
/// `KHR_texture_basisu` requires): its base level transcoded to RGBA8, the way a GPU's
/// decoder would show it (the finer levels are rebuilt by the renderer, as for any texture).
fn decode_basis_ktx2(bytes: &[u8], max_pixels: u64) -> Result<image::DynamicImage, String> {
    let not_basis =
        |e: basisu::Error| format!("not a KTX2 texture with Basis Universal data ({e:?})");
    let transcoder = basisu::Transcoder::new(bytes).map_err(not_basis)?;
    let (width, height) = transcoder.base_dimensions();
    let pixels = u64::from(width) * u64::from(height);
    if pixels > max_pixels {
        return Err(format!("the image is too large: {width} x {height} pixels, more than the {max_pixels} pixels tmqa reads"));
    }
    if pixels == 0 {
        return Err(format!("the image is {width} x {height} pixels: empty"));
    }
    let rgba = transcoder
        .transcode(0, basisu::TargetFormat::Rgba32, basisu::DecodeFlags::NONE)
        .map_err(|e| format!("the KTX2 texture cannot be transcoded ({e:?})"))?;
    image::RgbaImage::from_raw(width, height, rgba)
        .map(image::DynamicImage::ImageRgba8)
        .ok_or_else(|| "the KTX2 transcoder returned fewer pixels than the image has".into())
}

/// Reads and decodes an image file, naming no path in the message (the caller does).
pub fn read_image(path: &Path, max_pixels: u64) -> Result<image::DynamicImage, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    decode_image(&bytes, max_pixels)
}

/// Whether a JPEG's last scan is followed by an end-of-image marker. Entropy-coded data
/// never contains 0xFF followed by 0xDA (start of scan) or 0xD9 (end of image), so the last
/// EOI must come after the last SOS; a thumbnail's EOI near the start does not count.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let last_marker = |code: u8| bytes.windows(2).rposition(|w| w == [0xFF, code]);
    match (last_marker(0xDA), last_marker(0xD9)) {
        (Some(scan), Some(end)) => end > scan,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg() -> Vec<u8> {
        let image = image::RgbImage::from_fn(32, 32, |x, y| {
            image::Rgb([(x * 8) as u8, (y * 8) as u8, 100])
        });
        let mut bytes = Vec::new();
        image
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Jpeg)
            .unwrap();
        bytes
    }

    #[test]
    fn a_whole_jpeg_decodes_and_a_truncated_one_is_refused() {
        let bytes = jpeg();
        assert_eq!(
            decode_image(&bytes, MAX_TEXTURE_PIXELS).unwrap().width(),
            32
        );
        let cut = &bytes[..bytes.len() - 40];
        assert!(decode_image(cut, MAX_TEXTURE_PIXELS)
            .unwrap_err()
            .contains("truncated"));
    }

    #[test]
    fn an_image_larger_than_the_bound_is_refused_from_its_header() {
        let bytes = jpeg();
        let message = decode_image(&bytes, 32 * 31).unwrap_err();
        assert!(message.contains("too large: 32 x 32"), "{message}");
    }
}
