//! The measures of a fixed synthetic set against the values `python/train/tmqa_train/metrics.py`
//! (`report`, numpy 2 / scipy 1.17.1) gives for the same set, made by
//! `x = (i * 0.618..) % 1`, `y = clip(logistic(6 (x - 0.5)) + 0.08 sin(12.9898 i), 0, 1)`,
//! `ci = 0.05 + 0.03 ((7 i) % 5) / 4`, i < 120.

use tmqa_eval::Measures;

fn synthetic() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = 120;
    let x: Vec<f64> = (0..n)
        .map(|i| (i as f64 * 0.618_033_988_749_894_9) % 1.0)
        .collect();
    let y = (0..n)
        .map(|i| {
            let v = 1.0 / (1.0 + (-(x[i] - 0.5) * 6.0).exp()) + 0.08 * (i as f64 * 12.9898).sin();
            v.clamp(0.0, 1.0)
        })
        .collect();
    let ci = (0..n)
        .map(|i| 0.05 + 0.03 * ((i * 7) % 5) as f64 / 4.0)
        .collect();
    (x, y, ci)
}

fn close(name: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= 1e-9,
        "{name}: {got} against python's {want} (difference {:e})",
        got - want
    );
}

#[test]
fn every_measure_matches_python_train() {
    let (x, y, ci) = synthetic();
    let m = Measures::of(&x, &y, &ci);
    assert_eq!(m.n, 120);
    close("PLCC_logistic", m.plcc_logistic, 0.9845790157880121);
    close("PLCC_glm", m.plcc_glm, 0.9845784393137196);
    close("PLCC_raw", m.plcc_raw, 0.9762209118209887);
    close("SROCC", m.srocc, 0.9763785269452298);
    close("KROCC", m.krocc, 0.8665872981542697);
    close("RMSE", m.rmse, 0.05593812526577487);
    // the GLM is IRLS in both, to 1e-12
    close("glm a", m.glm_params[0], -2.9954485348880255);
    close("glm b", m.glm_params[1], 5.992268739037993);
    // curve_fit stops at its tolerance (1.5e-8): the same minimum, to its precision
    let want = [
        0.9982918900687886,
        0.0008020198633521533,
        0.49938884621436597,
        0.1660631641236294,
    ];
    for (k, (&got, want)) in m.logistic_params.iter().zip(want).enumerate() {
        assert!(
            (got.abs() - want).abs() < 1e-6,
            "b{}: {got} vs {want}",
            k + 1
        );
    }
    let k = m.krasula.expect("every stimulus has a CI");
    assert_eq!((k.pairs_different, k.pairs_similar), (5911, 1229));
    close("AUC_DS", k.auc_ds, 0.9144474748090712);
    close("AUC_BW", k.auc_bw, 0.9992037761047027);
    close("CC0", k.cc0, 0.9847741498900355);
}

#[test]
fn a_similarity_negated_gives_the_same_fit_and_opposite_ranks() {
    let (x, y, ci) = synthetic();
    let negated: Vec<f64> = x.iter().map(|v| -v).collect();
    let (a, b) = (Measures::of(&x, &y, &ci), Measures::of(&negated, &y, &ci));
    // the logistics fit the same curve mirrored: same PLCC and RMSE
    close("PLCC_logistic", b.plcc_logistic, a.plcc_logistic);
    close("RMSE", b.rmse, a.rmse);
    close("PLCC_glm", b.plcc_glm, a.plcc_glm);
    close("SROCC", b.srocc, -a.srocc);
    close("KROCC", b.krocc, -a.krocc);
    let (ka, kb) = (a.krasula.unwrap(), b.krasula.unwrap());
    close("AUC_DS", kb.auc_ds, ka.auc_ds);
    close("AUC_BW", kb.auc_bw, 1.0 - ka.auc_bw);
}

#[test]
fn without_confidence_intervals_there_is_no_krasula() {
    let (x, y, mut ci) = synthetic();
    ci[3] = f64::NAN;
    let m = Measures::of(&x, &y, &ci);
    assert!(m.krasula.is_none());
    assert!(m.get("AUC_BW").is_nan());
    close("SROCC", m.get("SROCC"), 0.9763785269452298);
}
