"""Trunk features computed once: the frozen AlexNet's taps of every patch of a layout, kept
on disk (float16, channels last) so that training the heads costs only the heads.

A 64x64 patch has 31,872 feature values (f0..f4: 64x15x15 .. 256x3x3); in float16 that is
64 kB, so 130k patches take 8 GB, which the page cache holds on a 24 GB machine. Alongside
the taps the bank keeps relu4 before normalisation (conv5's input, 256x3x3), so that conv5
can be fine-tuned without running conv1..conv4 again (candidate (c) of bench/fidelity.py).

Channels last ([N, H*W, C]) because a 1x1 convolution is then one matrix product per layer,
about ten times faster on a CPU than torch's conv2d on these small maps; `heads_channels_last`
computes exactly what `Heads.forward` does (tests/test_bank.py checks it).
"""
import json
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from .contract import CHANNELS
from .model import unit_normalise
from .patches import to_tensor_array

SPATIAL = (15, 7, 3, 3, 3)
R4_SHAPE = (256, 3, 3)


class FeatureBank:
    """rows: "ref/<model>/<i>" and "dist/<stimulus>/<i>" -> row of the memmaps f0..f4, r4."""

    def __init__(self, root):
        self.root = Path(root)
        index = json.loads((self.root / "index.json").read_text())
        self.rows = index["rows"]
        n = index["count"]
        self.taps = [np.memmap(self.root / f"f{k}.f16", np.float16, "r", shape=(n, s * s, c))
                     for k, (c, s) in enumerate(zip(CHANNELS, SPATIAL))]
        self.r4 = np.memmap(self.root / "r4.f16", np.float16, "r", shape=(n, *R4_SHAPE))

    @staticmethod
    def build(root, store, stimuli, features, batch=256, progress=True):
        """Features of every patch of `stimuli` (their main view) and of their references."""
        root = Path(root)
        root.mkdir(parents=True, exist_ok=True)
        if (root / "index.json").exists():
            return FeatureBank(root)
        jobs = []  # (key, loader)
        seen = set()
        for s in stimuli:
            for i in s.patch_ids([0])[0]:
                ref_key = f"ref/{s.model}/{i}"
                if ref_key not in seen:
                    seen.add(ref_key)
                    jobs.append((ref_key, lambda s=s, i=i: store.ref(s, i)))
                jobs.append((f"dist/{s.stimulus}/{i}", lambda s=s, i=i: store.dist(s, i)))
        n = len(jobs)
        taps = [np.memmap(root / f"f{k}.f16", np.float16, "w+", shape=(n, s * s, c))
                for k, (c, s) in enumerate(zip(CHANNELS, SPATIAL))]
        r4 = np.memmap(root / "r4.f16", np.float16, "w+", shape=(n, *R4_SHAPE))
        with torch.no_grad():
            for b in tqdm(range(0, n, batch), desc="trunk features", disable=not progress):
                part = jobs[b:b + batch]
                x = torch.from_numpy(to_tensor_array(np.stack([load() for _, load in part])))
                fs, raw4 = features.taps_and_relu4(x)
                for k, f in enumerate(fs):
                    taps[k][b:b + len(part)] = f.flatten(2).transpose(1, 2).numpy().astype(np.float16)
                r4[b:b + len(part)] = raw4.numpy().astype(np.float16)
        for m in taps + [r4]:
            m.flush()
        (root / "index.json").write_text(json.dumps({"count": n, "rows": {k: i for i, (k, _) in enumerate(jobs)}}))
        return FeatureBank(root)

    def gather(self, keys) -> tuple[list[torch.Tensor], torch.Tensor]:
        """float32 taps [n, H*W, C] and r4 [n, 256, 3, 3] of the given row keys."""
        idx = np.array([self.rows[k] for k in keys])
        order = np.argsort(idx)  # memmap reads in file order, then back to the keys' order
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        sorted_idx = idx[order]
        taps = [torch.from_numpy(np.asarray(t[sorted_idx], np.float32)[inv]) for t in self.taps]
        r4 = torch.from_numpy(np.asarray(self.r4[sorted_idx], np.float32)[inv])
        return taps, r4

    def pairs(self, batch):
        """Taps and r4 of every (stimulus, patch ids) of `batch`, concatenated in order: one
        read of the memmaps per batch rather than one per stimulus."""
        ref, ref_r4 = self.gather([f"ref/{s.model}/{i}" for s, ids in batch for i in ids])
        dist, dist_r4 = self.gather([f"dist/{s.stimulus}/{i}" for s, ids in batch for i in ids])
        return (ref, ref_r4), (dist, dist_r4)

    def pair(self, s, ids):
        return self.pairs([(s, ids)])


def f4_from_r4(conv5, r4):
    """The last tap, channels last, recomputed through a (trainable) conv5."""
    return unit_normalise(F.relu(conv5(r4))).flatten(2).transpose(1, 2)


def heads_channels_last(heads, ref, dist, training: bool):
    """Heads.forward on channels-last taps: sum_k mean_hw head_k((ref_k - dist_k)^2)."""
    total = 0
    for k, (r, d) in enumerate(zip(ref, dist)):
        head = getattr(heads, f"lin{k}")
        x = (r - d) ** 2
        if head.hidden is not None:
            c = head.hidden.weight.shape[0]
            x = F.leaky_relu(F.dropout(x, 0.5, training) @ head.hidden.weight.view(c, c).T, 0.2)
        c = head.out.weight.shape[1]
        total = total + (F.dropout(x, 0.5, training) @ head.out.weight.view(c)).mean(dim=1)
    return total
