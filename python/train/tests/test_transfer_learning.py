"""The transfer training set end to end on procedural sources, and what training buys.

Procedural textured meshes (lumpy spheres, each with its own texture) go through
`tmqa_train transfer-data`'s pipeline with the real CLI (`tmqa dataset`, `tmqa score
--manifest --save-renders`); a synthetic MOS table over a sub-grid of HRCs stands in for
tmqa_mos.csv, its MOS driven by position and UV quantization and not by JPEG quality (as
people's in TMQA). Graphics-LPIPS heads trained on four sources must rank the fifth source's
stimuli better than the same heads untrained. Needs the tmqa binary (skips without it)."""
import csv
import itertools

import numpy as np
from PIL import Image
from test_e2e_cli import tmqa_binary
from tmqa_train import metrics as M
from tmqa_train import transfer as T
from tmqa_train.bank import FeatureBank
from tmqa_train.bank_train import score_on_bank, train_on_bank
from tmqa_train.data import PatchStore, read_split
from tmqa_train.model import build_graphics_lpips
from tmqa_train.train import TrainConfig

N_SOURCES = 5


def write_pebble(folder, seed, segments=48, rings=24):
    """A lumpy UV sphere (about 2300 triangles) with a seeded colourful texture."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True)
    y, x = np.mgrid[0:256, 0:256] / 256
    tex = np.zeros((256, 256, 3))
    for _ in range(8):
        f, th = rng.uniform(3, 20), rng.uniform(0, np.pi)
        tex += rng.uniform(0.1, 0.4, 3) * np.sin(2 * np.pi * f * (x * np.cos(th) + y * np.sin(th)))[..., None]
    tex = (tex - tex.min()) / np.ptp(tex)
    Image.fromarray((tex * 255).astype(np.uint8)).save(folder / "tex.png")
    (folder / "model.mtl").write_text("newmtl m\nKd 1 1 1\nmap_Kd tex.png\n")
    bumps = rng.normal(0, 0.08, (3, 3))
    lines = ["mtllib model.mtl", "usemtl m"]
    for r in range(rings + 1):
        for s in range(segments + 1):
            th, ph = np.pi * r / rings, 2 * np.pi * s / segments
            rad = 1 + sum(bumps[i, j] * np.cos((i + 1) * th) * np.sin((j + 1) * ph) for i in range(3) for j in range(3))
            lines.append(f"v {rad * np.sin(th) * np.cos(ph):.6f} {rad * np.cos(th):.6f} {rad * np.sin(th) * np.sin(ph):.6f}")
            lines.append(f"vt {s / segments:.6f} {1 - r / rings:.6f}")
    w = segments + 1
    for r in range(rings):
        for s in range(segments):
            a, b, c, d = r * w + s + 1, r * w + s + 2, (r + 1) * w + s + 2, (r + 1) * w + s + 1
            lines += [f"f {a}/{a} {d}/{d} {c}/{c}", f"f {a}/{a} {c}/{c} {b}/{b}"]
    (folder / "model.obj").write_text("\n".join(lines) + "\n")


def synthetic_mos_table(path):
    """MOS over a sub-grid: worse with coarser positions and UVs, indifferent to JPEG quality."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["model", "lod", "qp", "qt", "ts", "tq", "mos", "mos_ci95"])
        for lod, qp, qt, tq in itertools.product((1, 10), (7, 8, 9, 11), (6, 7, 10), (90, 10)):
            mos = 0.15 + 0.5 * (11 - qp) / 4 + 0.3 * (10 - qt) / 4 + 0.05 * (lod == 10)
            w.writerow(["rated", lod, qp, qt, 256, tq, f"{mos:.4f}", "0.2"])


def test_trained_heads_rank_a_held_out_source_better(tmp_path, repo_root):
    tmqa = tmqa_binary(repo_root)
    sources = []
    for i in range(N_SOURCES):
        write_pebble(tmp_path / "models" / f"pebble{i}", seed=i)
        sources.append((f"pebble{i}", tmp_path / "models" / f"pebble{i}" / "model.obj"))
    synthetic_mos_table(tmp_path / "mos.csv")
    out = T.make(tmp_path / "transfer", sources, tmp_path / "mos.csv", tmqa=tmqa, per_source=48,
                 patches_per_source=16)
    rows = list(csv.DictReader(open(out / "measures.csv")))
    assert len(rows) == N_SOURCES * 48 and {r["model"] for r in rows} == {n for n, _ in sources}
    # every stimulus has its patches in the authors' layout, cut at its source's 16 positions
    stimuli = read_split(out / "dataset.csv")
    assert all(s.vp[0] == 16 for s in stimuli)
    coverage = T.read_patch_coverage(out / "patches.csv")
    assert all(len(c) == 16 and min(c) >= 0.02 for c in coverage.values())

    bank = FeatureBank.build(out / "bank", PatchStore(out), stimuli, build_graphics_lpips("random", 0).features,
                             progress=False)
    def ids_of(s):
        return [i + 1 for i in range(16)]
    train_set = [s for s in stimuli if s.model != "pebble4"]
    test_set = [s for s in stimuli if s.model == "pebble4"]
    mos = np.array([s.mos for s in test_set])
    untrained = score_on_bank(build_graphics_lpips("random", seed=0).eval(), bank, test_set, ids_of)
    cfg = TrainConfig(out="", epochs=6, epochs_decay=2, n_stimuli=4, n_patches=16, lr=1e-3, seed=0,
                      progress=False)
    model, history = train_on_bank(cfg, bank, train_set, ids_of)
    trained = score_on_bank(model, bank, test_set, ids_of)
    before, after = M.srocc(untrained, mos), M.srocc(trained, mos)
    loss = [h[2] for h in history]
    print(f"procedural transfer set: held-out SROCC untrained {before:.3f} -> trained {after:.3f}; "
          f"loss {np.mean(loss[:10]):.4f} -> {np.mean(loss[-10:]):.4f}")
    assert np.mean(loss[-10:]) < np.mean(loss[:10])
    assert after > before + 0.05
