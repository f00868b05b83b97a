//! glTF input on a file made here: node transforms, V flip, base colour texture, welding.

use std::path::Path;

use glam::{Vec2, Vec3};
use tmqa_mesh::{load_mesh, LoadOptions};

/// A unit quad (two triangles, four vertices) in a child node scaled by 2 under a parent
/// translated by (1, 2, 3), with a base colour texture `quad.png` and factor.
fn write_quad_gltf(dir: &Path) -> std::path::PathBuf {
    let positions: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let uvs: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let indices: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin = Vec::new();
    positions
        .iter()
        .flatten()
        .for_each(|v| bin.extend(v.to_le_bytes()));
    uvs.iter()
        .flatten()
        .for_each(|v| bin.extend(v.to_le_bytes()));
    indices.iter().for_each(|v| bin.extend(v.to_le_bytes()));
    std::fs::write(dir.join("quad data.bin"), &bin).unwrap();
    image::RgbaImage::from_pixel(4, 2, image::Rgba([10, 200, 30, 255]))
        .save(dir.join("quad.png"))
        .unwrap();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"translation": [1, 2, 3], "children": [1]}}, {{"scale": [2, 2, 2], "mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}}]}}],
  "materials": [{{"name": "paint", "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 1, 1], "baseColorTexture": {{"index": 0}}}}}}],
  "textures": [{{"source": 0}}],
  "images": [{{"uri": "quad.png"}}],
  "buffers": [{{"uri": "quad%20data.bin", "byteLength": {len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ]
}}"#,
        len = bin.len()
    );
    let path = dir.join("quad.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn gltf_applies_node_transforms_flips_v_and_loads_the_base_colour() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = load_mesh(&write_quad_gltf(dir.path()), LoadOptions::default()).unwrap();
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(mesh.positions.len(), 4);
    assert_eq!(
        mesh.positions[2],
        Vec3::new(3.0, 4.0, 3.0),
        "scale 2 then translate (1, 2, 3)"
    );
    // glTF's v = 1 at the bottom row becomes OBJ's v = 0.
    assert_eq!(
        mesh.uvs[mesh.triangles[0].uv[0] as usize],
        Vec2::new(0.0, 0.0)
    );
    assert_eq!(
        mesh.uvs[mesh.triangles[0].uv[2] as usize],
        Vec2::new(1.0, 1.0)
    );
    let material = &mesh.materials[0];
    assert_eq!(
        (material.name.as_str(), material.diffuse),
        ("paint", [0.5, 0.25, 1.0])
    );
    assert_eq!(
        material.texture.as_ref().unwrap().image.dimensions(),
        (4, 2)
    );
    assert_eq!(mesh.normals.len(), 4);
    assert!(mesh.validate().is_ok());
}

#[test]
fn a_missing_gltf_texture_is_an_error_naming_it_unless_kd_is_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_quad_gltf(dir.path());
    std::fs::remove_file(dir.path().join("quad.png")).unwrap();
    let err = load_mesh(&path, LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("quad.png") && err.contains("paint"), "{err}");
    let options = LoadOptions {
        missing_texture: tmqa_mesh::MissingTexture::UseKd,
    };
    assert!(load_mesh(&path, options).unwrap().materials[0]
        .texture
        .is_none());
}

#[test]
fn unknown_formats_and_broken_gltf_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("mesh.ply");
    std::fs::write(&ply, "ply\n").unwrap();
    assert!(load_mesh(&ply, LoadOptions::default())
        .unwrap_err()
        .to_string()
        .contains("unknown mesh format"));
    let broken = dir.path().join("broken.glb");
    std::fs::write(&broken, b"glTF\x02\x00\x00\x00").unwrap();
    assert!(load_mesh(&broken, LoadOptions::default())
        .unwrap_err()
        .to_string()
        .contains("broken.glb"));
}
