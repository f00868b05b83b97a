//! Vertex colours: glTF COLOR_0 in every form the specification allows (float, normalized
//! unsigned byte and short, RGB and RGBA, sparse, meshopt-compressed), OBJ `v x y z r g b`
//! (sRGB, turned into linear), what is written, and bad colour data.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde_json::{json, Value};
use tmqa_mesh::{load_mesh, procedural, srgb_to_linear, write_obj, LoadOptions, Mesh};

/// The procedural quad as `q.gltf` + `q.bin` in `dir` with a COLOR_0 accessor of
/// `component_type`, `kind` ("VEC3" or "VEC4") and `normalized`, holding `bytes`, after
/// `edit` has had its say.
fn coloured_quad(
    dir: &Path,
    component_type: u32,
    kind: &str,
    normalized: bool,
    bytes: &[u8],
    edit: impl FnOnce(&mut Value, &mut Vec<u8>),
) -> PathBuf {
    let (json, mut bin) = procedural::quad_gltf("q.bin", "tex.png");
    let mut gltf: Value = serde_json::from_str(&json).unwrap();
    bin.resize(bin.len().next_multiple_of(4), 0);
    gltf["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
    bin.extend_from_slice(bytes);
    let mut accessor =
        json!({"bufferView": 3, "componentType": component_type, "count": 4, "type": kind});
    if normalized {
        accessor["normalized"] = json!(true);
    }
    gltf["accessors"].as_array_mut().unwrap().push(accessor);
    gltf["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(3);
    edit(&mut gltf, &mut bin);
    gltf["buffers"][0]["byteLength"] = json!(bin.len());
    std::fs::write(dir.join("q.bin"), &bin).unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([255, 255, 255, 255]))
        .save(dir.join("tex.png"))
        .unwrap();
    let path = dir.join("q.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}

/// [`coloured_quad`] unedited, loaded.
fn load_coloured(
    dir: &Path,
    component_type: u32,
    kind: &str,
    normalized: bool,
    bytes: &[u8],
) -> Mesh {
    let path = coloured_quad(dir, component_type, kind, normalized, bytes, |_, _| {});
    load_mesh(&path, LoadOptions::default()).unwrap()
}

/// The quad's four vertex colours, by its vertex order (the glTF's positions are distinct).
const COLOURS: [[f32; 3]; 4] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.2, 0.4, 0.6],
];
const QUAD_POSITIONS: [[f32; 3]; 4] = [
    [-1.0, -1.0, 0.0],
    [1.0, -1.0, 0.1],
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.1],
];

fn colour_at(mesh: &Mesh, position: [f32; 3]) -> Vec3 {
    let i = mesh
        .positions
        .iter()
        .position(|p| p.to_array() == position)
        .unwrap_or_else(|| panic!("no vertex at {position:?}"));
    mesh.colors[i]
}

fn assert_colours(mesh: &Mesh, expected: [[f32; 3]; 4], tolerance: f32) {
    assert_eq!(mesh.colors.len(), mesh.positions.len());
    for (p, c) in QUAD_POSITIONS.iter().zip(expected) {
        let got = colour_at(mesh, *p);
        assert!(
            (got - Vec3::from_array(c)).abs().max_element() <= tolerance,
            "{p:?}: {got} != {c:?}"
        );
    }
}

#[test]
fn gltf_colours_are_read_as_float_normalized_byte_and_short_rgb_and_rgba() {
    let dir = tempfile::tempdir().unwrap();
    let floats: Vec<u8> = COLOURS
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let mesh = load_coloured(dir.path(), 5126, "VEC3", false, &floats);
    assert_colours(&mesh, COLOURS, 0.0);

    // RGBA bytes: 51/255 = 0.2 exactly as the specification's c / 255; alpha dropped.
    let bytes: Vec<u8> = COLOURS
        .iter()
        .flat_map(|c| [c[0], c[1], c[2], 0.5].map(|x| (x * 255.0).round() as u8))
        .collect();
    let mesh = load_coloured(dir.path(), 5121, "VEC4", true, &bytes);
    assert_colours(&mesh, COLOURS, 0.5 / 255.0);
    assert_eq!(
        colour_at(&mesh, QUAD_POSITIONS[3]),
        Vec3::new(51.0 / 255.0, 102.0 / 255.0, 153.0 / 255.0)
    );

    let shorts: Vec<u8> = COLOURS
        .iter()
        .flatten()
        .flat_map(|x| ((x * 65535.0).round() as u16).to_le_bytes())
        .collect();
    let mesh = load_coloured(dir.path(), 5123, "VEC3", true, &shorts);
    assert_colours(&mesh, COLOURS, 0.5 / 65535.0);

    // Without COLOR_0 there are no colours at all.
    let (json, bin) = procedural::quad_gltf("q.bin", "tex.png");
    std::fs::write(dir.path().join("q.bin"), bin).unwrap();
    std::fs::write(dir.path().join("plain.gltf"), json).unwrap();
    let plain = load_mesh(&dir.path().join("plain.gltf"), LoadOptions::default()).unwrap();
    assert!(plain.colors.is_empty());
}

#[test]
fn sparse_and_meshopt_compressed_colours_decode() {
    let dir = tempfile::tempdir().unwrap();
    let bytes: Vec<u8> = COLOURS
        .iter()
        .flat_map(|c| [c[0], c[1], c[2], 1.0].map(|x| (x * 255.0).round() as u8))
        .collect();
    // Vertex 2's colour replaced by (255, 255, 0) through a sparse accessor.
    let path = coloured_quad(dir.path(), 5121, "VEC4", true, &bytes, |gltf, bin| {
        bin.extend([2u8, 0, 0, 0, 255, 255, 0, 255]);
        let at = bin.len() - 8;
        let views = gltf["bufferViews"].as_array_mut().unwrap();
        views.push(json!({"buffer": 0, "byteOffset": at, "byteLength": 4}));
        views.push(json!({"buffer": 0, "byteOffset": at + 4, "byteLength": 4}));
        gltf["accessors"][3]["sparse"] = json!({"count": 1, "indices": {"bufferView": 4, "componentType": 5121}, "values": {"bufferView": 5}});
    });
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    let mut expected = COLOURS;
    expected[2] = [1.0, 1.0, 0.0];
    assert_colours(&mesh, expected, 0.5 / 255.0);

    // The colours' view compressed by meshoptimizer's encoder, the original in a fallback buffer.
    let elements: Vec<[u8; 4]> = bytes
        .chunks_exact(4)
        .map(|c| c.try_into().unwrap())
        .collect();
    let encoded = meshopt::encode_vertex_buffer(&elements).unwrap();
    let path = coloured_quad(dir.path(), 5121, "VEC4", true, &bytes, |gltf, bin| {
        bin.resize(bin.len().next_multiple_of(4), 0);
        let at = bin.len();
        bin.extend_from_slice(&encoded);
        gltf["bufferViews"][3] = json!({"buffer": 1, "byteLength": 16, "extensions": {"EXT_meshopt_compression":
            {"buffer": 0, "byteOffset": at, "byteLength": encoded.len(), "byteStride": 4, "count": 4, "mode": "ATTRIBUTES"}}});
        gltf["buffers"].as_array_mut().unwrap().push(json!({"byteLength": 16, "extensions": {"EXT_meshopt_compression": {"fallback": true}}}));
        gltf["extensionsUsed"] = json!(["EXT_meshopt_compression"]);
    });
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_colours(&mesh, COLOURS, 0.5 / 255.0);
}

#[test]
fn bad_gltf_colours_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut floats: Vec<u8> = COLOURS
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    floats[12..16].copy_from_slice(&f32::NAN.to_le_bytes());
    // One folder per case: they all write q.gltf.
    let case = |name: &str| {
        let sub = dir.path().join(name);
        std::fs::create_dir(&sub).unwrap();
        sub
    };
    for (path, expected) in [
        (
            coloured_quad(&case("nan"), 5126, "VEC3", false, &floats, |_, _| {}),
            "colour components must be numbers from 0 to 1",
        ),
        (
            coloured_quad(&case("vec2"), 5126, "VEC2", false, &floats[..32], |_, _| {}),
            "COLOR_0 accessor 3 is F32 Vec2",
        ),
        (
            coloured_quad(&case("bytes"), 5121, "VEC3", false, &[0; 12], |_, _| {}),
            "which glTF does not allow for COLOR_0",
        ),
        (
            coloured_quad(&case("count"), 5126, "VEC3", false, &floats, |gltf, _| {
                gltf["accessors"][3]["count"] = json!(3);
            }),
            "3 COLOR_0 values for 4 vertices",
        ),
    ] {
        let err = load_mesh(&path, LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("q.gltf") && err.contains(expected), "{err}");
    }
}

#[test]
fn obj_colours_are_srgb_read_as_linear_and_written_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.obj");
    std::fs::write(
        &path,
        "v 0 0 0 1 0 0\nv 1 0 0 0 0.5 0\nv 0 1 0 0 0 0.2\nv 0 0 1 0.5 0.5 0.5\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_eq!(mesh.colors.len(), 4);
    assert_eq!(mesh.colors[0], Vec3::X);
    assert_eq!(mesh.colors[1], Vec3::new(0.0, srgb_to_linear(0.5), 0.0));
    assert!(
        (mesh.colors[1].y - 0.214_041).abs() < 1e-5,
        "sRGB 0.5 is 21.4% light"
    );

    let written = dir.path().join("w.obj");
    write_obj(&mesh, &written, &[None], false).unwrap();
    let again = load_mesh(&written, LoadOptions::default()).unwrap();
    for (a, b) in mesh.colors.iter().zip(&again.colors) {
        assert!((*a - *b).abs().max_element() < 1e-6, "{a} != {b}");
    }
    // Same position, other colour: two vertices, not one.
    std::fs::write(&path, "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nv 0 0 0 0 1 0\nv 1 0 1 0 1 0\nf 1 2 3\nf 4 5 3\n").unwrap();
    assert_eq!(
        load_mesh(&path, LoadOptions::default())
            .unwrap()
            .positions
            .len(),
        5
    );
}

#[test]
fn bad_obj_colours_are_errors_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.obj");
    for (text, expected) in [
        (
            "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
            ":2: vertex colours on some vertices only",
        ),
        (
            "v 0 0 0 1 0 0\nv 1 0 0 nan 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
            ":2: bad vertex colour 'nan'",
        ),
        (
            "v 0 0 0 255 0 0\nv 1 0 0 0 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
            ":1: bad vertex colour '255'",
        ),
        (
            "v 0 0 0 1 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            ":1: bad vertex line: 5 numbers",
        ),
        (
            "v 0 0 0 1 x 0\nv 1 0 0 0 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
            ":1: bad vertex colour 'x'",
        ),
    ] {
        std::fs::write(&path, text).unwrap();
        let err = load_mesh(&path, LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("c.obj") && err.contains(expected),
            "{text:?}: {err}"
        );
    }
}

#[test]
fn baking_a_texture_gives_each_vertex_its_texel_in_linear_light() {
    let mesh = procedural::textured_pebble(16, 8, 64);
    let baked = procedural::bake_texture_to_colours(&mesh);
    assert_eq!(baked.colors.len(), mesh.positions.len());
    assert!(baked.materials.iter().all(|m| m.texture.is_none()));
    let image = &mesh.materials[0].texture.as_ref().unwrap().image;
    // Vertex 40's first corner gives its UV.
    let (t, c) = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |c| (t, c)))
        .find(|(t, c)| t.position[*c] == 40)
        .unwrap();
    let uv = mesh.uvs[t.uv[c] as usize];
    let texel = image.get_pixel(
        ((uv.x * 64.0) as u32).min(63),
        (((1.0 - uv.y) * 64.0) as u32).min(63),
    );
    let expected = Vec3::new(texel[0] as f32, texel[1] as f32, texel[2] as f32) / 255.0;
    assert_eq!(baked.colors[40], expected.map(srgb_to_linear));
}
