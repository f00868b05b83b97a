"""patchify: tmqa renders -> the authors' layout, with the contract's positions and numbering."""
import csv

import numpy as np
from PIL import Image
from tmqa_train import patches as P
from tmqa_train.data import PatchStore, patchify, read_split


def test_two_views_numbering_and_content(tmp_path):
    rng = np.random.default_rng(0)
    h, w = 130, 200                      # x: 0, 32, 64, 96, 136; y: 0, 32, 66
    mask0 = np.zeros((h, w), np.uint8)
    mask0[:, :100] = 255                 # main view: object on the left
    mask1 = np.zeros((h, w, 4), np.uint8)
    mask1[40:, :, 3] = 255               # view 1: mask in the alpha channel, bottom part
    Image.fromarray(mask0).save(tmp_path / "m0.png")
    Image.fromarray(mask1, "RGBA").save(tmp_path / "m1.png")
    imgs = {}
    for name in ("ref0", "ref1", "a0", "a1"):
        imgs[name] = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        Image.fromarray(imgs[name]).save(tmp_path / f"{name}.png")
    with open(tmp_path / "renders.csv", "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["stimulus", "model", "mos_raw", "ci_raw", "view", "ref_image", "image", "mask"])
        wr.writerow(["a", "M", 4.0, 0.2, 0, "ref0.png", "a0.png", "m0.png"])
        wr.writerow(["a", "M", 4.0, 0.2, 1, "ref1.png", "a1.png", "m1.png"])
    out = patchify(tmp_path / "renders.csv", tmp_path / "layout")
    (s,) = read_split(out)
    kept0 = P.kept_positions(mask0)
    kept1 = P.kept_positions(mask1[..., 3])
    assert kept0 == [(x, y) for y in (0, 32, 66) for x in (0, 32)]   # x = 64 covers 36/64 < 0.65
    assert kept1 == [(x, y) for y in (32, 66) for x in (0, 32, 64, 96, 136)]  # y = 32: 56/64 rows
    assert s.vp == [len(kept0), len(kept1), 0, 0] and s.mos == 0.25 and abs(s.ci - 0.05) < 1e-12
    store = PatchStore(tmp_path / "layout")
    main_ids, view1_ids = s.patch_ids([0, 1])
    assert main_ids == list(range(1, 7)) and view1_ids == list(range(7, 17))
    for i, (x, y) in zip(main_ids, kept0):
        assert np.array_equal(store.ref(s, i), imgs["ref0"][y:y + 64, x:x + 64])
        assert np.array_equal(store.dist(s, i), imgs["a0"][y:y + 64, x:x + 64])
    for i, (x, y) in zip(view1_ids, kept1):
        assert np.array_equal(store.dist(s, i), imgs["a1"][y:y + 64, x:x + 64])
