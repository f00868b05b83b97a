//! A Draco-compressed GLB made here (KHR_draco_mesh_compression), read back through libdraco.
#![cfg(feature = "draco")]

use glam::{Vec2, Vec3};
use tmqa_mesh::{load_mesh, LoadOptions};

/// The colour of each of the quad's vertices, for the coloured variant.
const COLOURS: [[f32; 3]; 4] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.5, 0.25, 0.125],
];

/// A GLB whose only primitive is a Draco stream of a unit quad (unquantized, so values are
/// exact) in a node translated by (0, 0, 5); with `coloured`, the stream also holds
/// [`COLOURS`] as its COLOR attribute (unique id 2), which the extension names COLOR_0.
fn draco_glb(coloured: bool) -> Vec<u8> {
    let positions = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let uvs = [[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let corners = [0u32, 1, 2, 0, 2, 3];
    let mesh = tmqa_draco::CornerMesh {
        positions: &positions,
        uvs: &uvs,
        position_corners: &corners,
        uv_corners: &corners,
        colours: if coloured { &COLOURS } else { &[] },
    };
    let options = tmqa_draco::EncodeOptions {
        position_bits: None,
        uv_bits: None,
        colour_bits: None,
        compression_level: tmqa_conditions::distortions::DRACO_COMPRESSION_LEVEL,
    };
    let mut bin = tmqa_draco::encode(&mesh, options).unwrap();
    let draco_len = bin.len();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let colour = if coloured { r#","COLOR_0":2"# } else { "" };
    let colour_accessor = if coloured { r#","COLOR_0":3"# } else { "" };
    let colour_type = if coloured {
        r#",{"componentType":5126,"count":4,"type":"VEC3"}"#
    } else {
        ""
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"],
"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0,"translation":[0,0,5]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1{colour_accessor}}},"indices":2,
"extensions":{{"KHR_draco_mesh_compression":{{"bufferView":0,"attributes":{{"POSITION":0,"TEXCOORD_0":1{colour}}}}}}}}}]}}],
"accessors":[{{"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},{{"componentType":5126,"count":4,"type":"VEC2"}},{{"componentType":5125,"count":6,"type":"SCALAR"}}{colour_type}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{draco_len}}}],"buffers":[{{"byteLength":{}}}]}}"#,
        bin.len()
    );
    tmqa_mesh::procedural::glb(json.as_bytes(), &bin)
}

#[test]
fn draco_compressed_glb_loads_with_transform_and_flipped_v() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quad.glb");
    std::fs::write(&path, draco_glb(false)).unwrap();
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(mesh.positions.len(), 4);
    let mut positions: Vec<[i32; 3]> = mesh
        .positions
        .iter()
        .map(|p| p.to_array().map(|c| c as i32))
        .collect();
    positions.sort();
    assert_eq!(positions, [[0, 0, 5], [0, 1, 5], [1, 0, 5], [1, 1, 5]]);
    // Each corner keeps its own UV, V flipped: the corner at (1, 1) has glTF UV (1, 0).
    for t in &mesh.triangles {
        for c in 0..3 {
            let p = mesh.positions[t.position[c] as usize];
            let uv = mesh.uvs[t.uv[c] as usize];
            assert_eq!(uv, Vec2::new(p.x, p.y), "corner at {p}");
        }
    }
    assert!(mesh.positions.contains(&Vec3::new(1.0, 1.0, 5.0)));
    assert!(mesh.colors.is_empty());
}

#[test]
fn draco_compressed_colours_come_back_on_their_vertices() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("coloured.glb");
    std::fs::write(&path, draco_glb(true)).unwrap();
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_eq!(mesh.colors.len(), 4);
    for (p, c) in mesh.positions.iter().zip(&mesh.colors) {
        let k = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
            .iter()
            .position(|q| *q == [p.x, p.y])
            .unwrap();
        assert_eq!(c.to_array(), COLOURS[k], "vertex at {p}");
    }
}
