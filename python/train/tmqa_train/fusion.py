"""The fused model: whole-render measures and the patch distance combined by a small
monotone head, exported as the contract's optional third graph, `fusion.onnx`.

Why: on rendered meshes, a frozen AlexNet's interior patches miss much of what people react
to (issue 10's probe: MS-SSIM over the whole render tracked the MOS better than LPIPS on
patches). The measures (contract "fusion_graph"; computed by the CLI, `tmqa score
--metrics`) are each 0 for identical renders and grow with the difference; the head

    z = x * inv_scale                  (x: the M measures of a view, inv_scale > 0 fixed)
    h = tanh(z @ W1 + b1)              (W1 >= 0, [M, H])
    distance = (h - tanh(b1)) @ w2     (w2 >= 0, [H])

is non-decreasing in every measure, non-negative when they are, and exactly 0 when they are
all 0, so a stimulus identical to its reference scores 0 as with LPIPS. W1 and w2 are
clamped to >= 0 after every step, as the Graphics-LPIPS heads are. It is trained on the
normalised MOS with the paper's loss (MSE), full batch.
"""
import numpy as np
import onnx
import torch
from onnx import TensorProto, helper, numpy_helper

from .contract import contract
from .metrics import fit_logistic4, logistic4


class MonotoneFusion(torch.nn.Module):
    def __init__(self, names, scales, hidden: int = 8, seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        self.names = list(names)
        self.register_buffer("inv_scale", torch.tensor(1.0 / np.asarray(scales, np.float64), dtype=torch.float32))
        self.w1 = torch.nn.Parameter(torch.rand(len(names), hidden, generator=g) * 0.5)
        self.b1 = torch.nn.Parameter(torch.randn(hidden, generator=g) * 0.5)
        self.w2 = torch.nn.Parameter(torch.rand(hidden, generator=g) * 0.5)

    def forward(self, x):
        h = torch.tanh((x * self.inv_scale) @ self.w1 + self.b1)
        # non-negative already in exact arithmetic; the clamp removes float rounding below 0
        return torch.relu((h - torch.tanh(self.b1)) @ self.w2)

    @torch.no_grad()
    def clamp_(self):
        self.w1.clamp_(min=0)
        self.w2.clamp_(min=0)


def train_fusion(x, mos, names, hidden=8, steps=3000, lr=0.01, seed=0, sources=None) -> MonotoneFusion:
    """x: [n, M] measures (numpy), mos: [n] normalised MOS. Scales: each measure's sd.

    With `sources` (one label per row) the loss is the MSE of the prediction and the MOS each
    centred within its source: a measure's level differs from source to source (content) while
    the transferred labels do not, and within a source the order is what people judged; the
    plain MSE spends the head's capacity on the offsets between sources instead."""
    torch.manual_seed(seed)
    x = np.asarray(x, np.float64)
    scales = np.where(x.std(axis=0) > 0, x.std(axis=0), 1.0)
    model = MonotoneFusion(names, scales, hidden, seed)
    xt, yt = torch.tensor(x, dtype=torch.float32), torch.tensor(np.asarray(mos), dtype=torch.float32)
    groups = None
    if sources is not None:
        sources = np.asarray(sources)
        groups = [torch.tensor(np.flatnonzero(sources == s)) for s in sorted(set(sources.tolist()))]
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    for _ in range(steps):
        pred = model(xt)
        if groups is None:
            loss = torch.mean((pred - yt) ** 2)
        else:
            loss = sum((((pred[g] - pred[g].mean()) - (yt[g] - yt[g].mean())) ** 2).sum() for g in groups) / len(yt)
        opt.zero_grad()
        loss.backward()
        opt.step()
        model.clamp_()
    return model.eval()


def predict(model: MonotoneFusion, x) -> np.ndarray:
    with torch.no_grad():
        return model(torch.tensor(np.asarray(x), dtype=torch.float32)).numpy().astype(np.float64)


ANCHOR_SHARE = 0.05


def mos_mapping(distance, mos_norm) -> list[float]:
    """The shipped MOS mapping: VQEG's 4-parameter logistic from the distance to the raw MOS
    (1..5; raw = 5 - 4 * normalised), fitted on the training set; decreasing (b1 < b2).

    The rated stimuli are all distorted, so alone they leave the mapping's top free; a stimulus
    identical to its reference is imperceptible by definition (DSIS grade 5), so the fit also
    sees distance 0 at MOS 5 as ANCHOR_SHARE of its points."""
    distance = np.asarray(distance, np.float64)
    raw = 5.0 - 4.0 * np.asarray(mos_norm, np.float64)
    n = max(1, int(round(ANCHOR_SHARE * len(distance))))
    distance, raw = np.concatenate([distance, np.zeros(n)]), np.concatenate([raw, np.full(n, 5.0)])
    b = [float(v) for v in fit_logistic4(distance, raw)]
    if not b[0] < b[1]:
        raise ValueError(f"MOS mapping fit is not decreasing in the distance: {b}")
    return b


def mapped_mos(b, distance) -> np.ndarray:
    return np.clip(logistic4(np.asarray(distance, np.float64), *b), 1.0, 5.0)


def fusion_graph(model: MonotoneFusion, meta: dict) -> onnx.ModelProto:
    """fusion.onnx: measures [N, M] -> distance [N] (Mul, MatMul, Add, Tanh, Sub, ReduceSum, Relu)."""
    from .onnx_export import _finish
    spec = contract()["fusion_graph"]
    def t(v):
        return v.detach().cpu().numpy().astype(np.float32)
    inits = [numpy_helper.from_array(t(model.inv_scale), "inv_scale"),
             numpy_helper.from_array(t(model.w1), "w1"),
             numpy_helper.from_array(t(model.b1), "b1"),
             numpy_helper.from_array(np.tanh(t(model.b1)).astype(np.float32), "tanh_b1"),
             numpy_helper.from_array(t(model.w2), "w2"),
             numpy_helper.from_array(np.array([1], np.int64), "hidden_axis")]
    nodes = [helper.make_node("Mul", [spec["inputs"][0], "inv_scale"], ["z"]),
             helper.make_node("MatMul", ["z", "w1"], ["zw"]),
             helper.make_node("Add", ["zw", "b1"], ["pre"]),
             helper.make_node("Tanh", ["pre"], ["h"]),
             helper.make_node("Sub", ["h", "tanh_b1"], ["h0"]),
             helper.make_node("Mul", ["h0", "w2"], ["terms"]),
             helper.make_node("ReduceSum", ["terms", "hidden_axis"], ["sum"], keepdims=0),
             helper.make_node("Relu", ["sum"], [spec["output"]])]
    graph = helper.make_graph(
        nodes, "tmqa_fusion",
        [helper.make_tensor_value_info(spec["inputs"][0], TensorProto.FLOAT, ["N", len(model.names)])],
        [helper.make_tensor_value_info(spec["output"], TensorProto.FLOAT, ["N"])], initializer=inits)
    return _finish(graph, meta | {"tmqa.fusion.inputs": ",".join(model.names)}, "fusion")


def check_fusion_parity(model: MonotoneFusion, graph: onnx.ModelProto, seed=0) -> float:
    import onnxruntime as ort
    x = np.random.default_rng(seed).uniform(0, 0.5, (16, len(model.names))).astype(np.float32)
    x[0] = 0
    sess = ort.InferenceSession(graph.SerializeToString(), providers=["CPUExecutionProvider"])
    out = sess.run(None, {contract()["fusion_graph"]["inputs"][0]: x})[0]
    return float(np.abs(out - predict(model, x)).max())
