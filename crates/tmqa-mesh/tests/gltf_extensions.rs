//! glTF extensions on files made here, against hand-computed values: quantized attributes
//! (KHR_mesh_quantization), the base colour texture's texCoord and KHR_texture_transform,
//! sparse accessors, meshopt-compressed buffer views, and the extension policy.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use serde_json::{json, Value};
use tmqa_mesh::{load_mesh, LoadOptions, Mesh};

/// The procedural quad as `q.gltf` + `q.bin` (+ its texture) in `dir`, after `edit` changed
/// its JSON and binary buffer (the buffer's byteLength follows the buffer).
fn write_quad(dir: &Path, edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> PathBuf {
    let (json, mut bin) = tmqa_mesh::procedural::quad_gltf("q.bin", "tex.png");
    let mut gltf: Value = serde_json::from_str(&json).unwrap();
    edit(&mut gltf, &mut bin);
    gltf["buffers"][0]["byteLength"] = json!(bin.len());
    std::fs::write(dir.join("q.bin"), &bin).unwrap();
    image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 100, 50, 255]))
        .save(dir.join("tex.png"))
        .unwrap();
    let path = dir.join("q.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}

/// Appends `bytes` to the buffer (4-byte aligned) as a new bufferView; returns its index.
fn add_view(gltf: &mut Value, bin: &mut Vec<u8>, bytes: &[u8]) -> usize {
    bin.resize(bin.len().next_multiple_of(4), 0);
    let views = gltf["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
    bin.extend_from_slice(bytes);
    views.len() - 1
}

fn add_accessor(gltf: &mut Value, accessor: Value) -> usize {
    let accessors = gltf["accessors"].as_array_mut().unwrap();
    accessors.push(accessor);
    accessors.len() - 1
}

/// The UV (OBJ convention) of the corner at `position`.
fn uv_at(mesh: &Mesh, position: Vec3) -> Vec2 {
    let t = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t.position[k], t.uv[k])))
        .find(|&(p, _)| mesh.positions[p as usize] == position);
    mesh.uvs[t.unwrap_or_else(|| panic!("no corner at {position}")).1 as usize]
}

fn assert_close(actual: Vec2, expected: Vec2) {
    assert!(
        (actual - expected).abs().max_element() < 1e-6,
        "{actual} != {expected}"
    );
}

#[test]
fn quantized_positions_and_uvs_are_dequantized_as_the_specification_says_only_when_declared() {
    let quantize = |gltf: &mut Value, bin: &mut Vec<u8>| {
        // POSITION as normalized SHORT: -32768 clamps to -1, 16384 is 16384 / 32767.
        let positions: [i16; 12] = [
            -32768, -32767, 0, 32767, -32767, 16384, 32767, 32767, 0, -32767, 32767, 16384,
        ];
        // Padded to a byteStride of 8, as glTF requires of vertex attributes.
        let bytes: Vec<u8> = positions
            .chunks_exact(3)
            .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()).chain([0; 2]))
            .collect();
        let view = add_view(gltf, bin, &bytes);
        gltf["bufferViews"][view]["byteStride"] = json!(8);
        let bytes: Vec<u8> = [[-2i8, 3], [1, 1], [0, 0], [4, -1]]
            .iter()
            .flatten()
            .map(|&c| c as u8)
            .collect();
        let uv_view = add_view(gltf, bin, &bytes);
        gltf["accessors"][0] = json!({"bufferView": view, "componentType": 5122, "normalized": true, "count": 4, "type": "VEC3"});
        // TEXCOORD_0 as plain BYTE: the integers themselves.
        gltf["accessors"][1] =
            json!({"bufferView": uv_view, "componentType": 5120, "count": 4, "type": "VEC2"});
        gltf["nodes"][0]["scale"] = json!([2.0, 2.0, 2.0]);
    };
    let dir = tempfile::tempdir().unwrap();
    let undeclared = write_quad(dir.path(), quantize);
    let err = load_mesh(&undeclared, LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("q.gltf") && err.contains("POSITION") && err.contains("KHR_mesh_quantization"),
        "{err}"
    );

    let declared = write_quad(dir.path(), |gltf, bin| {
        quantize(gltf, bin);
        gltf["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
        gltf["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    });
    let mesh = load_mesh(&declared, LoadOptions::default()).unwrap();
    let z = 2.0 * (16384.0f64 / 32767.0) as f32;
    let expected = [
        Vec3::new(-2.0, -2.0, 0.0),
        Vec3::new(2.0, -2.0, z),
        Vec3::new(2.0, 2.0, 0.0),
        Vec3::new(-2.0, 2.0, z),
    ];
    for (p, uv) in expected.iter().zip([
        Vec2::new(-2.0, 1.0 - 3.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
        Vec2::new(4.0, 2.0),
    ]) {
        assert_eq!(uv_at(&mesh, *p), uv, "at {p}");
    }
}

/// Adds TEXCOORD_1 (glTF convention) to the quad's primitive.
fn add_second_uv_set(gltf: &mut Value, bin: &mut Vec<u8>) {
    let uvs: [f32; 8] = [0.5, 0.25, 0.25, 0.5, 0.0, 0.0, 1.0, 1.0];
    let bytes: Vec<u8> = uvs.iter().flat_map(|c| c.to_le_bytes()).collect();
    let view = add_view(gltf, bin, &bytes);
    let accessor = add_accessor(
        gltf,
        json!({"bufferView": view, "componentType": 5126, "count": 4, "type": "VEC2"}),
    );
    gltf["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(accessor);
}

#[test]
fn the_base_colour_texcoord_picks_the_uv_set() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_quad(dir.path(), |gltf, bin| {
        add_second_uv_set(gltf, bin);
        gltf["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = json!(1);
    });
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_eq!(
        uv_at(&mesh, Vec3::new(-1.0, -1.0, 0.0)),
        Vec2::new(0.5, 0.75)
    );
    assert_eq!(
        uv_at(&mesh, Vec3::new(1.0, -1.0, 0.1)),
        Vec2::new(0.25, 0.5)
    );
}

#[test]
fn texture_transform_is_applied_in_gltf_uv_space_before_the_v_flip() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_quad(dir.path(), |gltf, bin| {
        add_second_uv_set(gltf, bin);
        gltf["extensionsUsed"] = json!(["KHR_texture_transform"]);
        gltf["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = json!({"KHR_texture_transform": {"offset": [0.1, 0.2], "rotation": std::f64::consts::FRAC_PI_2, "scale": [2.0, 3.0], "texCoord": 1}});
    });
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    // By hand, uv' = T R S uv with rotation pi/2 (cos 0, sin 1): (u, v) -> (3v + 0.1, -2u + 0.2),
    // then OBJ's v = 1 - v'. (0.5, 0.25) -> (0.85, -0.8) -> (0.85, 1.8).
    assert_close(
        uv_at(&mesh, Vec3::new(-1.0, -1.0, 0.0)),
        Vec2::new(0.85, 1.8),
    );
    // (0.25, 0.5) -> (1.6, -0.3) -> (1.6, 1.3); (0, 0) -> (0.1, 0.2) -> (0.1, 0.8).
    assert_close(uv_at(&mesh, Vec3::new(1.0, -1.0, 0.1)), Vec2::new(1.6, 1.3));
    assert_close(uv_at(&mesh, Vec3::new(1.0, 1.0, 0.0)), Vec2::new(0.1, 0.8));
}

#[test]
fn sparse_accessors_substitute_their_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_quad(dir.path(), |gltf, bin| {
        let indices = add_view(gltf, bin, &[2u8, 0, 0, 0]);
        let values: Vec<u8> = [0.25f32, 0.75]
            .iter()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        let values = add_view(gltf, bin, &values);
        gltf["accessors"][1]["sparse"] = json!({"count": 1, "indices": {"bufferView": indices, "componentType": 5121}, "values": {"bufferView": values}});
    });
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_eq!(
        uv_at(&mesh, Vec3::new(1.0, 1.0, 0.0)),
        Vec2::new(0.25, 0.25),
        "vertex 2 substituted"
    );
    assert_eq!(
        uv_at(&mesh, Vec3::new(1.0, -1.0, 0.1)),
        Vec2::new(1.0, 0.0),
        "vertex 1 kept"
    );

    let out_of_range = write_quad(dir.path(), |gltf, bin| {
        let indices = add_view(gltf, bin, &[9u8, 0, 0, 0]);
        let values = add_view(gltf, bin, &[0; 8]);
        gltf["accessors"][1]["sparse"] = json!({"count": 1, "indices": {"bufferView": indices, "componentType": 5121}, "values": {"bufferView": values}});
    });
    let err = load_mesh(&out_of_range, LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("q.gltf") && err.contains("sparse index 9"),
        "{err}"
    );
}

#[test]
fn meshopt_compressed_views_decode_to_the_original_data() {
    let dir = tempfile::tempdir().unwrap();
    let compress = |gltf: &mut Value, bin: &mut Vec<u8>, stride: usize, count: usize| {
        // The positions' view, compressed by meshoptimizer's own encoder into a second view;
        // the original view now lies in a fallback buffer with no data.
        let positions: Vec<[u8; 12]> = bin[..48]
            .chunks_exact(12)
            .map(|c| c.try_into().unwrap())
            .collect();
        let encoded = meshopt::encode_vertex_buffer(&positions).unwrap();
        add_view(gltf, bin, &encoded);
        let offset = gltf["bufferViews"][3]["byteOffset"].clone();
        gltf["bufferViews"][0] = json!({"buffer": 1, "byteLength": 48, "byteStride": 12, "extensions": {"EXT_meshopt_compression":
            {"buffer": 0, "byteOffset": offset, "byteLength": encoded.len(), "byteStride": stride, "count": count, "mode": "ATTRIBUTES"}}});
        gltf["buffers"].as_array_mut().unwrap().push(json!({"byteLength": 48, "extensions": {"EXT_meshopt_compression": {"fallback": true}}}));
        gltf["extensionsUsed"] = json!(["EXT_meshopt_compression"]);
        gltf["extensionsRequired"] = json!(["EXT_meshopt_compression"]);
    };
    let path = write_quad(dir.path(), |gltf, bin| compress(gltf, bin, 12, 4));
    let mesh = load_mesh(&path, LoadOptions::default()).unwrap();
    assert_eq!(uv_at(&mesh, Vec3::new(1.0, -1.0, 0.1)), Vec2::new(1.0, 0.0));
    assert_eq!(mesh.positions.len(), 4);

    // A stride the decoder cannot take (8 elements of 6 bytes fill the view) is an error
    // naming the view, not an abort.
    let path = write_quad(dir.path(), |gltf, bin| compress(gltf, bin, 6, 8));
    let err = load_mesh(&path, LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("q.gltf") && err.contains("bufferView 0") && err.contains("byteStride 6"),
        "{err}"
    );
}

#[test]
fn extensions_that_change_geometry_are_errors_and_material_ones_are_ignored() {
    let dir = tempfile::tempdir().unwrap();
    for geometry in ["EXT_mesh_gpu_instancing", "EXT_texture_avif"] {
        let path = write_quad(dir.path(), |gltf, _| {
            gltf["extensionsUsed"] = json!([geometry])
        });
        let err = load_mesh(&path, LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("q.gltf") && err.contains(geometry), "{err}");
    }
    let path = write_quad(dir.path(), |gltf, _| {
        gltf["extensionsUsed"] = json!(["KHR_materials_unlit", "KHR_materials_emissive_strength"])
    });
    assert_eq!(
        load_mesh(&path, LoadOptions::default())
            .unwrap()
            .triangles
            .len(),
        2
    );
}

/// A node that mirrors its mesh (scale -1 in x: determinant < 0) reverses the winding (glTF
/// 2.0, section 3.7.2): it reads as the mirrored geometry baked in (x negated, each triangle's
/// corners in the other order), corner for corner, with normals pointing out of the same side.
#[test]
fn a_mirroring_node_reverses_the_winding_and_reads_as_the_mirror_baked_in() {
    let dir = tempfile::tempdir().unwrap();
    let mirrored = load_mesh(
        &write_quad(dir.path(), |gltf, _| {
            gltf["nodes"][0]["scale"] = json!([-1.0, 1.0, 1.0])
        }),
        LoadOptions::default(),
    )
    .unwrap();
    let baked = load_mesh(
        &write_quad(dir.path(), |_, bin| {
            for vertex in bin[..48].chunks_exact_mut(12) {
                let x = -f32::from_le_bytes(vertex[..4].try_into().unwrap());
                vertex[..4].copy_from_slice(&x.to_le_bytes());
            }
            let indices: Vec<u8> = [0u16, 2, 1, 0, 3, 2]
                .iter()
                .flat_map(|i| i.to_le_bytes())
                .collect();
            bin[80..92].copy_from_slice(&indices);
        }),
        LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(mirrored.positions, baked.positions);
    assert_eq!(mirrored.uvs, baked.uvs);
    assert_eq!(mirrored.triangles, baked.triangles);
    assert_eq!(mirrored.normals, baked.normals);
    // The quad faces +z (its corners at z = 0.1 tilt it a little); mirrored in x it still
    // does, so every normal points to +z, as it does for the quad unmirrored.
    let unmirrored = load_mesh(&write_quad(dir.path(), |_, _| {}), LoadOptions::default()).unwrap();
    for n in mirrored.normals.iter().chain(&unmirrored.normals) {
        assert!(n.z > 0.9, "normal {n} does not face +z");
    }
}

/// The base colour is the texture times baseColorFactor (glTF 2.0 section 3.9.2), in linear
/// light: a factor of (0.5, 1, 0.25) darkens the texel (200, 100, 50) to what the sRGB
/// transfer function gives for half and a quarter of its light; white leaves it untouched.
#[test]
fn the_base_colour_factor_multiplies_the_texture() {
    let dir = tempfile::tempdir().unwrap();
    let texel = |path: &Path| {
        let mesh = load_mesh(path, LoadOptions::default()).unwrap();
        assert!(
            mesh.source_files.contains(&path.with_file_name("tex.png")),
            "the texture file is a source file (never overwritten): {:?}",
            mesh.source_files
        );
        let texture = mesh.materials[0].texture.clone().expect("a texture");
        (texture.image.get_pixel(0, 0).0, texture.path)
    };
    let plain = write_quad(dir.path(), |_, _| {});
    let (white, white_path) = texel(&plain);
    assert_eq!(white, [200, 100, 50, 255]);
    assert_eq!(
        white_path,
        dir.path().join("tex.png"),
        "white keeps the file"
    );

    let factored = write_quad(dir.path(), |g, _| {
        g["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([0.5, 1.0, 0.25, 1.0]);
    });
    let (pixel, path) = texel(&factored);
    let expected = |v: u8, f: f32| {
        let linear = tmqa_mesh::srgb_to_linear(v as f32 / 255.0) * f;
        (tmqa_mesh::linear_to_srgb(linear) * 255.0).round() as u8
    };
    // By hand: 200 is 0.578 linear, half of it 0.289, which is sRGB 146.
    assert_eq!(expected(200, 0.5), 146);
    assert_eq!(
        pixel,
        [expected(200, 0.5), 100, expected(50, 0.25), 255],
        "texel times factor"
    );
    assert!(
        !path.exists(),
        "the baked texture names no file: {}",
        path.display()
    );
}
