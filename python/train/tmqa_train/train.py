"""Training Graphics-LPIPS: the paper's recipe (section 5.2) and the authors' code.

- batches of N_I = 4 stimuli x N_p = 150 patches of the main view (view-independent
  variant: 4 views, N_p = 300); a stimulus with n patches gives floor(N_p / n) full passes
  plus N_p mod n random ones (data.sample_patches), patches redrawn every epoch;
- stimulus score = mean of its N_p patch scores; loss = MSE between stimulus scores and
  normalised MOS over the batch (`loss='l1'`: mean absolute error, the released variant);
- Adam lr 1e-4, betas (0.5, 0.999); 5 epochs at lr, then 5 with linear decay done as the
  authors' code does it (lr drops by lr/5 after each epoch past the 5th: epochs 6..10 run at
  1.0, 0.8, 0.6, 0.4, 0.2 x lr);
- frozen AlexNet trunk; after every optimiser step every 1x1 head weight is clamped >= 0.
Checkpoints (out/latest.pt after every `save_every` steps and each epoch, out/epoch<e>.pt,
out/final.pt) hold the model, optimiser, position and RNG state: `resume=True` continues
exactly where a run stopped (the epoch's batch plan is a function of (seed, epoch)).
"""
import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from .config import TrainConfig
from .contract import PATCH_CLIP
from .data import PatchStore, Stimulus, sample_patches
from .model import GraphicsLPIPS, build_graphics_lpips
from .patches import to_tensor_array


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def lr_at_epoch(cfg: TrainConfig, epoch: int) -> float:
    """1-based epoch -> learning rate (the authors' schedule, see module doc)."""
    return cfg.lr * (1.0 - max(0, epoch - 1 - cfg.epochs) / max(cfg.epochs_decay, 1))


def epoch_plan(cfg: TrainConfig, stimuli: list[Stimulus], epoch: int, ids_of=None):
    """Batches of (stimulus, patch ids) for one epoch: shuffled stimuli, resampled patches.
    `ids_of(stimulus)` gives the patch ids a stimulus may draw from (default: every patch of
    cfg's views)."""
    ids_of = ids_of or (lambda s: [i for ids in s.patch_ids(cfg.views()) for i in ids])
    rng = np.random.default_rng([cfg.seed, epoch])
    usable = [s for s in stimuli if ids_of(s)]
    order = rng.permutation(len(usable))
    plan = []
    for s in (usable[i] for i in order):
        ids = ids_of(s)
        plan.append((s, [ids[j] for j in sample_patches(len(ids), cfg.n_patches, rng)]))
    return [plan[b:b + cfg.n_stimuli] for b in range(0, len(plan), cfg.n_stimuli)]


def stimulus_loss(pred, target, kind):
    return torch.mean((pred - target) ** 2) if kind == "mse" else torch.mean(torch.abs(pred - target))


def train(cfg: TrainConfig, store: PatchStore, train_set: list[Stimulus],
          test_set: list[Stimulus] | None = None, resume: bool = False) -> dict:
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    device = pick_device(cfg.device)
    model = build_graphics_lpips(cfg.init, cfg.seed).to(device)
    opt = torch.optim.Adam(model.heads.parameters(), lr=cfg.lr, betas=(cfg.beta1, 0.999))
    state = {"epoch": 1, "batch": 0, "step": 0, "history": []}
    latest = out / "latest.pt"
    if resume and latest.exists():
        ck = torch.load(latest, map_location=device, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        torch.set_rng_state(ck["torch_rng"])
        if ck.get("cuda_rng") is not None and device.type == "cuda":
            torch.cuda.set_rng_state(ck["cuda_rng"], device)
        state = ck["state"]
        print(f"resumed from {latest}: epoch {state['epoch']}, batch {state['batch']}, step {state['step']}")
    else:
        torch.manual_seed(cfg.seed)
    (out / "config.json").write_text(json.dumps(asdict(cfg), indent=2))

    def save(path):
        torch.save({"model": model.state_dict(), "head_kind": "graphics", "optimizer": opt.state_dict(),
                    "torch_rng": torch.get_rng_state(),
                    "cuda_rng": torch.cuda.get_rng_state(device) if device.type == "cuda" else None,
                    "state": state, "config": asdict(cfg)}, path)

    cache = FeatureCache(model, store, device) if cfg.cache_features else None
    n_epochs = cfg.epochs + cfg.epochs_decay
    done = False
    while state["epoch"] <= n_epochs and not done:
        epoch = state["epoch"]
        for g in opt.param_groups:
            g["lr"] = lr_at_epoch(cfg, epoch)
        batches = epoch_plan(cfg, train_set, epoch)
        model.train()
        todo = batches[state["batch"]:]
        if cache is None:
            workers = cfg.workers if cfg.workers >= 0 else (4 if device.type == "cuda" else 0)
            # own generator: creating the loader must not consume the global RNG (exact resume)
            loader = torch.utils.data.DataLoader(BatchLoader(store, todo), batch_size=None,
                                                 num_workers=workers, pin_memory=device.type == "cuda",
                                                 generator=torch.Generator().manual_seed(cfg.seed))
        else:
            loader = todo
        bar = tqdm(zip(todo, loader), desc=f"epoch {epoch}/{n_epochs}", disable=not cfg.progress,
                   initial=state["batch"], total=len(batches))
        for batch, loaded in bar:
            target = torch.tensor([s.mos for s, _ in batch], dtype=torch.float32, device=device)
            if cache is not None:
                fr, fd = cache.batch(batch)
                pred = model.heads(fr, fd)
            else:
                ref, dist = loaded
                pred = model(ref.to(device, non_blocking=True), dist.to(device, non_blocking=True))
            pred = pred.view(len(batch), -1).mean(dim=1)
            loss = stimulus_loss(pred, target, cfg.loss)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            model.heads.clamp_()
            state["batch"] += 1
            state["step"] += 1
            state["history"].append([state["step"], epoch, loss.item()])
            bar.set_postfix(loss=f"{state['history'][-1][2]:.4f}")
            if cfg.save_every and state["step"] % cfg.save_every == 0:
                save(latest)
            if cfg.max_steps and state["step"] >= cfg.max_steps:
                done = True
                break
        if not done:
            state["epoch"] += 1
            state["batch"] = 0
            save(latest)
            save(out / f"epoch{epoch}.pt")
    save(out / "final.pt")
    result = {"steps": state["step"], "history": state["history"], "checkpoint": str(out / "final.pt")}
    if test_set:
        scores = score_stimuli(model, store, test_set, cfg.views(), device, cfg.progress)
        write_scores(out / "test_scores.csv", test_set, scores)
        from .metrics import report
        result["test"] = report(scores, [s.mos for s in test_set])
        print(f"test: SROCC {result['test']['SROCC']:.4f}  PLCC(logistic) {result['test']['PLCC_logistic']:.4f}")
    return result


class BatchLoader(torch.utils.data.Dataset):
    """Item b = (ref patches, dist patches) of batch b of an epoch plan (for DataLoader workers)."""

    def __init__(self, store, batches):
        self.store, self.batches = store, batches

    def __len__(self):
        return len(self.batches)

    def __getitem__(self, b):
        ref, dist = zip(*(self.store.pair(s, ids) for s, ids in self.batches[b]))
        return torch.cat(ref), torch.cat(dist)


class FeatureCache:
    """Trunk features of each patch computed once (the trunk is frozen)."""

    def __init__(self, model, store, device):
        self.model, self.store, self.device, self.feats = model, store, device, {}

    def _get(self, kind, s, ids):
        keys = [(kind, s.model if kind == "ref" else s.stimulus, i) for i in ids]
        todo = sorted({k for k in keys if k not in self.feats}, key=str)
        if todo:
            load = self.store.ref if kind == "ref" else self.store.dist
            x = torch.from_numpy(to_tensor_array(np.stack([load(s, k[2]) for k in todo]))).to(self.device)
            with torch.no_grad():
                fs = self.model.features(x)
            for n, k in enumerate(todo):
                self.feats[k] = [f[n] for f in fs]
        return [torch.stack([self.feats[k][layer] for k in keys]) for layer in range(5)]

    def batch(self, batch):
        parts = [(self._get("ref", s, ids), self._get("dist", s, ids)) for s, ids in batch]
        fr = [torch.cat([p[0][layer] for p in parts]) for layer in range(5)]
        fd = [torch.cat([p[1][layer] for p in parts]) for layer in range(5)]
        return fr, fd


@torch.no_grad()
def score_stimuli(model: GraphicsLPIPS, store: PatchStore, stimuli, views, device=None,
                  progress=False, batch=256) -> np.ndarray:
    """The CLI's score: each patch clipped at 1, mean over a view's patches, mean over views."""
    device = device or next(model.parameters()).device
    model.eval()
    scores = []
    for s in tqdm(stimuli, desc="scoring", disable=not progress):
        per_view = []
        for ids in s.patch_ids(views):
            if not ids:
                continue
            d = []
            for b in range(0, len(ids), batch):
                ref, dist = store.pair(s, ids[b:b + batch])
                d.append(model(ref.to(device), dist.to(device)).clamp(max=PATCH_CLIP).cpu())
            per_view.append(float(torch.cat(d).mean()))
        scores.append(float(np.mean(per_view)) if per_view else math.nan)
    return np.array(scores)


def write_scores(path, stimuli, scores):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stimulus", "model", "score", "mos", "ci"])
        for s, v in zip(stimuli, scores):
            w.writerow([s.stimulus, s.model, f"{v:.8g}", f"{s.mos:.8g}", f"{s.ci:.8g}"])


def load_checkpoint(path, device="cpu") -> GraphicsLPIPS:
    """A checkpoint written by train() (our key names) -> model in eval mode."""
    from .model import load_state_exact
    ck = torch.load(path, map_location=device, weights_only=False)
    if "model" not in ck:
        raise ValueError(f"{path}: not a tmqa_train checkpoint (no 'model'); authors' .pth files go through `convert`")
    m = GraphicsLPIPS(ck.get("head_kind", "graphics"))
    load_state_exact(m, ck["model"], str(path))
    return m.eval()
