//! The layout of a dataset, the authors' (paper section 3.3), which `tmqa dataset` writes and
//! `tmqa score --manifest` and `tmqa videos` read:
//!
//! ```text
//! <root>/<model>/source/<model>.obj                       the source, with its textures
//! <root>/<model>/distortions/JPEG_resize<TS>x<TS>_quality<TQ>/<model>_simpL<k>_qp<qp>_qt<qt>.obj
//! <root>/manifest.csv                                     the stimuli table
//! <root>/manifest_scores.csv                              the scores table of `tmqa score`
//! ```
//!
//! Two tables, two names: the *stimuli table* (the "manifest": one row per stimulus,
//! [`STIMULI_COLUMNS`]) and the *scores table* written beside it.

use std::path::{Path, PathBuf};

/// The stimuli table of a whole dataset, in its root.
pub const STIMULI_TABLE: &str = "manifest.csv";
/// The stimuli table's columns, in order (the authors' manifest columns plus sizes and the
/// OBJ's path relative to the root); a left-out parameter is an empty field.
pub const STIMULI_COLUMNS: [&str; 13] = [
    "stimulus",
    "model",
    "lod",
    "qp",
    "qt",
    "ts",
    "tq",
    "faces",
    "vertices",
    "mesh_bytes",
    "texture_bytes",
    "total_bytes",
    "path",
];

/// The folder of one model, `<root>/<model>`.
pub fn model_dir(root: &Path, model: &str) -> PathBuf {
    root.join(model)
}

/// `<root>/<model>/source`, the source and its textures.
pub fn source_dir(root: &Path, model: &str) -> PathBuf {
    model_dir(root, model).join("source")
}

/// `<root>/<model>/source/<model>.obj`, the reference its stimuli are scored against.
pub fn source_obj(root: &Path, model: &str) -> PathBuf {
    source_dir(root, model).join(format!("{model}.obj"))
}

/// `<root>/<model>/distortions/JPEG_resize<ts>x<ts>_quality<tq>`: the folder of the stimuli
/// sharing one texture (the meshes are hard links across these folders).
pub fn texture_dir(root: &Path, model: &str, ts: u32, tq: u8) -> PathBuf {
    model_dir(root, model)
        .join("distortions")
        .join(format!("JPEG_resize{ts}x{ts}_quality{tq}"))
}

/// `<root>/<model>/distortions/untextured`: the folder of the stimuli of a source without a
/// texture (plain or vertex-coloured), whose grid has no texture levels: TS, TQ and QT (its
/// texture coordinates, if any, map no texture) are not applicable, their columns are empty.
pub fn untextured_dir(root: &Path, model: &str) -> PathBuf {
    model_dir(root, model)
        .join("distortions")
        .join("untextured")
}

/// The scores table of the stimuli table `stimuli`, beside it: `<stem><tag>_scores.csv`,
/// `tag` naming a shard (empty for the whole table).
pub fn scores_table(stimuli: &Path, tag: &str) -> PathBuf {
    let stem = stimuli
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("manifest");
    stimuli.with_file_name(format!("{stem}{tag}_scores.csv"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::conditions;

    #[test]
    fn layout_and_tables_equal_the_conditions_file() {
        let c = conditions();
        let d = &c["dataset"];
        let root = Path::new("<root>");
        assert_eq!(
            d["source"].as_str().map(PathBuf::from),
            Some(source_obj(root, "<model>"))
        );
        let stimulus =
            texture_dir(root, "<model>", 0, 0).join("<model>_simpL<lod>_qp<qp>_qt<qt>.obj");
        let written = stimulus.to_str().unwrap().replace(
            "JPEG_resize0x0_quality0",
            "JPEG_resize<ts>x<ts>_quality<tq>",
        );
        assert_eq!(d["distortions"].as_str(), Some(written.as_str()));
        let untextured = untextured_dir(root, "<model>").join("<model>_simpL<lod>_qp<qp>.obj");
        assert_eq!(d["untextured_distortions"].as_str(), untextured.to_str());
        assert_eq!(d["stimuli_table"].as_str(), Some(STIMULI_TABLE));
        let columns: Vec<&str> = d["stimuli_columns"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(columns, STIMULI_COLUMNS);
        assert_eq!(
            scores_table(&root.join(STIMULI_TABLE), ""),
            root.join("manifest_scores.csv")
        );
        assert_eq!(
            d["scores_table"].as_str(),
            Some("<stimuli table stem>_scores.csv")
        );
    }
}
