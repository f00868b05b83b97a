"""A real learning test: synthetic sources, distortions of known strength (blur, noise, JPEG
at 4 levels each), MOS rising with the strength; Graphics-LPIPS heads trained from random
init for 300 steps with the paper's optimiser must fit held-out sources.

The untrained network already ranks one distortion type's levels (SROCC ~0.9 here), so the
test also demands what only training gives: the raw output (no fitted mapping) must match the
MOS scale (raw RMSE from ~0.55 to ~0.13, under 0.6 x the MOS sd of 0.27) and the loss must fall by 4x or more."""
import time

import numpy as np
from synthetic import make_dataset
from tmqa_train.data import PatchStore, patchify, read_split
from tmqa_train.metrics import report
from tmqa_train.model import build_graphics_lpips
from tmqa_train.train import TrainConfig, score_stimuli, train

N_TRAIN_SOURCES, N_SOURCES = 8, 12


def test_heads_learn_on_synthetic_data(tmp_path):
    t0 = time.time()
    csv_path = patchify(make_dataset(tmp_path / "raw", N_SOURCES), tmp_path / "layout")
    stimuli = read_split(csv_path)
    assert len(stimuli) == N_SOURCES * 12 and all(s.vp[0] == 9 for s in stimuli)  # 128 px: 3 x 3
    train_set = [s for s in stimuli if int(s.model[3:]) < N_TRAIN_SOURCES]
    test_set = [s for s in stimuli if int(s.model[3:]) >= N_TRAIN_SOURCES]  # held-out sources
    store = PatchStore(tmp_path / "layout")
    mos = np.array([s.mos for s in test_set])

    before = score_stimuli(build_graphics_lpips("random", seed=0), store, test_set, [0])
    rmse_before = float(np.sqrt(np.mean((before - mos) ** 2)))

    cfg = TrainConfig(out=str(tmp_path / "run"), init="random", epochs=100, epochs_decay=0,
                      n_stimuli=4, n_patches=8, lr=1e-4, beta1=0.5, seed=0, max_steps=300,
                      save_every=0, cache_features=True, progress=False, device="cpu")
    res = train(cfg, store, train_set, test_set)
    loss = np.array([h[2] for h in res["history"]])
    after = np.loadtxt(tmp_path / "run" / "test_scores.csv", delimiter=",", skiprows=1, usecols=2)
    rmse_after = float(np.sqrt(np.mean((after - mos) ** 2)))
    r = report(after, mos)
    print(f"learning test: loss {loss[:20].mean():.4f} -> {loss[-20:].mean():.4f}; held-out SROCC "
          f"{report(before, mos)['SROCC']:.3f} -> {r['SROCC']:.3f}, PLCC {r['PLCC_logistic']:.3f}, raw RMSE "
          f"{rmse_before:.3f} -> {rmse_after:.3f}; {time.time() - t0:.0f} s")
    assert res["steps"] == 300
    assert loss[-20:].mean() < loss[:20].mean() / 4
    assert r["SROCC"] >= 0.9
    # the raw output must land on the MOS scale: well under the best constant guess's error
    assert rmse_after < 0.6 * mos.std() < rmse_before
