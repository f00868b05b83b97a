//! `tmqa dataset` of sources without a texture, plain and vertex-coloured, through the whole
//! chain: the grid has no texture levels (one `distortions/untextured` folder, `qt`, `ts`,
//! `tq` empty, no texture bytes), as OBJ and GLB, whole and sharded then merged, and every
//! stimulus scored.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use common::{ok, text, tmqa};

/// A bumpy grid of `n` x `n` quads as OBJ text, with per-vertex colours when `coloured`.
fn grid_obj(n: usize, coloured: bool) -> String {
    let mut obj = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (
                i as f64 / n as f64 * 2.0 - 1.0,
                j as f64 / n as f64 * 2.0 - 1.0,
            );
            let z = 0.25 * (3.0 * x).sin() * (2.0 * y).cos();
            obj += &format!("v {x} {y} {z}");
            if coloured {
                obj += &format!(" {:.3} {:.3} 0.5", (x + 1.0) / 2.0, (y + 1.0) / 2.0);
            }
            obj.push('\n');
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            obj += &format!("f {a} {} {} {}\n", a + 1, a + n + 2, a + n + 1);
        }
    }
    obj
}

fn sources(dir: &Path) -> [String; 2] {
    std::fs::write(dir.join("plain.obj"), grid_obj(40, false)).unwrap();
    std::fs::write(dir.join("coloured.obj"), grid_obj(40, true)).unwrap();
    ["plain.obj", "coloured.obj"].map(|f| dir.join(f).to_str().unwrap().to_owned())
}

/// The rows of a CSV as column -> value maps.
fn rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let csv = std::fs::read_to_string(path).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

const GRID: [&str; 4] = ["--lod", "1,5", "--qp", "7,11"];

#[test]
fn untextured_and_vertex_coloured_sources_make_a_grid_without_texture_levels_and_are_scored() {
    let dir = tempfile::tempdir().unwrap();
    let [plain, coloured] = sources(dir.path());
    let root = dir.path().join("ds");
    let root_arg = root.to_str().unwrap();
    let mut args = vec!["dataset", &plain, &coloured, "-o", root_arg];
    args.extend(GRID);
    ok(tmqa(&args));
    let manifest = rows(&root.join("manifest.csv"));
    let names: Vec<&str> = manifest.iter().map(|r| r["stimulus"].as_str()).collect();
    assert_eq!(
        names,
        [
            "plain_simpL1_qp7",
            "plain_simpL1_qp11",
            "plain_simpL5_qp7",
            "plain_simpL5_qp11",
            "coloured_simpL1_qp7",
            "coloured_simpL1_qp11",
            "coloured_simpL5_qp7",
            "coloured_simpL5_qp11",
        ]
    );
    for row in &manifest {
        for absent in ["qt", "ts", "tq"] {
            assert_eq!(row[absent], "", "{row:?}");
        }
        assert_eq!(row["texture_bytes"], "0");
        assert_eq!(row["total_bytes"], row["mesh_bytes"]);
        let expected = format!(
            "{}/distortions/untextured/{}.obj",
            row["model"], row["stimulus"]
        );
        assert_eq!(row["path"], expected);
        assert!(root.join(&row["path"]).is_file());
    }
    // The paper's face targets from the source's 3200: f0 - k (f0 - 2000) / 10.
    let faces = |name: &str| -> usize {
        manifest.iter().find(|r| r["stimulus"] == name).unwrap()["faces"]
            .parse()
            .unwrap()
    };
    assert_eq!(faces("plain_simpL1_qp7"), 3080);
    assert_eq!(faces("coloured_simpL5_qp11"), 2600);
    // No texture folder: nothing of the texture levels was made.
    for model in ["plain", "coloured"] {
        let folders: Vec<String> = std::fs::read_dir(root.join(model).join("distortions"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(folders, ["untextured"]);
    }
    // The vertex colours survive into the stimulus (`v x y z r g b`).
    let stimulus = std::fs::read_to_string(root.join(&manifest[5]["path"])).unwrap();
    let vertex = stimulus.lines().find(|l| l.starts_with("v ")).unwrap();
    assert_eq!(vertex.split_whitespace().count(), 7, "{vertex}");

    let manifest_path = root.join("manifest.csv");
    ok(tmqa(&[
        "score",
        "--manifest",
        manifest_path.to_str().unwrap(),
    ]));
    let scores = rows(&root.join("manifest_scores.csv"));
    assert_eq!(scores.len(), 8);
    let score = |name: &str| -> f64 {
        scores.iter().find(|r| r["stimulus"] == name).unwrap()["score"]
            .parse()
            .unwrap()
    };
    for model in ["plain", "coloured"] {
        for lod in [1, 5] {
            // 7 position bits distort more than 11.
            let (coarse, fine) = (
                score(&format!("{model}_simpL{lod}_qp7")),
                score(&format!("{model}_simpL{lod}_qp11")),
            );
            assert!(
                coarse > fine && fine >= 0.0,
                "{model} L{lod}: {coarse} vs {fine}"
            );
        }
    }
}

#[test]
fn untextured_sources_make_glb_stimuli_and_sharded_grids_that_merge() {
    let dir = tempfile::tempdir().unwrap();
    let [plain, coloured] = sources(dir.path());
    let glb_root = dir.path().join("glb");
    let mut args = vec![
        "dataset",
        &plain,
        &coloured,
        "-o",
        glb_root.to_str().unwrap(),
        "--format",
        "glb",
    ];
    args.extend(GRID);
    ok(tmqa(&args));
    let manifest = rows(&glb_root.join("manifest.csv"));
    assert_eq!(manifest.len(), 8);
    for row in &manifest {
        assert!(row["path"].ends_with(".glb") && row["path"].contains("/untextured/"));
        let size = std::fs::metadata(glb_root.join(&row["path"]))
            .unwrap()
            .len();
        assert_eq!(row["total_bytes"], size.to_string());
    }

    let root = dir.path().join("sharded");
    let root_arg = root.to_str().unwrap();
    for shard in ["0/2", "1/2"] {
        let mut args = vec![
            "dataset", &plain, &coloured, "-o", root_arg, "--shard", shard,
        ];
        args.extend(GRID);
        ok(tmqa(&args));
    }
    let merged = ok(tmqa(&["merge", root_arg]));
    assert!(text(&merged.stdout).contains("merged 2 grid shards: 8 stimuli"));
    let names = |path: &Path| -> Vec<String> {
        rows(path)
            .into_iter()
            .map(|r| r["stimulus"].clone())
            .collect()
    };
    let mut whole = names(&glb_root.join("manifest.csv"));
    let mut parts = names(&root.join("manifest.csv"));
    whole.sort();
    parts.sort();
    assert_eq!(whole, parts);
}
