//! `tmqa render` of glTF scene features on files the tests write: a node that mirrors its
//! mesh renders as the mirrored geometry baked in, and material extensions that change
//! shading only (KHR_materials_unlit) are ignored with a note, not refused.

mod common;

use std::path::{Path, PathBuf};

use common::{text, tmqa};

/// The procedural quad as `<name>.gltf` + `<name>.bin` + a checker texture in `dir`, after
/// `edit` changed its JSON and binary buffer.
fn write_quad(
    dir: &Path,
    name: &str,
    edit: impl FnOnce(&mut serde_json::Value, &mut [u8]),
) -> PathBuf {
    let (json, mut bin) = tmqa_mesh::procedural::quad_gltf(&format!("{name}.bin"), "checker.png");
    let mut gltf: serde_json::Value = serde_json::from_str(&json).unwrap();
    edit(&mut gltf, &mut bin);
    tmqa_mesh::procedural::checker(64, 8)
        .save(dir.join("checker.png"))
        .unwrap();
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    path
}

/// Renders `mesh` (main view); returns the RGBA pixels and what tmqa wrote on stderr.
fn render(mesh: &Path) -> (image::RgbaImage, String) {
    let png = mesh.with_extension("png");
    let out = tmqa(&[
        "render",
        mesh.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
    ]);
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "render {}: {stderr}", mesh.display());
    let image = tmqa_mesh::read_image(&png, tmqa_mesh::MAX_TEXTURE_PIXELS).unwrap();
    (image.into_rgba8(), stderr)
}

#[test]
fn a_mirroring_node_renders_as_the_mirror_baked_in() {
    let dir = tempfile::tempdir().unwrap();
    let mirrored = write_quad(dir.path(), "mirrored", |gltf, _| {
        gltf["nodes"][0]["scale"] = serde_json::json!([-1.0, 1.0, 1.0])
    });
    // Baked: x negated, and each triangle's corners in the other order, as a mirror keeps
    // the same side outside.
    let baked = write_quad(dir.path(), "baked", |_, bin| {
        for vertex in bin[..48].chunks_exact_mut(12) {
            let x = -f32::from_le_bytes(vertex[..4].try_into().unwrap());
            vertex[..4].copy_from_slice(&x.to_le_bytes());
        }
        for (slot, index) in bin[80..92].chunks_exact_mut(2).zip([0u16, 2, 1, 0, 3, 2]) {
            slot.copy_from_slice(&index.to_le_bytes());
        }
    });
    let plain = write_quad(dir.path(), "plain", |_, _| {});
    let ((mirrored, _), (baked, _), (plain, _)) =
        (render(&mirrored), render(&baked), render(&plain));
    assert!(
        mirrored == baked,
        "the mirrored node renders differently from the baked mirror"
    );
    // The checker is not symmetric about the quad's vertical axis in UV, so the mirror shows.
    assert!(
        mirrored != plain,
        "the mirror changed nothing: the test shows nothing"
    );
}

#[test]
fn material_extensions_that_change_shading_only_are_ignored_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let unlit = write_quad(dir.path(), "unlit", |gltf, _| {
        gltf["extensionsUsed"] =
            serde_json::json!(["KHR_materials_unlit", "KHR_materials_specular"]);
        gltf["materials"][0]["extensions"] = serde_json::json!({"KHR_materials_unlit": {}, "KHR_materials_specular": {"specularFactor": 0.5}});
    });
    let plain = write_quad(dir.path(), "plain", |_, _| {});
    let ((unlit, said), (plain, _)) = (render(&unlit), render(&plain));
    for extension in ["KHR_materials_unlit", "KHR_materials_specular"] {
        assert!(
            said.lines().any(|l| l.starts_with("note: ")
                && l.contains("unlit.gltf")
                && l.contains(&format!("{extension} is ignored"))),
            "no note for {extension}: {said}"
        );
    }
    assert!(unlit == plain, "an ignored extension changed the render");
}

/// A KHR_texture_basisu texture whose KTX2 file is not Basis Universal data is refused as
/// bad input (exit 3) with a message naming the file and what is wrong, and nothing is
/// written.
#[test]
fn a_broken_basisu_texture_is_refused_with_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let ktx2 = write_quad(dir.path(), "ktx2", |gltf, _| {
        gltf["extensionsUsed"] = serde_json::json!(["KHR_texture_basisu"]);
        gltf["extensionsRequired"] = serde_json::json!(["KHR_texture_basisu"]);
        gltf["images"] = serde_json::json!([{"uri": "broken.ktx2"}]);
        gltf["textures"][0] =
            serde_json::json!({"extensions": {"KHR_texture_basisu": {"source": 0}}});
    });
    // The KTX2 identifier followed by no valid header.
    let mut broken = b"\xABKTX 20\xBB\r\n\x1A\n".to_vec();
    broken.extend([0u8; 20]);
    std::fs::write(dir.path().join("broken.ktx2"), broken).unwrap();
    let png = dir.path().join("ktx2.png");
    let out = tmqa(&[
        "render",
        ktx2.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("broken.ktx2") && stderr.contains("KTX2"),
        "{stderr}"
    );
    assert!(!png.exists(), "no output for a refused input");
}
