//! `tmqa distort` and `tmqa dataset` end to end on a procedural source.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_ok, printed_json, text, tmqa, write_textured};

/// Writes the procedural pebble (about 4000 faces, 64 x 64 texture) as OBJ + MTL + PNG.
fn write_source(dir: &Path) -> PathBuf {
    write_textured(
        &tmqa_mesh::procedural::textured_pebble(64, 32, 64),
        dir,
        "pebble",
    )
}

#[test]
fn distort_writes_one_stimulus_and_reports_its_sizes() {
    let tmp = tempfile::tempdir().unwrap();
    let src = write_source(tmp.path());
    let out = tmp.path().join("out");
    let run = tmqa(&[
        "distort",
        src.to_str().unwrap(),
        "--lod",
        "5",
        "--qp",
        "9",
        "--qt",
        "8",
        "--ts",
        "32",
        "--tq",
        "50",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    let record = printed_json(&run);
    assert_eq!(
        record["stimulus"],
        "pebble_simpL5_qp9_qt8_decompJPEG_32x32_Q50"
    );
    assert_eq!(
        (
            record["lod"].as_u64(),
            record["qp"].as_u64(),
            record["ts"].as_u64()
        ),
        (Some(5), Some(9), Some(32))
    );
    let (mesh, texture, total) = (
        record["mesh_bytes"].as_u64().unwrap(),
        record["texture_bytes"].as_u64().unwrap(),
        record["total_bytes"].as_u64().unwrap(),
    );
    assert_eq!(mesh + texture, total);
    let stem = out.join("pebble_simpL5_qp9_qt8_decompJPEG_32x32_Q50");
    assert_eq!(
        std::fs::metadata(stem.with_extension("jpg")).unwrap().len(),
        texture
    );
    assert!(stem.with_extension("mtl").exists());
    let back = tmqa_mesh::load_obj(&stem.with_extension("obj"), Default::default()).unwrap();
    assert_eq!(
        back.triangles.len() as u64,
        record["faces"].as_u64().unwrap()
    );
    assert_eq!(
        back.materials[0]
            .texture
            .as_ref()
            .unwrap()
            .image
            .dimensions(),
        (32, 32)
    );
}

#[test]
fn distort_with_no_parameter_copies_and_prints_plainly() {
    let tmp = tempfile::tempdir().unwrap();
    let src = write_source(tmp.path());
    let out = tmp.path().join("plain");
    let run = tmqa(&[
        "distort",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--name",
        "rock",
    ]);
    assert_ok(&run);
    let stdout = text(&run.stdout);
    assert!(
        stdout.contains("stimulus   rock") && stdout.contains("total"),
        "{stdout}"
    );
    assert!(out.join("rock.obj").exists() && out.join("rock.png").exists());
}

#[test]
fn bad_parameters_and_files_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let src = write_source(tmp.path());
    let src = src.to_str().unwrap();
    let out = tmp.path().join("x");
    let out = out.to_str().unwrap();
    for (flag, value, says) in [
        ("--qp", "0", "1 to 30"),
        ("--qp", "31", "1 to 30"),
        ("--qt", "40", "1 to 30"),
        ("--ts", "0", "texture size"),
        ("--tq", "0", "1 to 100"),
        ("--lod", "11", "1 to 10"),
    ] {
        let run = tmqa(&["distort", src, flag, value, "-o", out]);
        assert_eq!(run.status.code(), Some(2), "{flag} {value}");
        assert!(
            text(&run.stderr).contains(says),
            "{flag} {value}: {}",
            text(&run.stderr)
        );
    }
    let missing = tmp.path().join("missing.obj");
    let run = tmqa(&["distort", missing.to_str().unwrap(), "-o", out]);
    assert_eq!(run.status.code(), Some(3));
    assert!(
        text(&run.stderr).contains("missing.obj"),
        "{}",
        text(&run.stderr)
    );
    let ply = tmp.path().join("mesh.ply");
    std::fs::write(&ply, "ply").unwrap();
    let run = tmqa(&["distort", ply.to_str().unwrap(), "-o", out]);
    assert_eq!(run.status.code(), Some(3));
    assert!(
        text(&run.stderr).contains("unknown mesh format"),
        "{}",
        text(&run.stderr)
    );
    let run = tmqa(&["dataset", src, "-o", out, "--shard", "2/2"]);
    assert_eq!(run.status.code(), Some(2));
}

#[test]
fn dataset_writes_a_sub_grid_with_its_manifest_and_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let src = write_source(tmp.path());
    let spec = format!("rock={}", src.display());
    let root = tmp.path().join("data");
    let root_s = root.to_str().unwrap();
    let grid = [
        "--lod", "1,10", "--qp", "7", "--qt", "6", "--ts", "16", "--tq", "90,10",
    ];
    let run = tmqa(&[&["dataset", spec.as_str(), "-o", root_s], &grid[..]].concat());
    assert_ok(&run);
    let manifest = std::fs::read_to_string(root.join("manifest.csv")).unwrap();
    assert_eq!(manifest.lines().count(), 1 + 4);
    assert!(manifest.contains("rock_simpL10_qp7_qt6_decompJPEG_16x16_Q10,rock,10,7,6,16,10,"));
    assert!(root.join("rock/source/rock.obj").exists());
    assert!(root
        .join("rock/distortions/JPEG_resize16x16_quality90/rock_simpL1_qp7_qt6.obj")
        .exists());
    let shard = tmqa(
        &[
            &["dataset", spec.as_str(), "-o", root_s, "--shard", "1/2"],
            &grid[..],
        ]
        .concat(),
    );
    assert_ok(&shard);
    let part = std::fs::read_to_string(root.join("manifest_shard1of2.csv")).unwrap();
    assert_eq!(part.lines().count(), 1 + 2);
    assert!(
        text(&shard.stderr).contains("0 meshes made"),
        "{}",
        text(&shard.stderr)
    );
}

#[test]
fn manifest_scores_carry_the_predicted_mos_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let src = write_source(tmp.path());
    let spec = format!("rock={}", src.display());
    let root = tmp.path().join("data");
    let root_s = root.to_str().unwrap();
    let made = tmqa(&[
        "dataset",
        spec.as_str(),
        "-o",
        root_s,
        "--lod",
        "1",
        "--qp",
        "7,11",
        "--qt",
        "10",
        "--ts",
        "16",
        "--tq",
        "90",
    ]);
    assert_ok(&made);
    let manifest = root.join("manifest.csv");
    let renders = tmp.path().join("renders");
    let run = tmqa(&[
        "score",
        "--manifest",
        manifest.to_str().unwrap(),
        "--save-renders",
        renders.to_str().unwrap(),
    ]);
    assert_ok(&run);
    let results = std::fs::read_to_string(root.join("manifest_scores.csv")).unwrap();
    let mut lines = results.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no {name} in {header:?}"))
    };
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    for row in &rows {
        let mos: f64 = row[column("mos")].parse().unwrap();
        assert!((1.0..=5.0).contains(&mos), "{row:?}");
        assert!(
            row[column("metric")].starts_with(tmqa_metric::model::DEFAULT_MODEL),
            "{row:?}"
        );
        assert!(row[column("silhouette_change")].parse::<f64>().unwrap() >= 0.0);
        assert!(renders.join(format!("{}_v0.png", row[0])).exists());
    }
    // coarser positions: the larger distance and the lower predicted MOS
    let by_qp = |qp: &str| {
        rows.iter()
            .find(|r| r[0].contains(&format!("_qp{qp}_")))
            .unwrap()
    };
    let (coarse, fine) = (by_qp("7"), by_qp("11"));
    assert!(
        coarse[column("score")].parse::<f64>().unwrap()
            > fine[column("score")].parse::<f64>().unwrap()
    );
    assert!(
        coarse[column("mos")].parse::<f64>().unwrap() < fine[column("mos")].parse::<f64>().unwrap()
    );
    assert!(
        renders.join("rock_ref_v0.png").exists() && renders.join("rock_ref_v0_mask.png").exists()
    );

    let again = tmqa(&["score", "--manifest", manifest.to_str().unwrap()]);
    assert!(
        text(&again.stdout).contains("scored 0 stimuli (2 already done)"),
        "{}",
        text(&again.stdout)
    );
}
