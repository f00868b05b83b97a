"""The fused model's head: monotone in every measure, 0 when the stimulus is identical,
non-negative, the same in ONNX as in torch with only plain ops, and a decreasing MOS mapping."""
import numpy as np
import onnx
from tmqa_train.contract import contract
from tmqa_train.fusion import (
    MonotoneFusion,
    check_fusion_parity,
    fusion_graph,
    mapped_mos,
    mos_mapping,
    predict,
    train_fusion,
)

NAMES = contract()["fusion_graph"]["measures"]


def synthetic(n=300, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 0.3, (n, len(NAMES)))
    mos = np.clip(0.1 + 2.0 * x[:, 2] + 0.5 * x[:, 3] + rng.normal(0, 0.02, n), 0, 1)
    return x, mos


def test_monotone_zero_at_identity_and_non_negative():
    x, mos = synthetic()
    m = train_fusion(x, mos, NAMES, steps=300)
    assert predict(m, np.zeros((1, len(NAMES))))[0] == 0.0
    assert (predict(m, x) >= 0).all()
    base = predict(m, x)
    for j in range(len(NAMES)):
        bumped = x.copy()
        bumped[:, j] += 0.05
        assert (predict(m, bumped) >= base - 1e-6).all(), NAMES[j]
    # it learned the measure the MOS follows
    assert np.corrcoef(base, mos)[0, 1] > 0.9


def test_within_source_objective_ignores_source_offsets():
    x, mos = synthetic(400, seed=1)
    sources = np.repeat(["a", "b"], 200)
    x[sources == "b", 2] += 0.2  # source b's renders differ more at the same labels
    m = train_fusion(x, mos, NAMES, steps=400, sources=sources)
    p = predict(m, x)
    for s in ("a", "b"):
        assert np.corrcoef(p[sources == s], mos[sources == s])[0, 1] > 0.9


def test_onnx_graph_matches_torch_with_plain_ops():
    m = MonotoneFusion(NAMES, np.ones(len(NAMES)), hidden=4, seed=3)
    m.clamp_()
    graph = fusion_graph(m, {"name": "t", "version": "0", "description": "test"})
    onnx.checker.check_model(graph, full_check=True)
    assert {n.op_type for n in graph.graph.node} <= {"Mul", "MatMul", "Add", "Tanh", "Sub", "ReduceSum", "Relu"}
    props = {p.key: p.value for p in graph.metadata_props}
    assert props["tmqa.graph"] == "fusion" and props["tmqa.fusion.inputs"] == ",".join(NAMES)
    assert check_fusion_parity(m, graph) <= 1e-6
    # a different head does not pass the check
    other = MonotoneFusion(NAMES, np.ones(len(NAMES)), hidden=4, seed=4)
    other.clamp_()
    assert check_fusion_parity(other, graph) > 1e-4


def test_mos_mapping_is_decreasing_and_anchored():
    d = np.linspace(0.05, 1.0, 200)
    mos_norm = np.clip(0.1 + 0.8 * d, 0, 1)
    b = mos_mapping(d, mos_norm)
    assert b[0] < b[1]
    m = mapped_mos(b, [0.0, 0.3, 0.6, 1.0])
    assert (np.diff(m) < 0).all() and m[0] > 4.5 and 1.0 <= m[-1] < 2.5
