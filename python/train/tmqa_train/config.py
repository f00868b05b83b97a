"""Training settings: the paper's recipe (section 5.2) as the defaults of one dataclass, which
`python -m tmqa_train train`'s options take their defaults from. No torch here, so that the
command line is built without importing it."""
from dataclasses import dataclass

from .contract import VIEW_INDEPENDENT_VIEWS

# N_p of the view-independent variant (paper section 5.2: 300 patches over its 4 views).
N_P_VIEW_INDEPENDENT = 300


def views(view_independent: bool) -> list[int]:
    """The views a stimulus is scored on: the main view, or the paper's view-independent set."""
    return list(range(VIEW_INDEPENDENT_VIEWS)) if view_independent else [0]


@dataclass
class TrainConfig:
    out: str
    init: str = "random"          # random | lpips
    loss: str = "mse"             # mse | l1
    epochs: int = 5
    epochs_decay: int = 5
    n_stimuli: int = 4            # N_I
    n_patches: int = 150          # N_p of the main view (N_P_VIEW_INDEPENDENT with 4 views)
    lr: float = 1e-4
    beta1: float = 0.5
    view_independent: bool = False
    seed: int = 0
    save_every: int = 200         # steps between latest.pt saves
    max_steps: int = 0            # 0 = no limit (tests use a limit)
    workers: int = -1             # patch-loading worker processes (-1: 0 on CPU, 4 on CUDA)
    cache_features: bool = False  # keep trunk features of every patch in memory (small data only:
                                  # ~128 kB per patch); the trunk is frozen, so results are the same
    device: str = "auto"
    progress: bool = True

    def views(self):
        return views(self.view_independent)
