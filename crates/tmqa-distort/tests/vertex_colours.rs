//! A vertex-coloured stimulus: simplified, quantized (colours with the positions), encoded
//! with Draco's COLOR attribute and written as OBJ `v x y z r g b`; a mesh without colours
//! is written as before.

use tmqa_distort::{Distortion, LevelOfDetail, QuantizationBits};
use tmqa_mesh::{load_obj, procedural, LoadOptions};

#[test]
fn a_coloured_stimulus_keeps_its_colours_in_its_file_and_its_draco_size() {
    let source = procedural::coloured_pebble(64, 32);
    let distortion = Distortion {
        lod: Some(LevelOfDetail::new(5).unwrap()),
        qp: Some(QuantizationBits::new(10).unwrap()),
        ..Default::default()
    };
    let stimulus = tmqa_distort::stimulus::Stimulus::make(&source, "pebble", distortion).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let obj = stimulus.write(dir.path()).unwrap();
    let read = load_obj(&obj, LoadOptions::default()).unwrap();
    let mesh = &stimulus.mesh.mesh;
    assert_eq!(read.colors.len(), mesh.colors.len());
    assert!(!mesh.colors.is_empty());
    for (p, c) in mesh.positions.iter().zip(&mesh.colors) {
        let i = read.positions.iter().position(|q| q == p).unwrap();
        assert!(
            (read.colors[i] - *c).abs().max_element() < 1e-5,
            "{c} != {}",
            read.colors[i]
        );
    }
    let text = std::fs::read_to_string(&obj).unwrap();
    let first_vertex = text.lines().find(|l| l.starts_with("v ")).unwrap();
    assert_eq!(first_vertex.split_whitespace().count(), 7, "{first_vertex}");

    // The same stimulus without colours: a smaller Draco stream, plain `v x y z` lines.
    let mut plain = source.clone();
    plain.colors.clear();
    let plain_stimulus =
        tmqa_distort::stimulus::Stimulus::make(&plain, "pebble", distortion).unwrap();
    println!(
        "Draco bytes at L5 qp 10: {} with colours, {} without",
        stimulus.mesh.draco_bytes, plain_stimulus.mesh.draco_bytes
    );
    assert!(stimulus.mesh.draco_bytes > plain_stimulus.mesh.draco_bytes);
    let plain_obj = plain_stimulus.write(&dir.path().join("plain")).unwrap();
    let plain_text = std::fs::read_to_string(plain_obj).unwrap();
    assert!(plain_text
        .lines()
        .filter(|l| l.starts_with("v "))
        .all(|l| l.split_whitespace().count() == 4));
}
