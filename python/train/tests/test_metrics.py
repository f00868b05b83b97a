"""Metric code against scipy / statsmodels and a hand-computed Krasula case."""
import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.stats as st
import statsmodels.api as sm
from tmqa_train import metrics as M


@pytest.fixture
def data():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, 300)
    y = np.clip(1 / (1 + np.exp(-(x - 0.5) * 6)) + rng.normal(0, 0.08, 300), 0, 1)
    x[::7] = np.round(x[::7], 1)  # some ties
    y[::11] = np.round(y[::11], 1)
    return x, y


def test_correlations_vs_scipy(data):
    x, y = data
    assert M.pearson(x, y) == pytest.approx(st.pearsonr(x, y)[0], abs=1e-12)
    assert M.srocc(x, y) == pytest.approx(st.spearmanr(x, y)[0], abs=1e-12)
    assert M.krocc(x, y) == pytest.approx(st.kendalltau(x, y)[0], abs=1e-12)  # tau-b


def test_glm_vs_statsmodels(data):
    x, y = data
    ref = sm.GLM(y, sm.add_constant(x), family=sm.families.Binomial()).fit()
    np.testing.assert_allclose(M.fit_glm_logit(x, y), ref.params, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(M.glm_predict(M.fit_glm_logit(x, y), x), ref.fittedvalues, atol=1e-9)


def test_logistic_recovers_parameters():
    x = np.linspace(-3, 3, 200)
    y = M.logistic4(x, 0.9, 0.1, 0.4, 0.7)
    b = M.fit_logistic4(x, y)
    np.testing.assert_allclose(M.logistic4(x, *b), y, atol=1e-6)
    r = M.report(x, y)
    assert r["PLCC_logistic"] == pytest.approx(1.0, abs=1e-9) and r["RMSE"] < 1e-6


def test_auc_vs_bruteforce():
    rng = np.random.default_rng(0)
    pos, neg = rng.integers(0, 5, 40).astype(float), rng.integers(0, 5, 30).astype(float)
    brute = np.mean([(p > n) + 0.5 * (p == n) for p in pos for n in neg])
    assert M.auc(pos, neg) == pytest.approx(brute, abs=1e-12)


def test_krasula_hand_case():
    # pairs: (0,1) similar (0.1 < sqrt(.05^2 + .1^2) = 0.112), the five others different
    mos = [0.1, 0.2, 0.6, 0.9]
    ci = [0.05, 0.1, 0.05, 0.05]
    score = [0.2, 0.55, 0.5, 0.8]
    r = M.krasula(score, mos, ci)
    assert (r["pairs_different"], r["pairs_similar"]) == (5, 1)
    # |d score|: similar 0.35; different 0.3, 0.6, 0.05, 0.25, 0.3 -> only 0.6 above: 1/5
    assert r["AUC_DS"] == pytest.approx(0.2)
    # score(worse) - score(better): 0.3, 0.6, -0.05, 0.25, 0.3 -> 4 of 5 right
    assert r["CC0"] == pytest.approx(0.8)
    # vs their negatives: 24 of 25 comparisons won (-0.05 loses only to +0.05)
    assert r["AUC_BW"] == pytest.approx(24 / 25)


def test_eval_command_on_any_scores_csv(tmp_path):
    rng = np.random.default_rng(1)
    rows = ["stimulus,score,mos,ci,fold"]
    for k in range(3):
        for i in range(40):
            mos = rng.uniform(0, 1)
            rows.append(f"s{k}_{i},{40 - 30 * mos + rng.normal(0, 2):.5f},{mos:.5f},0.05,{k}")  # PSNR-like
    (tmp_path / "psnr.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "eval"
    subprocess.run([sys.executable, "-m", "tmqa_train", "eval", str(tmp_path / "psnr.csv"), "--similarity",
                    "--out", str(out), "--label", "PSNR"], check=True, capture_output=True)
    res = json.loads((out / "metrics.json").read_text())
    assert set(res["folds"]) == {"k0", "k1", "k2"}
    assert res["summary"]["SROCC"]["mean"] > 0.9 and res["summary"]["AUC_BW"]["mean"] > 0.9
    assert all((out / f"scatter_k{k}.png").stat().st_size > 1000 for k in range(3))
