"""Training mechanics: the sampling rule, the lr schedule, clamping, exact resume, CLI."""
import subprocess
import sys

import numpy as np
import pytest
import torch
from synthetic import make_dataset
from tmqa_train.data import PatchStore, Stimulus, patchify, read_split, sample_patches
from tmqa_train.train import TrainConfig, epoch_plan, load_checkpoint, lr_at_epoch, train


def test_sampling_rule():
    rng = np.random.default_rng(0)
    idx = sample_patches(13, 150, rng)          # 11 full passes + 7 random distinct
    counts = np.bincount(idx, minlength=13)
    assert len(idx) == 150 and counts.min() == 11 and counts.max() == 12 and (counts == 12).sum() == 7
    idx = sample_patches(200, 150, rng)         # more patches than N_p: 150 distinct
    assert len(set(idx.tolist())) == 150
    assert sorted(sample_patches(150, 150, rng).tolist()) == list(range(150))


def test_lr_schedule_is_the_authors():
    cfg = TrainConfig(out="x")
    lrs = [lr_at_epoch(cfg, e) / 1e-4 for e in range(1, 11)]
    np.testing.assert_allclose(lrs, [1, 1, 1, 1, 1, 1, 0.8, 0.6, 0.4, 0.2])


def test_epoch_plan_views():
    s = Stimulus("a", "m", 0.5, [3, 2, 4, 1])
    main = epoch_plan(TrainConfig(out="x", n_patches=5), [s], 1)[0][0][1]
    assert set(main) <= {1, 2, 3} and len(main) == 5
    vi = epoch_plan(TrainConfig(out="x", n_patches=20, view_independent=True), [s], 1)[0][0][1]
    assert set(vi) == set(range(1, 11))


def small_data(tmp_path):
    csv_path = patchify(make_dataset(tmp_path / "raw", 2, size=96), tmp_path / "layout")
    return PatchStore(tmp_path / "layout"), read_split(csv_path)


@pytest.mark.parametrize("cache_features", [True, False])
def test_resume_is_exact_and_heads_stay_non_negative(tmp_path, cache_features):
    store, stims = small_data(tmp_path)
    kw = dict(epochs=2, epochs_decay=1, n_patches=4, save_every=1, cache_features=cache_features,
              progress=False, device="cpu")
    full = train(TrainConfig(out=str(tmp_path / "a"), **kw), store, stims)
    train(TrainConfig(out=str(tmp_path / "b"), max_steps=7, **kw), store, stims)  # interrupted run
    resumed = train(TrainConfig(out=str(tmp_path / "b"), **kw), store, stims, resume=True)
    assert full["steps"] == resumed["steps"] == 3 * 6
    a, b = load_checkpoint(full["checkpoint"]), load_checkpoint(resumed["checkpoint"])
    for (k, va), vb in zip(a.heads.state_dict().items(), b.heads.state_dict().values()):
        assert torch.equal(va, vb), k
        assert (va >= 0).all()
    np.testing.assert_allclose([h[2] for h in full["history"]], [h[2] for h in resumed["history"]], rtol=0, atol=0)


def test_train_eval_export_cli(tmp_path):
    store, stims = small_data(tmp_path)
    csv_path = tmp_path / "layout" / "dataset.csv"
    py = [sys.executable, "-m", "tmqa_train"]
    def run(*a):
        return subprocess.run(py + list(a), check=True, capture_output=True, text=True)
    run("train", "--data", str(tmp_path / "layout"), "--train-csv", str(csv_path), "--test-csv", str(csv_path),
        "--out", str(tmp_path / "run"), "--epochs", "1", "--epochs-decay", "0", "--n-patches", "4",
        "--loss", "l1", "--init", "lpips", "--no-progress", "--threads", "1")
    assert (tmp_path / "run" / "final.pt").exists() and (tmp_path / "run" / "test_scores.csv").exists()
    run("eval", "--checkpoint", str(tmp_path / "run" / "final.pt"), "--data", str(tmp_path / "layout"),
        "--test-csv", str(csv_path), "--out", str(tmp_path / "eval"), "--threads", "1")
    assert (tmp_path / "eval" / "metrics.json").exists() and (tmp_path / "eval" / "scatter_all.png").exists()
    r = run("export", str(tmp_path / "run" / "final.pt"), "--out", str(tmp_path / "onnx"), "--version", "t")
    assert "parity vs torch" in r.stdout
    assert (tmp_path / "onnx" / "features.onnx").exists() and (tmp_path / "onnx" / "head.onnx").exists()


def test_lpips_init_equals_lpips_v01(lpips_model):
    from tmqa_train.model import build_graphics_lpips
    from tmqa_train.onnx_export import parity_inputs
    m = build_graphics_lpips("lpips").eval()
    ref, dist = parity_inputs(seed=1, n=4)
    with torch.no_grad():
        torch.testing.assert_close(m(ref, dist), lpips_model(ref, dist), atol=1e-6, rtol=1e-5)
