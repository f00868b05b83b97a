//! Large OBJ and GLB files read through a mapping (`tmqa_io::mapped`, as the `tmqa` executable
//! reads them): the same mesh and the same errors as a file that is read. Its own test binary,
//! since opting in to mapping holds for the whole process.

use std::path::{Path, PathBuf};

use tmqa_io::mapped::{map, map_large_files, MAP_FROM_BYTES};
use tmqa_mesh::{load_mesh, load_obj, procedural, write_obj, LoadOptions, Mesh, MeshError};

/// A pebble's OBJ (with its material library and texture) in `dir`, and its text.
fn pebble(dir: &Path) -> (PathBuf, String) {
    let path = dir.join("pebble.obj");
    let mesh = procedural::textured_pebble(24, 12, 64);
    let texture = mesh.materials[0].texture.as_ref().unwrap();
    texture.image.save(dir.join("pebble.png")).unwrap();
    write_obj(&mesh, &path, &[Some("pebble.png".into())], true).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    (path, text)
}

/// `text` made larger than the mapping threshold by comment lines at its start, after a
/// byte-order mark: the same mesh, in a file that is mapped.
fn padded(text: &str) -> String {
    let comment = "# padding: a large file is mapped, not read\n";
    let lines = MAP_FROM_BYTES as usize / comment.len() + 1;
    format!("\u{feff}{}{text}", comment.repeat(lines))
}

fn same_mesh(a: &Mesh, b: &Mesh) {
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.uvs, b.uvs);
    assert_eq!(a.normals, b.normals);
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(a.materials.len(), b.materials.len());
}

#[test]
fn a_mapped_obj_loads_as_the_same_file_read() {
    map_large_files();
    let dir = tempfile::tempdir().unwrap();
    let (small, text) = pebble(dir.path());
    let large = dir.path().join("large.obj");
    std::fs::write(&large, padded(&text)).unwrap();
    assert!(map(&small).unwrap().is_none(), "a small file is read");
    assert!(map(&large).unwrap().is_some(), "a large file is mapped");
    let read = load_obj(&small, LoadOptions::default()).unwrap();
    let mapped = load_obj(&large, LoadOptions::default()).unwrap();
    assert_eq!(read.triangles.len(), 24 * 12 * 2 - 2 * 24);
    same_mesh(&read, &mapped);
}

#[test]
fn a_mapped_obj_that_is_not_utf8_names_its_line() {
    map_large_files();
    let dir = tempfile::tempdir().unwrap();
    let (_, text) = pebble(dir.path());
    let mut bytes = padded(&text).into_bytes();
    let lines_before = bytes.iter().filter(|&&b| b == b'\n').count();
    bytes.extend_from_slice(b"v 0 0 \xff\n");
    let large = dir.path().join("broken.obj");
    std::fs::write(&large, &bytes).unwrap();
    match load_obj(&large, LoadOptions::default()) {
        Err(MeshError::Parse {
            path,
            line,
            message,
        }) => {
            assert_eq!(path, large);
            assert_eq!(line, Some(lines_before + 1));
            assert_eq!(
                message,
                format!("not an OBJ file: not UTF-8 text (byte {})", bytes.len() - 2)
            );
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}

/// A GLB of a unit quad (positions, UVs and indices in its BIN chunk), its JSON chunk padded
/// with `padding` spaces (JSON whitespace: the same file to a reader).
fn quad_glb(padding: usize) -> Vec<u8> {
    let mut bin = Vec::new();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        v.iter()
            .for_each(|x| bin.extend_from_slice(&x.to_le_bytes()));
    }
    for t in [[0f32, 0.], [1., 0.], [1., 1.], [0., 1.]] {
        t.iter()
            .for_each(|x| bin.extend_from_slice(&x.to_le_bytes()));
    }
    for i in [0u32, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let mut json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"}},{{"bufferView":2,"componentType":5125,"count":6,"type":"SCALAR"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":32}},{{"buffer":0,"byteOffset":80,"byteLength":24}}],
"buffers":[{{"byteLength":{}}}]}}"#,
        bin.len()
    )
    .into_bytes();
    json.resize(json.len() + padding, b' ');
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    glb
}

#[test]
fn a_mapped_glb_loads_as_the_same_file_read() {
    map_large_files();
    let dir = tempfile::tempdir().unwrap();
    let (small, large) = (dir.path().join("quad.glb"), dir.path().join("large.glb"));
    std::fs::write(&small, quad_glb(0)).unwrap();
    std::fs::write(&large, quad_glb(MAP_FROM_BYTES as usize)).unwrap();
    assert!(map(&small).unwrap().is_none(), "a small file is read");
    assert!(map(&large).unwrap().is_some(), "a large file is mapped");
    let read = load_mesh(&small, LoadOptions::default()).unwrap();
    let mapped = load_mesh(&large, LoadOptions::default()).unwrap();
    assert_eq!(read.triangles.len(), 2);
    same_mesh(&read, &mapped);
}
