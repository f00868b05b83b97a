//! A model that does not follow the contract is refused with an error naming the file.

use std::path::{Path, PathBuf};

use tmqa_metric::{BackendChoice, Metric, MetricError};

fn embedded_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("models/lpips-alex-v0.1")
        .join(name)
}

fn load_error(dir: &Path) -> MetricError {
    match Metric::load(Some(dir.to_str().unwrap()), BackendChoice::Tract) {
        Ok(_) => panic!("{} loaded", dir.display()),
        Err(err) => err,
    }
}

#[test]
fn model_directory_or_file_inside_it_loads() {
    let dir = embedded_file("features.onnx")
        .parent()
        .unwrap()
        .to_path_buf();
    let from_dir = Metric::load(Some(dir.to_str().unwrap()), BackendChoice::Tract).unwrap();
    let from_file = Metric::load(
        Some(dir.join("head.onnx").to_str().unwrap()),
        BackendChoice::Tract,
    )
    .unwrap();
    assert_eq!(from_dir.model.name, "lpips-alex-v0.1");
    assert_eq!(from_file.model.source, dir.display().to_string());
}

#[test]
fn garbage_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("features.onnx"),
        b"this is not a protobuf model",
    )
    .unwrap();
    std::fs::copy(embedded_file("head.onnx"), dir.path().join("head.onnx")).unwrap();
    let err = load_error(dir.path());
    assert!(err.is_bad_input());
    let message = err.to_string();
    assert!(
        message.contains(&dir.path().join("features.onnx").display().to_string()),
        "{message}"
    );
    assert!(message.contains("not a readable ONNX model"), "{message}");
}

#[test]
fn swapped_graphs_are_caught_by_their_inputs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(embedded_file("head.onnx"), dir.path().join("features.onnx")).unwrap();
    std::fs::copy(embedded_file("features.onnx"), dir.path().join("head.onnx")).unwrap();
    let message = load_error(dir.path()).to_string();
    assert!(
        message.contains("features.onnx") && message.contains("is not a features graph"),
        "{message}"
    );
    assert!(
        message.contains("ref_f0"),
        "says which inputs it found: {message}"
    );
}

#[test]
fn missing_graph_is_named() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        embedded_file("features.onnx"),
        dir.path().join("features.onnx"),
    )
    .unwrap();
    let message = load_error(dir.path()).to_string();
    assert!(
        message.contains(&dir.path().join("head.onnx").display().to_string())
            && message.contains("cannot read"),
        "{message}"
    );
}
