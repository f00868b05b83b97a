//! The comparison panel as a user reaches it: `tmqa score --metrics=LIST` on images, meshes
//! and manifests, `tmqa select --pivot hdrvdp2`, and the errors of a bad list.

mod common;

use std::path::{Path, PathBuf};

use common::{command, ok, printed_json, text, tmqa, write_textured};
use tmqa_conditions::viewing::STUDY_SCREEN;

fn vectors(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tmqa-metric/tests/vectors")
        .join(name)
}

fn rgb(path: &Path) -> image::RgbImage {
    image::open(path).unwrap().to_rgb8()
}

fn panel_entry<'a>(json: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    json["panel"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == name)
        .unwrap_or_else(|| panic!("no {name} in {}", json["panel"]))
}

#[test]
fn image_panel_values_are_the_libraries_with_their_descriptions() {
    let (reference, distorted) = (vectors("blur_ref.png"), vectors("blur_dist.png"));
    let run = command(&[
        "score",
        "--images",
        "--json",
        "--backend",
        "tract",
        "--metrics=vif-p,icid,hdrvdp2,ssim,gmsd",
    ])
    .arg(&reference)
    .arg(&distorted)
    .output()
    .unwrap();
    let json = printed_json(&run);
    // Listed in the panel's order, whatever the order given.
    let names: Vec<&str> = json["panel"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["ssim", "hdrvdp2", "icid", "gmsd", "vif-p"]);
    let (r, d) = (rgb(&reference), rgb(&distorted));

    // HDR-VDP-2 is not symmetric: the distorted image is its test, on the study's screen.
    let hdrvdp = panel_entry(&json, "hdrvdp2");
    let expected = tmqa_hdrvdp::hdrvdp(
        &d,
        &r,
        &tmqa_hdrvdp::Display::srgb(STUDY_SCREEN.pixels_per_degree),
    )
    .unwrap();
    assert_eq!(hdrvdp["value"].as_f64(), Some(expected.q));
    assert_eq!(hdrvdp["views"][0].as_f64(), Some(expected.q));
    assert_eq!(hdrvdp["details"][0]["p_det"].as_f64(), Some(expected.p_det));
    assert_eq!(hdrvdp["direction"], "higher_is_better");
    assert_eq!(
        hdrvdp["parameters"]["display"]["pixels_per_degree"].as_f64(),
        Some(STUDY_SCREEN.pixels_per_degree)
    );
    assert!(hdrvdp["version"]
        .as_str()
        .unwrap()
        .contains(tmqa_hdrvdp::VERSION));

    let icid = panel_entry(&json, "icid");
    assert_eq!(
        icid["value"].as_f64(),
        Some(tmqa_metric::icid::icid(&r, &d).unwrap())
    );
    assert_eq!(icid["direction"], "higher_is_worse");
    assert_eq!(
        panel_entry(&json, "gmsd")["value"].as_f64(),
        Some(tmqa_metric::gmsd::gmsd(&r, &d).unwrap())
    );
    assert_eq!(
        panel_entry(&json, "vif-p")["value"].as_f64(),
        Some(tmqa_metric::vif::vif_p(&r, &d).unwrap())
    );
    assert_eq!(panel_entry(&json, "vif-p")["direction"], "higher_is_better");
    assert_eq!(
        panel_entry(&json, "ssim")["value"].as_f64(),
        json["baselines"][0]["ssim"].as_f64()
    );

    // Identical images: HDR-VDP-2's Q is at its best (100), iCID is 0 (to rounding: its
    // terms are 1 - a product of similarities).
    let same = command(&[
        "score",
        "--images",
        "--json",
        "--backend",
        "tract",
        "--metrics=hdrvdp2,icid",
    ])
    .arg(&reference)
    .arg(&reference)
    .output()
    .unwrap();
    let json = printed_json(&same);
    assert_eq!(panel_entry(&json, "hdrvdp2")["value"].as_f64(), Some(100.0));
    let icid = panel_entry(&json, "icid")["value"].as_f64().unwrap();
    assert!(icid.abs() < 1e-12, "{icid}");
}

#[test]
fn a_bare_metrics_flag_keeps_its_output_and_adds_no_panel() {
    let run = command(&[
        "score",
        "--images",
        "--json",
        "--backend",
        "tract",
        "--metrics",
    ])
    .arg(vectors("blur_ref.png"))
    .arg(vectors("blur_dist.png"))
    .output()
    .unwrap();
    let json = printed_json(&run);
    assert!(json.get("panel").is_none(), "{json}");
    assert!(json["baselines"][0]["psnr"].as_f64().unwrap() > 10.0);
}

#[test]
fn detection_maps_are_written_where_asked() {
    let dir = tempfile::tempdir().unwrap();
    let maps = dir.path().join("maps");
    let run = command(&[
        "score",
        "--images",
        "--json",
        "--backend",
        "tract",
        "--metrics=hdrvdp2",
        "--metric-maps",
    ])
    .arg(&maps)
    .arg(vectors("blur_ref.png"))
    .arg(vectors("blur_dist.png"))
    .output()
    .unwrap();
    let json = printed_json(&run);
    let path = maps.join("hdrvdp2_pmap_v0.png");
    assert_eq!(json["metric_maps"][0].as_str(), path.to_str());
    let map = image::open(&path).unwrap().to_luma8();
    assert_eq!(map.dimensions(), (220, 190));
    // P_det is the map's maximum.
    let p_det = panel_entry(&json, "hdrvdp2")["details"][0]["p_det"]
        .as_f64()
        .unwrap();
    let brightest = map.pixels().map(|p| p.0[0]).max().unwrap();
    assert_eq!(brightest, (p_det * 255.0).round() as u8);
}

#[test]
fn a_map_named_like_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("hdrvdp2_pmap_v0.png");
    std::fs::copy(vectors("blur_ref.png"), &reference).unwrap();
    let before = std::fs::read(&reference).unwrap();
    let run = command(&["score", "--images", "--metrics=hdrvdp2", "--metric-maps"])
        .arg(dir.path())
        .arg(&reference)
        .arg(vectors("blur_dist.png"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2), "{}", text(&run.stderr));
    assert!(text(&run.stderr).contains("is an input of this command"));
    assert_eq!(std::fs::read(&reference).unwrap(), before);
}

#[test]
fn bad_metric_lists_and_pairs_are_refused_with_their_codes() {
    let unknown = command(&["score", "--images", "--metrics=hdrvdp3"])
        .arg(vectors("blur_ref.png"))
        .arg(vectors("blur_dist.png"))
        .output()
        .unwrap();
    assert_eq!(unknown.status.code(), Some(2));
    let stderr = text(&unknown.stderr);
    assert!(
        stderr.contains("no metric \"hdrvdp3\"")
            && stderr.contains("hdrvdp2, icid, gmsd, vif-p, cmdm"),
        "{stderr}"
    );

    let mesh_metric = command(&["score", "--images", "--metrics=cmdm"])
        .arg(vectors("blur_ref.png"))
        .arg(vectors("blur_dist.png"))
        .output()
        .unwrap();
    assert_eq!(mesh_metric.status.code(), Some(2));
    assert!(
        text(&mesh_metric.stderr).contains("cmdm compares meshes"),
        "{}",
        text(&mesh_metric.stderr)
    );

    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small.png");
    image::RgbImage::new(100, 90).save(&small).unwrap();
    let sizes = command(&["score", "--images", "--metrics=hdrvdp2"])
        .arg(vectors("blur_ref.png"))
        .arg(&small)
        .output()
        .unwrap();
    assert_eq!(sizes.status.code(), Some(3));
    assert!(
        text(&sizes.stderr).contains("images must have one size"),
        "{}",
        text(&sizes.stderr)
    );
}

/// A two-stimulus dataset of the built-in pebble: its manifest.
fn pebble_dataset(dir: &Path) -> PathBuf {
    let source = write_textured(&tmqa_mesh::procedural::builtin_pebble(), dir, "pebble");
    let root = dir.join("data");
    ok(tmqa(&[
        "dataset",
        source.to_str().unwrap(),
        "-o",
        root.to_str().unwrap(),
        "--lod",
        "5",
        "--qp",
        "7,11",
        "--qt",
        "10",
        "--ts",
        "512",
        "--tq",
        "90",
    ]));
    root.join("manifest.csv")
}

#[test]
fn manifest_scoring_adds_a_column_per_metric_and_refuses_mixed_reruns() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = pebble_dataset(dir.path());
    ok(tmqa(&[
        "score",
        "--manifest",
        manifest.to_str().unwrap(),
        "--backend",
        "tract",
        "--metrics=hdrvdp2,icid",
    ]));
    let scores = std::fs::read_to_string(manifest.with_file_name("manifest_scores.csv")).unwrap();
    let mut lines = scores.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[header.len() - 3..], ["hdrvdp2", "icid", "metric"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    // qp 7 is the coarser quantization: HDR-VDP-2 sees it as worse (lower Q), iCID as worse
    // (higher).
    let value = |stimulus: &str, name: &str| -> f64 {
        let row = rows.iter().find(|r| r[0].contains(stimulus)).unwrap();
        row[column(name)].parse().unwrap()
    };
    assert!(
        value("qp7", "hdrvdp2") < value("qp11", "hdrvdp2"),
        "{scores}"
    );
    assert!(value("qp7", "icid") > value("qp11", "icid"), "{scores}");
    assert!(
        rows[0][column("metric")].ends_with(" +hdrvdp2 +icid"),
        "{scores}"
    );

    // The same file without the panel would mix rows of other columns: refused.
    let rerun = tmqa(&[
        "score",
        "--manifest",
        manifest.to_str().unwrap(),
        "--backend",
        "tract",
    ]);
    assert_eq!(rerun.status.code(), Some(3), "{}", text(&rerun.stderr));
    assert!(text(&rerun.stderr).contains("another metric"));

    // The paper's pivot, without a calibration: ranked in its own direction.
    let selection = dir.path().join("selection.csv");
    let run = tmqa(&[
        "select",
        "--manifest",
        manifest.to_str().unwrap(),
        "--pivot",
        "hdrvdp2",
        "--other",
        "icid",
        "--n",
        "1",
        "--neighbours",
        "2",
        "--json",
        "-o",
        selection.to_str().unwrap(),
    ]);
    let json = printed_json(&run);
    assert_eq!(
        json["pivot"]["mapping"],
        serde_json::json!({"kind": "directed_rank", "higher_is_better": true})
    );
    let chosen = std::fs::read_to_string(&selection).unwrap();
    let header: Vec<&str> = chosen.lines().next().unwrap().split(',').collect();
    let pseudo = header.iter().position(|h| *h == "pseudo_mos").unwrap();
    // The qp 11 stimulus has the higher Q, so the pivot's top pseudo-MOS, 5.
    let row: Vec<&str> = chosen
        .lines()
        .find(|l| l.contains("qp11"))
        .unwrap()
        .split(',')
        .collect();
    assert_eq!(row[pseudo], "5.000000", "{chosen}");
}
