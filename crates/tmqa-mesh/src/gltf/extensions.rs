//! Which glTF extensions a file may use, and the base colour texture's UV mapping
//! (`texCoord` and `KHR_texture_transform`).
//!
//! An extension in `extensionsUsed` either is read here, or only changes shading that a
//! stimulus does not show (material extensions other than the base colour's mapping, lights,
//! metadata: a note), or may change the geometry or the texture mapping: an error naming
//! it, because ignoring it would score a different object than the file describes.

use ::gltf::json::Value;

pub(super) const QUANTIZATION: &str = "KHR_mesh_quantization";
const TEXTURE_TRANSFORM: &str = "KHR_texture_transform";
/// Textures whose image is a WebP file, or a KTX2 file with Basis Universal data, named in
/// the extension's own `source`.
const WEBP: &str = "EXT_texture_webp";
const BASISU: &str = "KHR_texture_basisu";

/// Extensions that change the geometry, the mapping or the texture's image and are read by
/// this loader.
const READ: [&str; 7] = [
    super::DRACO_EXTENSION,
    QUANTIZATION,
    super::meshopt::EXTENSIONS[0],
    super::meshopt::EXTENSIONS[1],
    TEXTURE_TRANSFORM,
    WEBP,
    BASISU,
];

/// Extensions that change neither the triangles nor how the base colour texture maps on them.
fn changes_shading_only(name: &str) -> bool {
    let exact = [
        "KHR_lights_punctual",
        "KHR_xmp_json_ld",
        "EXT_lights_image_based",
    ];
    // KHR_materials_pbrSpecularGlossiness replaces the base colour with a diffuse texture;
    // files that use it keep a metallic-roughness fallback, which is what is read.
    name.starts_with("KHR_materials_") || exact.contains(&name)
}

/// Checks `extensionsUsed` (and `extensionsRequired`); returns one note per extension that
/// is ignored because it only changes shading.
pub(super) fn check_used(gltf: &::gltf::Gltf) -> Result<Vec<String>, String> {
    let mut notes = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for name in gltf.extensions_used().chain(gltf.extensions_required()) {
        if READ.contains(&name) || !seen.insert(name) {
            continue;
        }
        if changes_shading_only(name) {
            notes.push(format!("{name} is ignored: it changes shading only, not the geometry or the base colour texture's mapping"));
        } else {
            return Err(format!("uses the extension {name}, which is not supported and may change the geometry or the texture mapping"));
        }
    }
    Ok(notes)
}

/// Whether a texture names its image in an extension read here (EXT_texture_webp,
/// KHR_texture_basisu), in which case its core `source` is an optional fallback.
pub(super) fn has_extension_image(texture: &::gltf::json::Texture) -> bool {
    texture
        .extensions
        .as_ref()
        .is_some_and(|e| e.others.contains_key(WEBP) || e.others.contains_key(BASISU))
}

/// The image a texture shows: the one its EXT_texture_webp or KHR_texture_basisu names
/// (both extensions' specifications: a client that reads the format uses it instead of the
/// fallback `source`), else its core `source`.
pub(super) fn texture_image<'a>(
    gltf: &'a ::gltf::Gltf,
    texture: &::gltf::Texture,
) -> Result<::gltf::Image<'a>, String> {
    let extension = [WEBP, BASISU]
        .into_iter()
        .find_map(|name| texture.extension_value(name).map(|value| (name, value)));
    let index = match extension {
        Some((name, value)) => value
            .get("source")
            .and_then(Value::as_u64)
            .ok_or_else(|| format!("texture {}: {name} has no source", texture.index()))?
            as usize,
        None => gltf.document.as_json().textures[texture.index()]
            .source
            .value(),
    };
    gltf.images().nth(index).ok_or_else(|| {
        format!(
            "texture {} refers to image {index}, which does not exist ({} images)",
            texture.index(),
            gltf.images().len()
        )
    })
}

/// How a material maps its base colour texture: which `TEXCOORD_n` set, and the texture
/// transform applied to it (in glTF's UV convention, before the flip to OBJ's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct UvMapping {
    pub set: u32,
    offset: [f64; 2],
    rotation: f64,
    scale: [f64; 2],
}

impl UvMapping {
    const IDENTITY: UvMapping = UvMapping {
        set: 0,
        offset: [0.0; 2],
        rotation: 0.0,
        scale: [1.0; 2],
    };

    /// A glTF UV mapped by `KHR_texture_transform`, uv' = T * R * S * uv with
    /// S = diag(scale), R = [[cos r, sin r], [-sin r, cos r]] and T the offset (the
    /// extension's matrices), then flipped to OBJ's convention (v = 1 - v'). Computed in f64
    /// and rounded once, so that a transform that is itself a flip (offset (0, 1), scale
    /// (1, -1), as tmqa's GLB stimuli carry) gives back the stored UV exactly.
    pub fn to_obj(self, uv: [f32; 2]) -> [f32; 2] {
        if self.offset == [0.0; 2] && self.rotation == 0.0 && self.scale == [1.0; 2] {
            return [uv[0], 1.0 - uv[1]];
        }
        let (u, v) = (
            f64::from(uv[0]) * self.scale[0],
            f64::from(uv[1]) * self.scale[1],
        );
        let (sin, cos) = self.rotation.sin_cos();
        [
            (cos * u + sin * v + self.offset[0]) as f32,
            (1.0 - (-sin * u + cos * v + self.offset[1])) as f32,
        ]
    }
}

/// The base colour texture's mapping of a material (set 0, untransformed without a texture).
pub(super) fn base_colour_mapping(material: ::gltf::Material) -> Result<UvMapping, String> {
    let Some(info) = material.pbr_metallic_roughness().base_color_texture() else {
        return Ok(UvMapping::IDENTITY);
    };
    let name = match material.index() {
        Some(i) => format!("material {i}"),
        None => "the default material".into(),
    };
    let mut mapping = UvMapping {
        set: info.tex_coord(),
        ..UvMapping::IDENTITY
    };
    let Some(transform) = info.extension_value(TEXTURE_TRANSFORM) else {
        return Ok(mapping);
    };
    let bad = |field: &str| {
        format!("{name}: the base colour texture's {TEXTURE_TRANSFORM} has an invalid {field}")
    };
    let pair = |field: &str, default: [f64; 2]| -> Result<[f64; 2], String> {
        match transform.get(field) {
            None => Ok(default),
            Some(Value::Array(a)) if a.len() == 2 => match (a[0].as_f64(), a[1].as_f64()) {
                (Some(x), Some(y)) if x.is_finite() && y.is_finite() => Ok([x, y]),
                _ => Err(bad(field)),
            },
            Some(_) => Err(bad(field)),
        }
    };
    mapping.offset = pair("offset", [0.0; 2])?;
    mapping.scale = pair("scale", [1.0; 2])?;
    mapping.rotation = match transform.get("rotation") {
        None => 0.0,
        Some(r) => r
            .as_f64()
            .filter(|r| r.is_finite())
            .ok_or_else(|| bad("rotation"))?,
    };
    if let Some(set) = transform.get("texCoord") {
        mapping.set = set
            .as_u64()
            .and_then(|s| u32::try_from(s).ok())
            .ok_or_else(|| bad("texCoord"))?;
    }
    Ok(mapping)
}
