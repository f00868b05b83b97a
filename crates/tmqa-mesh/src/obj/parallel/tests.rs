//! The parallel reader against tobj's reading: the same mesh (every stream bit for bit, the
//! materials, the source files) or the same error, in one chunk and cut into several, on
//! files it takes and files it leaves to tobj, handwritten and mutated at random.

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

use super::super::{load_obj_with, Reader};
use crate::{LoadOptions, Mesh, MeshError};

const MTL: &str =
    "newmtl tex\nKd 0.8 0.8 0.8\nmap_Kd tex.png\nnewmtl flat\nKd 1 0 0\nnewmtl tëx\nKd 0 1 0\n";

/// A folder with the material library `m.mtl` (a textured, a flat and a non-ASCII-named
/// material), a second one `n.mtl` that redefines `flat`, and the texture.
fn folder() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.mtl"), MTL).unwrap();
    std::fs::write(dir.path().join("n.mtl"), "newmtl flat\nKd 0 0 1\n").unwrap();
    image::RgbaImage::from_fn(4, 4, |x, y| {
        image::Rgba([(x * 60) as u8, (y * 60) as u8, 9, 255])
    })
    .save(dir.path().join("tex.png"))
    .unwrap();
    dir
}

/// Everything a load gives, as comparable text: a mesh's streams as bits, or the error.
fn outcome(result: Result<Mesh, MeshError>) -> String {
    match result {
        Err(e) => format!("error {e:?}"),
        Ok(mesh) => {
            let bits = |v: &[glam::Vec3]| -> Vec<[u32; 3]> {
                v.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
            };
            let materials: Vec<_> = mesh
                .materials
                .iter()
                .map(|m| {
                    let texture = m
                        .texture
                        .as_ref()
                        .map(|t| (t.path.clone(), t.image.as_raw().clone()));
                    (m.name.clone(), m.diffuse.map(f32::to_bits), texture)
                })
                .collect();
            format!(
                "positions {:?}\ncolours {:?}\nuvs {:?}\nnormals {:?}\ntriangles {:?}\nmaterials {:?}\nfiles {:?}",
                bits(&mesh.positions),
                bits(&mesh.colors),
                mesh.uvs.iter().map(|t| t.to_array().map(f32::to_bits)).collect::<Vec<_>>(),
                bits(&mesh.normals),
                mesh.triangles,
                materials,
                mesh.source_files
            )
        }
    }
}

/// Loads `text` with tobj and with the parallel reader in 1 to 5 chunks and by size, asserts
/// the same outcome, and says whether the parallel reader took the file.
fn assert_as_tobj(dir: &Path, text: &str) -> bool {
    let path = dir.join("case.obj");
    std::fs::write(&path, text).unwrap();
    let expected = outcome(load_obj_with(&path, LoadOptions::default(), Reader::Tobj));
    for chunks in [None, Some(1), Some(2), Some(3), Some(5)] {
        let got = outcome(load_obj_with(
            &path,
            LoadOptions::default(),
            Reader::Parallel { chunks },
        ));
        assert_eq!(got, expected, "{chunks:?} chunks, file:\n{text}");
    }
    let text = super::super::read_text(&path, "an OBJ file").unwrap();
    super::read(&path, &text, Some(3), LoadOptions::default()).is_some()
}

const P: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0.5\n";
const T: &str = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
const N: &str = "vn 0 0 1\nvn 0 0.5 1\n";

#[test]
fn files_it_takes_load_as_tobj_reads_them() {
    let dir = folder();
    let pentagon = "v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 2 0\nv -0.5 1 0\nf 1 2 3 4 5\n";
    let big_polygon: String = (0..40)
        .map(|k| {
            let a = k as f32 / 40.0 * std::f32::consts::TAU;
            format!("v {} {} 0\n", a.cos(), a.sin())
        })
        .chain(std::iter::once(format!(
            "f {}\n",
            (1..=40)
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        )))
        .collect();
    let cases = [
        format!("mtllib m.mtl\n{P}{T}{N}usemtl tex\nf 1/1/1 2/2/1 3/3/2\nf 1/1/1 3/3/2 4/4/2\n"),
        format!("mtllib m.mtl\n{P}{T}{N}usemtl tex\nf 1/1/1 2/2/1 3/3/2 4/4/2\nf -4/-4/-2 -2/-2/-1 -1/-1/-1\n"),
        format!("mtllib m.mtl\n{P}{T}usemtl tex\nf 1/1 2/2 3/3\nf 1/4 3/3 4/2\n"),
        format!("{P}{N}f 1//1 2//1 3//2\nf 1//2 3//2 4//1\n"),
        format!("{P}f 1 2 3\nf 1 3 4\nf 4 3 2\n"),
        pentagon.to_string(),
        big_polygon,
        // Objects and materials: tobj's objects (normals per object), material changes,
        // a material defined again by a later library, an unknown material without libraries.
        format!("mtllib m.mtl\n{P}{N}o a\nusemtl flat\nf 1//1 2//1 3//2\ng b\nf 1//2 3//2 4//1\nusemtl flat\nf 4//1 3//2 2//2\nusemtl tëx\nf 2//1 4//2 1//1\ns 1\nusemtl flat\nf 1//1 2//2 4//2\n"),
        format!("mtllib m.mtl\nmtllib n.mtl\n{P}{T}usemtl flat\nf 1/1 2/2 3/3\nusemtl tex\nf 1/1 3/3 4/4\n"),
        format!("mtllib m.mtl\n{P}{T}usemtl tex\nf 1/1 2/2 3/3\nmtllib n.mtl\nusemtl flat\nf 1/1 3/3 4/4\n"),
        format!("{P}usemtl nothing\nf 1 2 3\n"),
        // A group line after the last face: tobj's last object is empty and has no normals,
        // so all are computed.
        format!("{P}{N}f 1//1 2//1 3//2\ng end\n"),
        format!("mtllib m.mtl\n{P}{N}usemtl flat\nf 1//1 2//1 3//2\nusemtl tex\n"),
        // A usemtl above its library: tobj finds no material (the default grey) ...
        format!("usemtl flat\nmtllib m.mtl\n{P}f 1 2 3\n"),
        // ... nor for a leading space: tobj's name is `usemtl flat`, the scan's `flat`.
        format!("mtllib m.mtl\n{P} usemtl flat\nf 1 2 3\n"),
        // Vertex colours, extra texture coordinate and normal values, tabs, CRLF, comments,
        // numbers in every notation, welded duplicates, non-ASCII names, no last line end.
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 0 0 1 0 0\nv 0 0 0 0.5 0 0\nf 1 2 3\nf 4 5 3\n".to_string(),
        format!("{P}{T}{N}vt 0.5 0.5 0\nvn 1 0 0 junk\nf 1/5/3 2/2/1 3/3/2\n"),
        "# comment\r\nv\t0 0 0\r\nv 1e0 +0 -0\r\nv .5 1. 1.5e-05\r\n\r\nf\t1 2 3\r\n".to_string(),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 4 5 6\nf 1 5 3\n".to_string(),
        "# ünïcode comment\nv 0 0 0\nv 1 0 0\nv 0 1 0\no ôbject\nf 1 2 3\n".to_string(),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3".to_string(),
    ];
    for text in &cases {
        assert!(assert_as_tobj(dir.path(), text), "not taken:\n{text}");
    }
}

#[test]
fn files_it_leaves_to_tobj_load_as_tobj_reads_them() {
    let dir = folder();
    // Valid for tobj, not plain: a forward reference, mixed forms, w, lines, streams the
    // faces do not use or that do not exist, a non-ASCII space.
    let cases = [
        "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n".to_string(),
        format!("{P}{T}f 1 2 3\nf 1/1 3/3 4/4\n"),
        format!("{P}{T}{N}f 1/1 2/2 3/3\nf 1//1 3//1 4//1\n"),
        "v 0 0 0 2\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string(),
        format!("{P}l 1 2 3\nf 1 2 3\n"),
        format!("{P}{T}f 1 2 3\n"),
        format!("{P}{N}f 1 2 3\n"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\n\u{a0}f 1 2 3\n".to_string(),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\u{a0}\n".to_string(),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2/2 3/2\n".to_string(),
    ];
    for text in &cases {
        assert!(!assert_as_tobj(dir.path(), text), "taken:\n{text}");
    }
}

#[test]
fn bad_files_fail_as_tobj_reads_them() {
    let dir = folder();
    // Errors of the scan, of tobj, of the libraries, and of the checks after the reading.
    let cases = [
        format!("{P}f 1 2\n"),
        format!("{P}f 1 2 3/\n"),
        format!("{P}f 1 2 0\n"),
        format!("{P}f 1 2 9\n"),
        format!("{P}f 1 2 -9\n"),
        format!("{P}f 1 2 x\n"),
        "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n".to_string(),
        "v 0 0 0 1 0 2\nv 1 0 0 0 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n".to_string(),
        "v 0 0 0 1 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string(),
        "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string(),
        "v 0 0 1e39\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string(),
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n".to_string(),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\n".to_string(),
        String::new(),
        "v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string(),
        format!("{P}vt 0.5\nf 1 2 3\n"),
        format!("mtllib missing.mtl\n{P}f 1 2 3\n"),
        format!("mtllib m.mtl\n{P}usemtl nothing\nf 1 2 3\n"),
        format!("mtllib m.mtl\n{P}usemtl\nf 1 2 3\n"),
        format!("mtllib m.mtl\n{P}usemtl tex\nf 1 2 3\n"),
        format!("mtllib m.mtl\n{P}{T}usemtl tex\nf 1/1 2/2 3/3\nf 1 3 4\n"),
    ];
    for text in &cases {
        assert_as_tobj(dir.path(), text);
        let path = dir.path().join("case.obj");
        assert!(
            load_obj_with(&path, LoadOptions::default(), Reader::Tobj).is_err(),
            "{text}"
        );
    }
}

/// One change to a file's lines.
#[derive(Clone, Debug)]
enum Mutation {
    Drop(usize),
    Duplicate(usize),
    Swap(usize, usize),
    /// Replace the word at (line, word) by a hostile one.
    Word(usize, usize, usize),
    Insert(usize, usize),
}

/// Words and lines that have broken readers before.
const HOSTILE: [&str; 22] = [
    "f",
    "v",
    "vt",
    "vn",
    "o",
    "g",
    "usemtl flat",
    "usemtl tex",
    "usemtl",
    "mtllib n.mtl",
    "l",
    "nan",
    "-0",
    "1e39",
    "0",
    "-1",
    "-99",
    "99",
    "1/1",
    "1//1",
    "\u{a0}",
    "#",
];

fn mutate(seed: &str, mutations: &[Mutation]) -> String {
    let mut lines: Vec<String> = seed.lines().map(str::to_string).collect();
    for m in mutations {
        let n = lines.len().max(1);
        match *m {
            Mutation::Drop(i) if !lines.is_empty() => {
                lines.remove(i % n);
            }
            Mutation::Duplicate(i) if !lines.is_empty() => {
                let line = lines[i % n].clone();
                lines.insert(i % n, line);
            }
            Mutation::Swap(i, j) if !lines.is_empty() => lines.swap(i % n, j % n),
            Mutation::Word(i, w, h) if !lines.is_empty() => {
                let mut words: Vec<String> = lines[i % n].split(' ').map(str::to_string).collect();
                let k = w % words.len();
                words[k] = HOSTILE[h % HOSTILE.len()].to_string();
                lines[i % n] = words.join(" ");
            }
            Mutation::Insert(i, h) => lines.insert(
                i % (lines.len() + 1),
                HOSTILE[h % HOSTILE.len()].to_string(),
            ),
            _ => {}
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn mutated_files_load_or_fail_as_tobj_reads_them() {
    let dir = folder();
    let seeds = [
        format!("mtllib m.mtl\n{P}{T}{N}o a\nusemtl tex\nf 1/1/1 2/2/1 3/3/2\nf -4/-4/-2 -2/-2/-1 -1/-1/-1\ng b\nusemtl flat\nf 1/1/1 3/3/2 4/4/2 2/2/1\n"),
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 1 1 1 1\nf 1 2 3\nf 1 3 4\n".to_string(),
    ];
    let mutation = prop_oneof![
        any::<usize>().prop_map(Mutation::Drop),
        any::<usize>().prop_map(Mutation::Duplicate),
        (any::<usize>(), any::<usize>()).prop_map(|(i, j)| Mutation::Swap(i, j)),
        (any::<usize>(), any::<usize>(), any::<usize>())
            .prop_map(|(i, w, h)| Mutation::Word(i, w, h)),
        (any::<usize>(), any::<usize>()).prop_map(|(i, h)| Mutation::Insert(i, h)),
    ];
    let cases = (0..seeds.len(), prop::collection::vec(mutation, 1..4));
    let mut runner = TestRunner::new(Config {
        cases: 600,
        failure_persistence: None,
        ..Config::default()
    });
    let taken = std::cell::Cell::new(0);
    runner
        .run(&cases, |(seed, mutations)| {
            let text = mutate(&seeds[seed], &mutations);
            if assert_as_tobj(dir.path(), &text) {
                taken.set(taken.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    // The mutations keep many files plain: the comparison covers both readers.
    assert!(
        taken.get() > 50,
        "only {} of 600 mutated files taken",
        taken.get()
    );
}

/// A corner read straight from the text is what `parse_corner` makes of its word; where it is
/// not read so, the cursor is left at the word for `parse_corner`.
#[test]
fn plain_corners_read_as_their_words_do() {
    use super::{parse_corner, plain_corner, Cursor};
    let words = [
        "1",
        "1/2",
        "1//3",
        "1/2/3",
        "01/002/0003",
        "0",
        "7/0/7",
        "1/",
        "1//",
        "/1",
        "//",
        "-1",
        "+1",
        "1/-2",
        "1/2/-3",
        "1/2/3/4",
        "1a",
        "1/2a",
        "1//3x",
        "123456789012345678",
        "1234567890123456789",
        "1/123456789012345678",
    ];
    let mut plain_read = 0;
    for word in words {
        for end in ["", " ", "\t5", "\n", "\r\n"] {
            let text = format!("  {word}{end}");
            let mut cursor = Cursor {
                bytes: text.as_bytes(),
                at: 0,
            };
            match plain_corner(&mut cursor) {
                Some(corner) => {
                    plain_read += 1;
                    assert_eq!(Some(corner), parse_corner(word.as_bytes()), "{text:?}");
                    assert_eq!(cursor.at, 2 + word.len(), "{text:?}");
                }
                None => {
                    assert_eq!(cursor.at, 2, "{text:?}");
                    assert_eq!(cursor.word(), word.as_bytes(), "{text:?}");
                }
            }
        }
    }
    // "1", "1/2", "1//3", "1/2/3", "01/002/0003", "0", "7/0/7" and the two 18-digit ones.
    assert_eq!(plain_read, 9 * 5);
}
