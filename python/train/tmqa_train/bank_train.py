"""Training and scoring on a FeatureBank (the trunk's features computed once): the paper's
recipe (train.py) at the cost of the heads alone, for data too large to push through the
trunk every epoch on a CPU (the transfer set: 8000 stimuli).

Differences from train.train, all options of it: patches come from the bank, so only the
main view; `ids_of` restricts each stimulus to some of its patches (a coverage threshold);
`finetune_conv5` also trains the trunk's last convolution (from its cached input), at a tenth
of the heads' learning rate and without the heads' non-negativity (the authors never clamp
the trunk). No checkpoints or resume: a run takes minutes.
"""
import numpy as np
import torch
from tqdm import tqdm

from .bank import f4_from_r4, heads_channels_last
from .contract import PATCH_CLIP
from .model import GraphicsLPIPS, build_graphics_lpips
from .train import TrainConfig, epoch_plan, lr_at_epoch, stimulus_loss


def _stimulus_distances(model: GraphicsLPIPS, bank, batch, finetune_conv5: bool, training: bool):
    """Mean patch distance of each (stimulus, patch ids) of `batch` (clipped at 1 when not
    training, as the CLI scores), computed as one batch of patches."""
    (ref, ref_r4), (dist, dist_r4) = bank.pairs(batch)
    if finetune_conv5:
        ref[4] = f4_from_r4(model.features.conv5, ref_r4)
        dist[4] = f4_from_r4(model.features.conv5, dist_r4)
    d = heads_channels_last(model.heads, ref, dist, training)
    if not training:
        d = d.clamp(max=PATCH_CLIP)
    return torch.stack([part.mean() for part in torch.split(d, [len(ids) for _, ids in batch])])


def train_on_bank(cfg: TrainConfig, bank, train_set, ids_of, finetune_conv5=False) -> tuple[GraphicsLPIPS, list]:
    torch.manual_seed(cfg.seed)
    model = build_graphics_lpips(cfg.init, cfg.seed)
    groups = [{"params": list(model.heads.parameters()), "scale": 1.0}]
    if finetune_conv5:
        model.features.conv5.requires_grad_(True)
        groups.append({"params": list(model.features.conv5.parameters()), "scale": 0.1})
    opt = torch.optim.Adam(groups, lr=cfg.lr, betas=(cfg.beta1, 0.999))
    history = []
    step = 0
    for epoch in range(1, cfg.epochs + cfg.epochs_decay + 1):
        for g in opt.param_groups:
            g["lr"] = lr_at_epoch(cfg, epoch) * g["scale"]
        batches = epoch_plan(cfg, train_set, epoch, ids_of)
        for batch in tqdm(batches, desc=f"epoch {epoch}", disable=not cfg.progress):
            target = torch.tensor([s.mos for s, _ in batch], dtype=torch.float32)
            pred = _stimulus_distances(model, bank, batch, finetune_conv5, True)
            loss = stimulus_loss(pred, target, cfg.loss)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            model.heads.clamp_()
            step += 1
            history.append([step, epoch, loss.item()])
            if cfg.max_steps and step >= cfg.max_steps:
                return model.eval(), history
    model.features.requires_grad_(False)
    return model.eval(), history


@torch.no_grad()
def score_on_bank(model: GraphicsLPIPS, bank, stimuli, ids_of, finetune_conv5=False) -> np.ndarray:
    """The CLI's score over the bank's patches: each clipped at 1, then the mean."""
    out = np.full(len(stimuli), np.nan)
    todo = [(k, (s, ids)) for k, s in enumerate(stimuli) if (ids := ids_of(s))]
    for b in range(0, len(todo), 64):
        chunk = todo[b:b + 64]
        out[[k for k, _ in chunk]] = _stimulus_distances(model, bank, [p for _, p in chunk], finetune_conv5, False).numpy()
    return out
