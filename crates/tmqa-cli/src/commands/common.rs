//! Helpers every command shares: loading meshes, writing images.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use anyhow::Context;
use tmqa_mesh::{LoadOptions, Mesh, MissingTexture};

/// The name that stands for the built-in procedural model (no file needed).
pub const BUILTIN_PEBBLE: &str = "builtin:pebble";

/// Loads a source or stimulus mesh; `use_kd` renders materials whose texture is missing with
/// their `Kd` colour instead of failing. [`BUILTIN_PEBBLE`] gives the built-in model.
pub fn load_mesh(path: &Path, use_kd: bool) -> anyhow::Result<Mesh> {
    if path == Path::new(BUILTIN_PEBBLE) {
        return Ok(tmqa_mesh::procedural::builtin_pebble());
    }
    let options = LoadOptions {
        missing_texture: if use_kd {
            MissingTexture::UseKd
        } else {
            MissingTexture::Error
        },
    };
    Ok(tmqa_mesh::load_mesh(path, options)?)
}

/// Writes an 8-bit RGB PNG through a temporary file.
pub fn write_png(path: &Path, image: &image::RgbImage) -> anyhow::Result<()> {
    let mut bytes = Vec::new();
    image
        .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)
        .with_context(|| format!("encoding {}", path.display()))?;
    tmqa_mesh::atomic_write_bytes(path, &bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// `dir/stem<suffix>.ext` for an output path `dir/stem.ext`.
pub fn with_suffix(path: &Path, suffix: &str, ext: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!("{stem}{suffix}.{ext}"))
}
