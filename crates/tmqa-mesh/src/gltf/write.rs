//! Writing a stimulus as one binary glTF whose payload is its real compressed data: one
//! triangle primitive stored as a Draco bitstream (`KHR_draco_mesh_compression`) and its base
//! colour texture embedded as the encoded file's bytes (JPEG or PNG, not re-encoded), so
//! that the file's size is what a pipeline would ship.
//!
//! The Draco stream holds texture coordinates in tmqa's (OBJ's) convention, origin at the
//! image's bottom-left; glTF's is the top-left. Rewriting them would change the bitstream
//! (and its size), so the texture carries a `KHR_texture_transform` that is exactly
//! v' = 1 - v (offset (0, 1), scale (1, -1)); it is required, so that a viewer without it
//! refuses the file rather than shows the texture upside down.

use serde_json::json;

use super::DRACO_EXTENSION;
use crate::procedural::glb;

/// A Draco-compressed triangle primitive, as its decoder returns it.
#[derive(Clone, Copy, Debug)]
pub struct DracoPrimitive<'a> {
    pub bitstream: &'a [u8],
    /// The Draco unique ids of the position, texture coordinate and colour attributes.
    pub position_id: u32,
    pub uv_id: Option<u32>,
    pub colour_id: Option<u32>,
    /// Points and triangles the decoder returns (the accessors' counts).
    pub points: usize,
    pub triangles: usize,
    /// Bounds of the decoded positions (glTF requires POSITION's min and max).
    pub position_min: [f32; 3],
    pub position_max: [f32; 3],
}

/// An encoded image and its MIME type (`image/jpeg` or `image/png`).
#[derive(Clone, Copy, Debug)]
pub struct EncodedImage<'a> {
    pub bytes: &'a [u8],
    pub mime_type: &'a str,
}

/// The GLB of one primitive with one material: `base_colour` (linear RGB) and, when given,
/// the texture (which then replaces the colour, as in tmqa's Lambertian model: the factor
/// is written as white).
pub fn draco_glb(
    primitive: &DracoPrimitive,
    base_colour: [f32; 3],
    texture: Option<EncodedImage>,
    generator: &str,
) -> Vec<u8> {
    const TEXTURE_TRANSFORM: &str = "KHR_texture_transform";
    let mut bin = primitive.bitstream.to_vec();
    let mut views = vec![json!({"buffer": 0, "byteOffset": 0, "byteLength": bin.len()})];
    let mut attributes = json!({"POSITION": 0});
    let mut draco_attributes = json!({"POSITION": primitive.position_id});
    let mut accessors = vec![
        json!({"componentType": 5126, "count": primitive.points, "type": "VEC3",
            "min": primitive.position_min, "max": primitive.position_max}),
        json!({"componentType": 5125, "count": 3 * primitive.triangles, "type": "SCALAR"}),
    ];
    if let Some(uv_id) = primitive.uv_id {
        accessors.push(json!({"componentType": 5126, "count": primitive.points, "type": "VEC2"}));
        attributes["TEXCOORD_0"] = json!(2);
        draco_attributes["TEXCOORD_0"] = json!(uv_id);
    }
    if let Some(colour_id) = primitive.colour_id {
        // Linear RGB, as the mesh model and glTF's COLOR_0 both define it.
        attributes["COLOR_0"] = json!(accessors.len());
        accessors.push(json!({"componentType": 5126, "count": primitive.points, "type": "VEC3"}));
        draco_attributes["COLOR_0"] = json!(colour_id);
    }
    let mut extensions = vec![DRACO_EXTENSION];
    let mut gltf = json!({
        "asset": {"version": "2.0", "generator": generator},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": attributes,
            "indices": 1,
            "material": 0,
            "mode": 4,
            "extensions": {DRACO_EXTENSION: {"bufferView": 0, "attributes": draco_attributes}}
        }]}],
        "materials": [{"pbrMetallicRoughness": {
            "baseColorFactor": [base_colour[0], base_colour[1], base_colour[2], 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0
        }}],
    });
    if let Some(image) = texture.filter(|_| primitive.uv_id.is_some()) {
        bin.resize(bin.len().next_multiple_of(4), 0);
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": image.bytes.len()}));
        bin.extend_from_slice(image.bytes);
        let pbr = &mut gltf["materials"][0]["pbrMetallicRoughness"];
        pbr["baseColorFactor"] = json!([1.0, 1.0, 1.0, 1.0]);
        pbr["baseColorTexture"] = json!({"index": 0, "extensions": {TEXTURE_TRANSFORM:
            {"offset": [0.0, 1.0], "scale": [1.0, -1.0]}}});
        gltf["textures"] = json!([{"source": 0, "sampler": 0}]);
        // Repeat wrapping and trilinear filtering, as tmqa renders (glTF's defaults made explicit).
        gltf["samplers"] =
            json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}]);
        gltf["images"] = json!([{"bufferView": 1, "mimeType": image.mime_type}]);
        extensions.push(TEXTURE_TRANSFORM);
    }
    gltf["accessors"] = json!(accessors);
    gltf["bufferViews"] = json!(views);
    gltf["buffers"] = json!([{"byteLength": bin.len()}]);
    gltf["extensionsUsed"] = json!(extensions);
    gltf["extensionsRequired"] = json!(extensions);
    glb(
        &serde_json::to_vec(&gltf).expect("JSON of plain values"),
        &bin,
    )
}
