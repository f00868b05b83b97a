//! `tmqa score --fail-below MOS` / `--fail-above SCORE`: exit 5 after printing when the
//! stimulus is worse than asked, 0 when it is not; with `--manifest`, 5 when any row is,
//! naming exactly the failing rows, the scores table written all the same.

mod common;

use std::path::Path;

use common::{printed_json, text, tmqa, write_textured};
use tmqa_mesh::procedural::textured_pebble;

fn sources(dir: &Path) -> (String, String) {
    let reference = write_textured(&textured_pebble(64, 32, 256), dir, "reference");
    let distorted = write_textured(&textured_pebble(12, 6, 256), dir, "coarse");
    (
        reference.to_str().unwrap().to_owned(),
        distorted.to_str().unwrap().to_owned(),
    )
}

#[test]
fn one_stimulus_fails_below_its_mos_and_above_its_score_with_exit_5() {
    let dir = tempfile::tempdir().unwrap();
    let (reference, distorted) = sources(dir.path());
    let json = printed_json(&tmqa(&["score", "--json", &reference, &distorted]));
    let (mos, score) = (
        json["mos"].as_f64().unwrap(),
        json["score"].as_f64().unwrap(),
    );
    let run = |extra: &[&str]| {
        let mut args = vec!["score", &reference, &distorted];
        args.extend_from_slice(extra);
        tmqa(&args)
    };
    let (above, below) = (format!("{}", mos + 0.01), format!("{}", mos - 0.01));
    let failed = run(&["--fail-below", &above]);
    assert_eq!(failed.status.code(), Some(5), "{}", text(&failed.stderr));
    assert!(
        text(&failed.stdout).contains("score "),
        "the score is printed first"
    );
    assert!(text(&failed.stderr).contains("is below --fail-below"));
    assert_eq!(run(&["--fail-below", &below]).status.code(), Some(0));
    let (lower, higher) = (format!("{}", score - 1e-3), format!("{}", score + 1e-3));
    let failed = run(&["--fail-above", &lower, "--json"]);
    assert_eq!(failed.status.code(), Some(5));
    let printed: serde_json::Value = serde_json::from_slice(&failed.stdout).unwrap();
    assert_eq!(printed["gate"]["passed"], false);
    assert_eq!(run(&["--fail-above", &higher]).status.code(), Some(0));
    // A model without a MOS mapping cannot gate on a MOS: refused as usage.
    let refused = run(&["--fail-below", "3", "--model", "lpips-alex"]);
    if printed_json(&tmqa(&[
        "score",
        "--json",
        "--model",
        "lpips-alex",
        &reference,
        &reference,
    ]))["mos"]
        .is_null()
    {
        assert_eq!(refused.status.code(), Some(2), "{}", text(&refused.stderr));
    }
}

#[test]
fn a_manifest_fails_when_any_row_does_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let (reference, _) = sources(dir.path());
    let grid = dir.path().join("grid");
    let made = tmqa(&[
        "dataset",
        &reference,
        "-o",
        grid.to_str().unwrap(),
        "--lod",
        "1,10",
        "--qp",
        "11",
        "--qt",
        "10",
        "--ts",
        "256",
        "--tq",
        "90",
    ]);
    assert!(made.status.success(), "{}", text(&made.stderr));
    let manifest = grid.join("manifest.csv");
    let scored = printed_json(&tmqa(&[
        "score",
        "--json",
        "--manifest",
        manifest.to_str().unwrap(),
    ]));
    let results = scored["summary"]["results"].as_str().unwrap().to_owned();
    let table = std::fs::read_to_string(&results).unwrap();
    let mut rows: Vec<(String, f64)> = Vec::new();
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let (s, m) = (
        header.iter().position(|c| *c == "stimulus").unwrap(),
        header.iter().position(|c| *c == "mos").unwrap(),
    );
    for line in table.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        rows.push((f[s].to_owned(), f[m].parse().unwrap()));
    }
    rows.sort_by(|a, b| a.1.total_cmp(&b.1));
    assert_eq!(rows.len(), 2);
    let between = format!("{}", (rows[0].1 + rows[1].1) / 2.0);
    std::fs::remove_file(&results).unwrap();
    let run = tmqa(&[
        "score",
        "--manifest",
        manifest.to_str().unwrap(),
        "--fail-below",
        &between,
    ]);
    assert_eq!(run.status.code(), Some(5), "{}", text(&run.stderr));
    let said = text(&run.stderr);
    assert!(said.contains("1 of 2 stimuli fail"), "{said}");
    assert!(
        said.contains(&rows[0].0) && !said.contains(&rows[1].0),
        "{said}"
    );
    assert!(Path::new(&results).is_file(), "the scores table is written");
    let low = format!("{}", rows[0].1 - 0.01);
    let passed = tmqa(&[
        "score",
        "--manifest",
        manifest.to_str().unwrap(),
        "--fail-below",
        &low,
    ]);
    assert_eq!(passed.status.code(), Some(0), "{}", text(&passed.stderr));
}
