//! Helpers shared by the integration tests.

use std::path::PathBuf;

/// The repository root (two levels above this crate).
#[allow(dead_code)]
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `<repo>/../shared` when the shared data is laid out beside the checkout.
#[allow(dead_code)] // each test binary uses its own subset of these helpers
pub fn shared_dir() -> Option<PathBuf> {
    let dir = repo_root().join("../shared");
    dir.join("SPEC.md").is_file().then_some(dir)
}

#[allow(dead_code)]
pub fn load_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}
