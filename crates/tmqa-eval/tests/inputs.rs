//! The tables an evaluation reads: the MOS formats, the default metric columns, the folds,
//! and the errors bad input gets (each naming the file and line).

use std::path::{Path, PathBuf};

use tmqa_eval::data::{folds_of_table, read_folds};
use tmqa_eval::{evaluate_all, join, Direction, MosTable, Scores};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// 24 stimuli s0..s23: raw MOS 1..5 (TMQ_MOS_raw.csv's columns), CI 0.2.
fn raw_mos(dir: &Path) -> PathBuf {
    let mut text = "\"stimulus\",\"MOS\",\"sd\",\"freq\",\"CI\"\n".to_owned();
    for i in 0..24 {
        text += &format!(
            "\"s{i}\",{},0.8,40,0.2\n",
            1.0 + 4.0 * ((i * 5) % 24) as f64 / 23.0
        );
    }
    write(dir, "mos.csv", &text)
}

/// A distance that follows the MOS, a similarity, an identifier and a parameter.
fn scores(dir: &Path) -> PathBuf {
    let mut text = "stimulus,model,qp,distance,ssim,view_scores\n".to_owned();
    for i in 0..24 {
        let mos = 1.0 + 4.0 * ((i * 5) % 24) as f64 / 23.0;
        let d = (5.0 - mos) / 4.0 + 0.05 * ((i * 3) % 7) as f64 / 7.0;
        text += &format!("s{i},m{},{},{d},{},{d}\n", i % 3, 7 + i % 4, 1.0 - d / 2.0);
    }
    write(dir, "scores.csv", &text)
}

fn message(err: impl std::fmt::Display) -> String {
    err.to_string()
}

#[test]
fn mos_formats_are_normalised_as_python_train_reads_them() {
    let dir = tempfile::tempdir().unwrap();
    let raw = MosTable::read(&raw_mos(dir.path())).unwrap();
    let s0 = raw.get("s0").unwrap();
    // MOS 1 -> (5 - 1) / 4 = 1; CI 0.2 -> 0.05
    assert_eq!((s0.mos, s0.ci, s0.fold), (1.0, 0.05, None));
    let tmqa = write(
        dir.path(),
        "tmqa_mos.csv",
        "model,mos,mos_ci95,test_fold,stimulus\nm,0.25,0.4,2,a\nm,0.5,0.2,0,b\n",
    );
    let t = MosTable::read(&tmqa).unwrap();
    assert_eq!(
        t.get("a").map(|s| (s.mos, s.ci, s.fold)),
        Some((0.25, 0.1, Some(2)))
    );
    assert!(t.has_folds());
    let folds = folds_of_table(&t);
    assert_eq!(
        folds.iter().map(|f| f.name.as_str()).collect::<Vec<_>>(),
        ["k0", "k2"]
    );
    assert_eq!(folds[1].test, ["a"]);
    // the authors' fold CSV: MOS already normalised, no CI
    let fold = write(
        dir.path(),
        "f.csv",
        "\"Model\",\"stimulus\",\"MOS\",\"VP1\"\n\"m\",\"a\",0.3,5\n",
    );
    let f = MosTable::read(&fold).unwrap();
    assert_eq!(f.get("a").unwrap().mos, 0.3);
    assert!(f.get("a").unwrap().ci.is_nan());
}

#[test]
fn default_metrics_skip_identifiers_and_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let s = Scores::read(&scores(dir.path()), None).unwrap();
    let names: Vec<&str> = s.metrics.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["distance", "ssim"]);
    let chosen = Scores::read(&scores(dir.path()), Some(&["qp".to_owned()])).unwrap();
    assert_eq!(chosen.metrics[0].values[..3], [7.0, 8.0, 9.0]);
}

#[test]
fn folds_from_a_folder_split_the_scored_stimuli() {
    let dir = tempfile::tempdir().unwrap();
    let mos = MosTable::read(&raw_mos(dir.path())).unwrap();
    let scores = Scores::read(&scores(dir.path()), None).unwrap();
    let folds_dir = dir.path().join("folds");
    std::fs::create_dir(&folds_dir).unwrap();
    for k in 0..2 {
        let mut text = "\"Model\",\"stimulus\",\"MOS\"\n".to_owned();
        for i in (k..24).step_by(2) {
            text += &format!("\"m\",\"s{i}\",0.5\n");
        }
        write(&folds_dir, &format!("DB_20%_TestList_x_k{k}.csv"), &text);
        // train lists are not folds
        write(
            &folds_dir,
            &format!("DB_80%_TrainList_x_k{k}.csv"),
            "stimulus\nnope\n",
        );
    }
    let folds = read_folds(&folds_dir, &mos).unwrap();
    assert_eq!(folds.len(), 2);
    let (data, unassigned) = join(&scores, &mos, &folds, 10).unwrap();
    assert_eq!(
        (data[0].rows.len(), data[1].rows.len(), unassigned),
        (12, 12, 0)
    );
    assert_eq!(data[1].rows[..2], [1, 3]);
    let directions: Vec<Direction> = scores
        .metrics
        .iter()
        .map(|m| Direction::of_column(&m.name))
        .collect();
    assert_eq!(
        directions,
        [Direction::HigherIsWorse, Direction::HigherIsBetter]
    );
    let results = evaluate_all(&scores, &directions, &data);
    // ssim = 1 - distance / 2 oriented is the distance halved: the same ranks
    for (a, b) in results[0].folds.iter().zip(&results[1].folds) {
        assert_eq!(a.measures.srocc, b.measures.srocc);
        assert!(a.measures.srocc > 0.9, "{}", a.measures.srocc);
    }
    assert_eq!(
        results[0].summary["SROCC"].mean,
        (results[0].folds[0].measures.srocc + results[0].folds[1].measures.srocc) / 2.0
    );
    // too few scored stimuli in a fold
    let err = message(join(&scores, &mos, &folds, 13).unwrap_err());
    assert!(
        err.contains("fold k0")
            && err.contains("12 scored stimuli")
            && err.contains("TestList_x_k0.csv"),
        "{err}"
    );
}

#[test]
fn bad_input_names_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let mos_path = raw_mos(dir.path());
    let mos = MosTable::read(&mos_path).unwrap();
    let nan = write(dir.path(), "nan.csv", "stimulus,d\ns0,0.1\ns1,nan\n");
    let err = message(Scores::read(&nan, None).unwrap_err());
    assert!(
        err.contains("nan.csv") && err.contains("line 3") && err.contains("`d`"),
        "{err}"
    );
    let missing = write(dir.path(), "missing.csv", "stimulus,d\ns0,0.1\n");
    let err = message(Scores::read(&missing, Some(&["e".to_owned()])).unwrap_err());
    assert!(
        err.contains("missing.csv") && err.contains("no `e` column"),
        "{err}"
    );
    let unknown = write(dir.path(), "unknown.csv", "stimulus,d\ns0,0.1\nx9,0.2\n");
    let s = Scores::read(&unknown, None).unwrap();
    let err = message(join(&s, &mos, &[], 2).unwrap_err());
    assert!(
        err.contains("unknown.csv")
            && err.contains("line 3")
            && err.contains("x9")
            && err.contains("no MOS"),
        "{err}"
    );
    let twice = write(dir.path(), "twice.csv", "stimulus,d\ns0,0.1\ns0,0.2\n");
    let err = message(Scores::read(&twice, None).unwrap_err());
    assert!(
        err.contains("line 3") && err.contains("first on line 2"),
        "{err}"
    );
    let folds = dir.path().join("bad_folds");
    std::fs::create_dir(&folds).unwrap();
    write(&folds, "k0.csv", "stimulus\ns0\nghost\n");
    let err = message(read_folds(&folds, &mos).unwrap_err());
    assert!(
        err.contains("k0.csv") && err.contains("line 3") && err.contains("ghost"),
        "{err}"
    );
    let no_mos = write(dir.path(), "nomos.csv", "stimulus,score\na,1\n");
    let err = message(MosTable::read(&no_mos).unwrap_err());
    assert!(
        err.contains("nomos.csv") && err.contains("no MOS column"),
        "{err}"
    );
}
