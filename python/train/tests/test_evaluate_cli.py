"""`tmqa evaluate` (crate tmqa-eval) against this package's evaluation and scipy.

Runs the built CLI ($TMQA_BIN, else target/release/tmqa or target/debug/tmqa with an
`evaluate` subcommand; skips with the reason otherwise) on score tables written here, and
holds every per-fold number to `tmqa_train.metrics.report` / `evaluate.evaluate` to 1e-9 and
the correlations to scipy.stats. Two sets: a synthetic MOS table with folds (always), and
300 stimuli of the paper's tmqa_mos.csv with the authors' folds (when ../shared exists).
"""
import csv
import json
import os
import subprocess

import numpy as np
import pytest
import scipy.stats as st
from tmqa_train import evaluate as E
from tmqa_train import metrics as M
from tmqa_train.data import read_mos_table

TOL = 1e-9
MEASURES = ["PLCC_logistic", "PLCC_glm", "PLCC_raw", "SROCC", "KROCC", "RMSE",
            "AUC_DS", "AUC_BW", "CC0"]


def tmqa_binary(repo_root):
    cands = [os.environ.get("TMQA_BIN")] if os.environ.get("TMQA_BIN") else []
    cands += [repo_root / "target" / "release" / "tmqa", repo_root / "target" / "debug" / "tmqa"]
    for c in cands:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            h = subprocess.run([str(c), "evaluate", "--help"], capture_output=True, text=True)
            if h.returncode == 0 and "--mos" in h.stdout:
                return str(c)
    reason = "no tmqa binary with `evaluate` (build it: cargo build --release -p tmqa-cli)"
    print(f"SKIP: {reason}")
    pytest.skip(reason)


def synthetic_scores(mos, seed):
    """A distance that follows the MOS (with ties) and a similarity (higher = better)."""
    rng = np.random.default_rng(seed)
    dist = np.log1p(np.exp(4 * mos - 2)) + rng.normal(0, 0.25, len(mos))
    dist[::9] = np.round(dist[::9], 1)
    ssim = 1 - 0.3 / (1 + np.exp(-(mos - 0.5) * 5)) + rng.normal(0, 0.03, len(mos))
    return {"dist": dist, "ssim": ssim}


def write_scores(path, stimuli, metrics):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stimulus", "model", "qp", *metrics])
        for i, s in enumerate(stimuli):
            w.writerow([s, "m", 7 + i % 4, *(repr(float(v[i])) for v in metrics.values())])


def run_cli(exe, *args):
    return subprocess.run([exe, "evaluate", *map(str, args)], capture_output=True, text=True)


def check_against_python(out, table, stimuli, metrics, fold_of):
    """Every metric x fold of the CLI's JSON against metrics.report on the same stimuli."""
    assert [m["metric"] for m in out["metrics"]] == list(metrics)
    worst = 0.0
    for m in out["metrics"]:
        similarity = m["direction"] == "higher_is_better"
        assert similarity == (m["metric"] == "ssim")
        for f in m["folds"]:
            idx = [i for i, s in enumerate(stimuli) if fold_of(s) == f["fold"]]
            score = np.asarray(metrics[m["metric"]])[idx]
            s = -score if similarity else score
            mos = np.array([table[stimuli[i]].mos for i in idx])
            ci = np.array([table[stimuli[i]].ci for i in idx])
            want = M.report(s, mos, ci)
            assert f["n"] == want["n"] == len(idx)
            for k in MEASURES:
                worst = max(worst, abs(f[k] - want[k]))
                assert f[k] == pytest.approx(want[k], abs=TOL), (m["metric"], f["fold"], k)
            assert (f["pairs_different"], f["pairs_similar"]) == (want["pairs_different"], want["pairs_similar"])
            np.testing.assert_allclose(f["glm_params"], want["glm_params"], atol=1e-9)
            # the correlations as scipy.stats computes them
            assert f["PLCC_raw"] == pytest.approx(st.pearsonr(s, mos)[0], abs=1e-12)
            assert f["SROCC"] == pytest.approx(st.spearmanr(s, mos)[0], abs=1e-12)
            assert f["KROCC"] == pytest.approx(st.kendalltau(s, mos)[0], abs=1e-12)
            mapped = M.logistic4(s, *f["logistic_params"])
            assert f["PLCC_logistic"] == pytest.approx(st.pearsonr(mapped, mos)[0], abs=1e-12)
    print(f"tmqa evaluate vs tmqa_train.metrics: max |difference| {worst:.2e}")
    return worst


def check_summary(out, tmp_path, stimuli, metrics, mos_csv):
    """The mean and sd over folds against evaluate.evaluate (one score CSV per metric)."""
    for m in out["metrics"]:
        one = tmp_path / f"one_{m['metric']}.csv"
        with open(one, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["stimulus", "score"])
            w.writerows(zip(stimuli, (repr(float(v)) for v in metrics[m["metric"]])))
        want = E.evaluate([one], mos_csv, similarity=m["direction"] == "higher_is_better")
        assert sorted(f["fold"] for f in m["folds"]) == sorted(want["folds"])
        for k, v in want["summary"].items():
            assert m["summary"][k]["mean"] == pytest.approx(v["mean"], abs=TOL), k
            assert m["summary"][k]["sd"] == pytest.approx(v["sd"], abs=TOL), k


def test_synthetic_folds_agree_with_python(tmp_path, repo_root):
    exe = tmqa_binary(repo_root)
    rng = np.random.default_rng(5)
    n = 240
    stimuli = [f"src{i % 12}_simpL{i % 5}_s{i}" for i in range(n)]
    mos = np.clip(rng.beta(1.3, 1.6, n), 0, 1)
    ci = rng.uniform(0.02, 0.12, n)
    mos_csv = tmp_path / "mos.csv"
    with open(mos_csv, "w", newline="") as f:  # tmqa_mos.csv's columns: mos_ci95 on 1..5
        w = csv.writer(f)
        w.writerow(["model", "mos", "mos_ci95", "test_fold", "stimulus"])
        for i, s in enumerate(stimuli):
            w.writerow([f"src{i % 12}", repr(float(mos[i])), repr(float(ci[i] * 4)), i % 12 // 3, s])
    metrics = synthetic_scores(mos, 11)
    scores_csv = tmp_path / "scores.csv"
    write_scores(scores_csv, stimuli, metrics)
    r = run_cli(exe, "--scores", scores_csv, "--mos", mos_csv, "--json", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["folds"]["names"] == ["k0", "k1", "k2", "k3"]
    table = read_mos_table(mos_csv)
    check_against_python(out, table, stimuli, metrics, lambda s: f"k{table[s].fold}")
    check_summary(out, tmp_path, stimuli, metrics, mos_csv)
    # the tables on disk hold the same numbers
    with open(tmp_path / "out" / "evaluate_summary.csv") as f:
        rows = {row["metric"]: row for row in csv.DictReader(f)}
    for m in out["metrics"]:
        assert float(rows[m["metric"]]["SROCC_mean"]) == m["summary"]["SROCC"]["mean"]
    with open(tmp_path / "out" / "evaluate_folds.csv") as f:
        assert sum(1 for _ in csv.DictReader(f)) == 2 * 4
    for name in ["bars_PLCC_glm.png", "bars_AUC_BW.png", "scatter_dist.png", "scatter_ssim.png"]:
        assert (tmp_path / "out" / name).stat().st_size > 1000


def test_tmqa_mos_with_the_authors_folds(tmp_path, repo_root, shared):
    exe = tmqa_binary(repo_root)
    mos_csv = shared / "data" / "tmqa" / "tmqa_mos.csv"
    table = read_mos_table(mos_csv)
    rng = np.random.default_rng(2)
    stimuli = sorted(rng.choice(sorted(table), 300, replace=False))
    metrics = synthetic_scores(np.array([table[s].mos for s in stimuli]), 4)
    scores_csv = tmp_path / "scores.csv"
    write_scores(scores_csv, stimuli, metrics)
    for folds in ([], ["--folds", shared / "data" / "tmqa" / "folds"]):
        r = run_cli(exe, "--scores", scores_csv, "--mos", mos_csv, "--json", *folds)
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert out["folds"]["names"] == ["k0", "k1", "k2", "k3", "k4"]
        assert sum(out["folds"]["scored"]) == 300
        check_against_python(out, table, stimuli, metrics, lambda s: f"k{table[s].fold}")
    check_summary(out, tmp_path, stimuli, metrics, mos_csv)


def test_bad_input_exit_codes(tmp_path, repo_root):
    exe = tmqa_binary(repo_root)
    mos_csv = tmp_path / "mos.csv"
    mos_csv.write_text("stimulus,MOS,sd,freq,CI\n" + "".join(f"s{i},{1 + i % 5},0.5,30,0.2\n" for i in range(20)))
    good = "stimulus,d\n" + "".join(f"s{i},{i % 7}\n" for i in range(20))
    cases = {
        "nan": ("stimulus,d\ns0,0.1\ns1,nan\n", [], 3, "line 3"),
        "unknown": (good + "ghost,1\n", [], 3, "ghost"),
        "missing": (good, ["--metrics", "e"], 3, "no `e` column"),
        "few": (good, ["--min-stimuli", "30"], 3, "fewer than the 30"),
        "direction": (good, ["--higher-is-better", "zz"], 2, "zz"),
    }
    for name, (text, extra, code, words) in cases.items():
        path = tmp_path / f"{name}.csv"
        path.write_text(text)
        r = run_cli(exe, "--scores", path, "--mos", mos_csv, *extra)
        assert r.returncode == code, (name, r.returncode, r.stderr)
        assert words in r.stderr and (code == 2 or path.name in r.stderr), (name, r.stderr)
    # an output folder whose table would overwrite the scores
    out = tmp_path / "out"
    out.mkdir()
    (out / "evaluate_folds.csv").write_text(good)
    r = run_cli(exe, "--scores", out / "evaluate_folds.csv", "--mos", mos_csv, "-o", out)
    assert r.returncode == 2 and "is an input" in r.stderr, r.stderr
    assert (out / "evaluate_folds.csv").read_text() == good
