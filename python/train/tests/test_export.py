"""The ONNX contract: the committed default model, export parity, metadata, plain ops."""
import json

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from tmqa_train import onnx_export as E
from tmqa_train.__main__ import LPIPS_META
from tmqa_train.contract import contract
from tmqa_train.model import build_graphics_lpips

ALLOWED_OPS = {"Sub", "Div", "Conv", "Relu", "MaxPool", "Mul", "ReduceSum", "Sqrt", "Add", "LeakyRelu", "ReduceMean"}


def sessions(d):
    return (ort.InferenceSession(str(d / "features.onnx"), providers=["CPUExecutionProvider"]),
            ort.InferenceSession(str(d / "head.onnx"), providers=["CPUExecutionProvider"]))


def distances(fs, hs, ref, dist):
    fr, fd = fs.run(None, {"patch": ref}), fs.run(None, {"patch": dist})
    return hs.run(["distance"], {f"ref_f{k}": fr[k] for k in range(5)} | {f"dist_f{k}": fd[k] for k in range(5)})[0]


def check_contract(d, name, graph_kinds=("features", "head")):
    c = contract()
    for kind in graph_kinds:
        m = onnx.load(str(d / f"{kind}.onnx"))
        onnx.checker.check_model(m, full_check=True)
        props = {p.key: p.value for p in m.metadata_props}
        assert set(c["metadata_keys"]) <= set(props) <= set(c["metadata_keys"]) | set(c["optional_metadata_keys"])
        assert props["tmqa.graph"] == kind and (props["tmqa.name"] == name or kind == "features")
        assert props["tmqa.contract"] in {str(v) for v in c["accepted_contracts"]}
        assert all(o.version <= 17 for o in m.opset_import)
        assert {n.op_type for n in m.graph.node} <= ALLOWED_OPS
        g = c[f"{kind}_graph"]
        ins = [i.name for i in m.graph.input]
        outs = [o.name for o in m.graph.output]
        if kind == "features":
            assert ins == [g["input"]] and outs == g["outputs"]
            dims = m.graph.input[0].type.tensor_type.shape.dim
            assert dims[0].dim_param == "N" and [x.dim_value for x in dims[1:]] == [3, 64, 64]
        else:
            assert ins == g["inputs"] and outs == [g["output"]]


def test_committed_default_model_is_current(repo_root, tmp_path, lpips_model):
    committed = repo_root / "crates" / "tmqa-metric" / "models" / "lpips-alex-v0.1"
    check_contract(committed, "lpips-alex-v0.1")
    E.export(lpips_model, tmp_path, LPIPS_META)
    for f in ("features.onnx", "head.onnx"):  # the export is byte-for-byte reproducible
        assert (tmp_path / f).read_bytes() == (committed / f).read_bytes(), f"{f} is stale: rerun lpips-default"


def test_parity_batches_and_range(repo_root, lpips_model):
    fs, hs = sessions(repo_root / "crates" / "tmqa-metric" / "models" / "lpips-alex-v0.1")
    ref, dist = E.parity_inputs(seed=5, n=9)
    with torch.no_grad():
        want = lpips_model(ref, dist).numpy()
    for n in (1, 4, 9):  # dynamic batch
        got = distances(fs, hs, ref[:n].numpy(), dist[:n].numpy())
        assert got.shape == (n,)
        assert np.abs(got - want[:n]).max() <= 1e-5
    assert (want >= 0).all() and want[0] == pytest.approx(0, abs=1e-7)  # first pair has no noise


def test_graphics_export_parity_and_export_command(tmp_path):
    m = build_graphics_lpips("random", seed=3).eval()
    m.heads.clamp_()
    meta = {"name": "graphics-lpips", "version": "test", "description": "random heads"}
    diff = E.export(m, tmp_path, meta)
    assert diff <= 1e-5
    check_contract(tmp_path, "graphics-lpips")
    # the parity check does catch a graph that differs from the torch model
    other = build_graphics_lpips("random", seed=4).eval()
    assert E.check_parity(other, E.features_graph(other, meta), E.head_graph(m, meta)) > 1e-5


def test_vectors_file(repo_root):
    v = json.loads((repo_root / "tests" / "vectors" / "lpips_alex_v0.1.json").read_text())
    assert (repo_root / "tests" / "vectors" / "lpips_alex_v0.1.json").stat().st_size < 2e6
    names = v["patch_names"]
    x = (np.array(v["patches_u8"], np.float32).reshape(len(names), 64, 64, 3) / 127.5 - 1).transpose(0, 3, 1, 2)
    x = np.ascontiguousarray(x)
    fs, hs = sessions(repo_root / "crates" / "tmqa-metric" / "models" / "lpips-alex-v0.1")
    feats = fs.run(None, {"patch": x})
    for k, f in enumerate(feats):
        entry = v["features"][f"f{k}"]
        assert list(f.shape[1:]) == entry["shape_chw"]
        np.testing.assert_allclose(f.reshape(len(names), -1).sum(1), entry["sum"], atol=1e-4)
        for name, full in entry["full"].items():
            np.testing.assert_allclose(f[names.index(name)].ravel(), full, atol=1e-5)
        for i in range(len(names)):
            got = [f[i, c, y, xx] for c, y, xx in entry["samples_chw"]]
            np.testing.assert_allclose(got, entry["sample_values"][i], atol=1e-5)
    idx = {n: i for i, n in enumerate(names)}
    for p in v["pairs"]:
        d = distances(fs, hs, x[[idx[p["ref"]]]], x[[idx[p["dist"]]]])[0]
        assert abs(d - p["distance"]) <= 1e-5
    d = {(p["ref"], p["dist"]): p["distance"] for p in v["pairs"]}
    if ("ex_ref", "ex_p0") in d:
        assert abs(d[("ex_ref", "ex_p0")] - 0.722) < 1e-3 and abs(d[("ex_ref", "ex_p1")] - 0.137) < 1e-3
