//! `tmqa analyze`: the ANOVA's known values on a balanced table, the report's files, the join
//! of a scores table with its stimuli table, and bad input (exit code 3, the file and line
//! named; an output over an input is refused with exit code 2).

mod common;

use std::path::{Path, PathBuf};

use common::{printed_json, text, tmqa};

const LEVELS: [[u32; 2]; 5] = [[1, 10], [7, 11], [6, 10], [512, 2048], [10, 90]];
/// Mean quality gain from the first level to the second, per parameter.
const GAIN: [f64; 5] = [-0.4, 1.0, 0.2, 0.1, 0.3];
const NOISE: f64 = 0.05;

/// Two sources x the 32 cells of five two-level parameters x two replicates (+-NOISE): a
/// balanced, additive table whose Type II sums of squares are known: N d^2 / 4 for a main
/// effect of level difference d, 0 for every interaction, N NOISE^2 for the residual.
fn balanced_rows() -> Vec<(String, [u32; 5], f64)> {
    let mut rows = Vec::new();
    for model in ["alpha", "beta"] {
        for cell in 0..32u32 {
            let bits: Vec<usize> = (0..5).map(|p| ((cell >> p) & 1) as usize).collect();
            let levels: [u32; 5] = std::array::from_fn(|p| LEVELS[p][bits[p]]);
            let mean = 3.0 + (0..5).map(|p| GAIN[p] * bits[p] as f64).sum::<f64>();
            for e in [NOISE, -NOISE] {
                rows.push((model.to_owned(), levels, mean + e));
            }
        }
    }
    rows
}

fn write_mos_table(path: &Path, rows: &[(String, [u32; 5], f64)]) {
    let mut csv = String::from("model,lod,qp,qt,ts,tq,mos_raw_1to5\n");
    for (model, l, q) in rows {
        csv.push_str(&format!(
            "{model},{},{},{},{},{},{q}\n",
            l[0], l[1], l[2], l[3], l[4]
        ));
    }
    std::fs::write(path, csv).unwrap();
}

fn effect<'a>(json: &'a serde_json::Value, term: &str) -> &'a serde_json::Value {
    json["analysis"]["anova"]["effects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["term"] == term)
        .unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1e-9)
}

#[test]
fn a_balanced_table_gets_its_known_anova_and_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("mos.csv");
    let rows = balanced_rows();
    write_mos_table(&table, &rows);
    let out = dir.path().join("report");
    let json = printed_json(&tmqa(&[
        "analyze",
        table.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(json["rows"], 128);
    assert_eq!(json["quality"]["column"], "mos_raw_1to5");
    assert_eq!(json["quality"]["direction"], "higher is better");
    let n = rows.len() as f64;
    let residual_ms = n * NOISE * NOISE / (n - 16.0);
    for (p, name) in ["lod", "qp", "qt", "ts", "tq"].iter().enumerate() {
        let e = effect(&json, name);
        let ss = n * GAIN[p] * GAIN[p] / 4.0;
        assert_eq!(e["df"], 1);
        assert!(close(e["sum_sq"].as_f64().unwrap(), ss), "{name}: {e}");
        assert!(
            close(e["f"].as_f64().unwrap(), ss / residual_ms),
            "{name}: {e}"
        );
    }
    let lod_qp = effect(&json, "lod:qp");
    assert!(lod_qp["sum_sq"].as_f64().unwrap() < 1e-12, "{lod_qp}");
    assert!(close(lod_qp["p"].as_f64().unwrap(), 1.0));
    // The level means: L1 and L10 differ by the LoD's gain.
    let lod = &json["analysis"]["levels"][0];
    assert!(close(
        lod[1]["mean"].as_f64().unwrap() - lod[0]["mean"].as_f64().unwrap(),
        GAIN[0]
    ));
    for file in [
        "report.md",
        "anova.csv",
        "levels.csv",
        "lod_by_qp_qt.csv",
        "interactions.csv",
        "sensitivity.csv",
        "box_qp.png",
        "box_lod_mildest_quantization.png",
        "lod_by_qp_qt.png",
        "interaction_ts_tq.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Type II"), "{report}");
    assert!(
        report.contains("The parameters by F: qp (F = "),
        "qp has the largest effect: {report}"
    );
    let anova = std::fs::read_to_string(out.join("anova.csv")).unwrap();
    assert!(anova.starts_with("term,df,sum_sq,mean_sq,F,p,partial_eta_sq\nlod,1,"));
    assert!(anova.contains("\nResidual,112,"), "{anova}");
}

/// A stimuli table and its scores table, as `tmqa dataset` and `tmqa score --manifest` write
/// them (the scores in another order).
fn write_grid(dir: &Path) -> (PathBuf, PathBuf) {
    let rows = balanced_rows();
    let mut stimuli = String::from(
        "stimulus,model,lod,qp,qt,ts,tq,faces,vertices,mesh_bytes,texture_bytes,total_bytes,path\n",
    );
    let mut scores = String::from("stimulus,model,score,view_scores,patches,mos,metric\n");
    let mut lines = Vec::new();
    for (i, (model, l, q)) in rows.iter().enumerate() {
        let name = format!("{model}_{i}");
        stimuli.push_str(&format!(
            "{name},{model},{},{},{},{},{},10,5,1,1,2,{model}/{name}.obj\n",
            l[0], l[1], l[2], l[3], l[4]
        ));
        lines.push(format!(
            "{name},{model},{},{},64,{q},tmqa-fused\n",
            5.0 - q,
            5.0 - q
        ));
    }
    lines.reverse();
    scores.extend(lines);
    let (s, m) = (dir.join("manifest.csv"), dir.join("manifest_scores.csv"));
    std::fs::write(&s, stimuli).unwrap();
    std::fs::write(&m, scores).unwrap();
    (s, m)
}

#[test]
fn a_scores_table_is_joined_with_the_stimuli_table_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let (_, scores) = write_grid(dir.path());
    let out = dir.path().join("report");
    let json = printed_json(&tmqa(&[
        "analyze",
        scores.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(json["rows"], 128);
    assert_eq!(json["sources"], 2);
    // The scores table's `mos` is the predicted MOS, higher is better; its `score` a distance.
    assert_eq!(json["quality"]["column"], "mos");
    assert_eq!(json["quality"]["direction"], "higher is better");
    let qp = effect(&json, "qp")["sum_sq"].as_f64().unwrap();
    assert!(close(qp, 128.0 / 4.0));
    let by_score = printed_json(&tmqa(&[
        "analyze",
        scores.to_str().unwrap(),
        "--quality",
        "score",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(by_score["quality"]["direction"], "higher is worse");
    // 5 - q has the same sums of squares.
    assert!(close(
        effect(&by_score, "qp")["sum_sq"].as_f64().unwrap(),
        qp
    ));
}

/// Runs `tmqa analyze TABLE -o OUT` and returns its exit code and stderr.
fn refused(table: &Path, extra: &[&str], out: &Path) -> (Option<i32>, String) {
    let mut args = vec![
        "analyze",
        table.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let run = tmqa(&args);
    (run.status.code(), text(&run.stderr))
}

#[test]
fn bad_tables_are_refused_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let table = dir.path().join("t.csv");
    let name = table.display().to_string();

    std::fs::write(&table, "model,lod,qp,mos_raw_1to5\na,1,7,3\n").unwrap();
    let (code, err) = refused(&table, &[], &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains(&format!("{name} line 1: no parameter columns qt, ts, tq")),
        "{err}"
    );

    let mut rows = balanced_rows();
    for row in &mut rows {
        row.1[2] = 8;
    }
    write_mos_table(&table, &rows);
    let (code, err) = refused(&table, &[], &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains(&format!("{name}: `qt` has one level (8)")),
        "{err}"
    );

    let mut csv = String::from("model,lod,qp,qt,ts,tq,mos_raw_1to5\n");
    csv.push_str("a,1,7,6,512,10,3.5\na,10,11,10,2048,90,NaN\n");
    std::fs::write(&table, csv).unwrap();
    let (code, err) = refused(&table, &[], &out);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains(&format!(
            "{name} line 3: `mos_raw_1to5` is \"NaN\", not a finite number"
        )),
        "{err}"
    );

    write_mos_table(&table, &balanced_rows());
    let (code, err) = refused(
        &table,
        &["--quality", "vmaf", "--direction", "higher-is-better"],
        &out,
    );
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains(&format!("{name} line 1: no `vmaf` column")),
        "{err}"
    );
    let (code, err) = refused(&table, &["--quality", "model"], &out);
    assert_eq!(
        code,
        Some(2),
        "an unknown column's direction must be given: {err}"
    );
    assert!(!out.exists(), "nothing is written on refusal");
}

#[test]
fn a_stimulus_missing_from_the_stimuli_table_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let (_, scores) = write_grid(dir.path());
    let mut text_scores = std::fs::read_to_string(&scores).unwrap();
    text_scores.push_str("ghost,alpha,0.1,0.1,64,4.9,tmqa-fused\n");
    std::fs::write(&scores, text_scores).unwrap();
    let (code, err) = refused(&scores, &[], &dir.path().join("out"));
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("line 130: stimulus `ghost` is not in the stimuli table"),
        "{err}"
    );
}

#[test]
fn the_report_never_overwrites_an_input() {
    let dir = tempfile::tempdir().unwrap();
    // The table is named like one of the report's tables, in the output folder.
    let table = dir.path().join("levels.csv");
    write_mos_table(&table, &balanced_rows());
    let before = std::fs::read(&table).unwrap();
    let (code, err) = refused(&table, &[], dir.path());
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is an input of this command"), "{err}");
    assert_eq!(std::fs::read(&table).unwrap(), before);
    assert!(!dir.path().join("report.md").exists());
}
