"""The CLI's ONNX contract (contract/tmqa_contract.json, contract/CONTRACT.md): two graphs.

  features.onnx: patch [N,3,64,64] in [-1,1] -> f0..f4 (unit-normalised AlexNet taps)
  head.onnx:     ref_f0..ref_f4, dist_f0..dist_f4 -> distance [N] (>= 0, not clipped)

The graphs are written node by node with onnx.helper rather than traced, so that they hold
only plain ops (Sub, Div, Conv, Relu, MaxPool, Mul, ReduceSum, Sqrt, Add, LeakyRelu,
ReduceMean) at opset 17 with a symbolic batch dimension N and no shape arithmetic, which
both ONNX Runtime and tract-onnx run. Every export is checked against torch (max abs diff
<= 1e-5) before the files are written.
"""
from pathlib import Path

import numpy as np
import onnx
import torch
from onnx import TensorProto, helper, numpy_helper

from .contract import CHANNELS, FEATURE_NAMES, PATCH, contract
from .model import EPS, SCALE, SHIFT, GraphicsLPIPS

OPSET = 17
IR_VERSION = 8
PARITY_TOL = 1e-5
SPATIAL = tuple(contract()["features_graph"]["spatial_at_64"])

# conv name -> (stride, pad); a MaxPool(3, 2) precedes conv2 and conv3
CONV_GEOMETRY = {"conv1": (4, 2), "conv2": (1, 2), "conv3": (1, 1), "conv4": (1, 1), "conv5": (1, 1)}


def _init(name, arr):
    return numpy_helper.from_array(np.ascontiguousarray(arr, dtype=arr.dtype), name)


def _t(x: torch.Tensor) -> np.ndarray:
    return x.detach().cpu().numpy().astype(np.float32)


def _finish(graph, meta: dict, graph_kind: str) -> onnx.ModelProto:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="tmqa_train")
    model.ir_version = IR_VERSION
    props = {"tmqa.contract": str(contract()["contract_version"]), "tmqa.name": meta["name"],
             "tmqa.version": meta["version"], "tmqa.description": meta["description"],
             "tmqa.graph": graph_kind}
    # contract 2's optional keys (tmqa.trunk, tmqa.min_coverage, tmqa.mos_logistic, ...)
    props |= {k: str(v) for k, v in meta.items() if k.startswith("tmqa.")}
    helper.set_model_props(model, props)
    onnx.checker.check_model(model, full_check=True)
    return model


def features_graph(model: GraphicsLPIPS, meta: dict) -> onnx.ModelProto:
    f = model.features
    inits = [_init("shift", np.array(SHIFT, np.float32).reshape(1, 3, 1, 1)),
             _init("scale", np.array(SCALE, np.float32).reshape(1, 3, 1, 1)),
             _init("channel_axis", np.array([1], np.int64)),
             _init("eps", np.array(EPS, np.float32))]
    nodes = [helper.make_node("Sub", ["patch", "shift"], ["shifted"]),
             helper.make_node("Div", ["shifted", "scale"], ["scaled"])]
    x = "scaled"
    taps = []
    for name, (stride, pad) in CONV_GEOMETRY.items():
        conv = getattr(f, name)
        inits += [_init(f"{name}.weight", _t(conv.weight)), _init(f"{name}.bias", _t(conv.bias))]
        if name in ("conv2", "conv3"):
            nodes.append(helper.make_node("MaxPool", [x], [f"pool_{name}"], kernel_shape=[3, 3], strides=[2, 2]))
            x = f"pool_{name}"
        k = conv.kernel_size[0]
        nodes.append(helper.make_node("Conv", [x, f"{name}.weight", f"{name}.bias"], [f"{name}_out"],
                                      kernel_shape=[k, k], strides=[stride, stride], pads=[pad] * 4))
        nodes.append(helper.make_node("Relu", [f"{name}_out"], [f"relu_{name}"]))
        x = f"relu_{name}"
        taps.append(x)
    outputs = []
    for k, (tap, c, s) in enumerate(zip(taps, CHANNELS, SPATIAL)):
        out = FEATURE_NAMES[k]
        nodes += [helper.make_node("Mul", [tap, tap], [f"sq{k}"]),
                  helper.make_node("ReduceSum", [f"sq{k}", "channel_axis"], [f"ss{k}"], keepdims=1),
                  helper.make_node("Sqrt", [f"ss{k}"], [f"norm{k}"]),
                  helper.make_node("Add", [f"norm{k}", "eps"], [f"norm_eps{k}"]),
                  helper.make_node("Div", [tap, f"norm_eps{k}"], [out])]
        outputs.append(helper.make_tensor_value_info(out, TensorProto.FLOAT, ["N", c, s, s]))
    graph = helper.make_graph(
        nodes, "tmqa_features",
        [helper.make_tensor_value_info("patch", TensorProto.FLOAT, ["N", 3, PATCH, PATCH])],
        outputs, initializer=inits)
    return _finish(graph, meta, "features")


def head_graph(model: GraphicsLPIPS, meta: dict) -> onnx.ModelProto:
    nodes, inits, terms = [], [], []
    inputs = [helper.make_tensor_value_info(f"{side}_f{k}", TensorProto.FLOAT, ["N", c, s, s])
              for side in ("ref", "dist") for k, (c, s) in enumerate(zip(CHANNELS, SPATIAL))]
    for k in range(len(CHANNELS)):
        head = getattr(model.heads, f"lin{k}")
        nodes += [helper.make_node("Sub", [f"ref_f{k}", f"dist_f{k}"], [f"diff{k}"]),
                  helper.make_node("Mul", [f"diff{k}", f"diff{k}"], [f"d{k}"])]
        x = f"d{k}"
        if head.hidden is not None:
            inits.append(_init(f"lin{k}.hidden.weight", _t(head.hidden.weight)))
            nodes += [helper.make_node("Conv", [x, f"lin{k}.hidden.weight"], [f"hid{k}"], kernel_shape=[1, 1]),
                      helper.make_node("LeakyRelu", [f"hid{k}"], [f"act{k}"], alpha=0.2)]
            x = f"act{k}"
        inits.append(_init(f"lin{k}.out.weight", _t(head.out.weight)))
        nodes += [helper.make_node("Conv", [x, f"lin{k}.out.weight"], [f"map{k}"], kernel_shape=[1, 1]),
                  helper.make_node("ReduceMean", [f"map{k}"], [f"layer{k}"], axes=[1, 2, 3], keepdims=0)]
        terms.append(f"layer{k}")
    acc = terms[0]
    for k, t in enumerate(terms[1:], start=1):
        out = "distance" if k == len(terms) - 1 else f"sum{k}"
        nodes.append(helper.make_node("Add", [acc, t], [out]))
        acc = out
    graph = helper.make_graph(nodes, "tmqa_head", inputs,
                              [helper.make_tensor_value_info("distance", TensorProto.FLOAT, ["N"])],
                              initializer=inits)
    return _finish(graph, meta, "head")


def parity_inputs(seed: int = 0, n: int = 6) -> tuple[torch.Tensor, torch.Tensor]:
    """Reference/distorted patch pairs for the parity check: random images plus noisy copies."""
    g = torch.Generator().manual_seed(seed)
    ref = torch.rand(n, 3, PATCH, PATCH, generator=g) * 2 - 1
    noise = torch.randn(n, 3, PATCH, PATCH, generator=g) * torch.linspace(0, 0.5, n).view(n, 1, 1, 1)
    dist = (ref + noise).clamp(-1, 1)
    return ref, dist


def check_parity(model: GraphicsLPIPS, feats: onnx.ModelProto, head: onnx.ModelProto,
                 ref=None, dist=None) -> float:
    """Max abs difference between torch and ONNX Runtime over features and distances."""
    import onnxruntime as ort
    if ref is None:
        ref, dist = parity_inputs()
    model = model.eval()
    with torch.no_grad():
        t_fr, t_fd = model.features(ref), model.features(dist)
        t_d = model.heads(t_fr, t_fd).numpy()
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    fs = ort.InferenceSession(feats.SerializeToString(), so, providers=["CPUExecutionProvider"])
    hs = ort.InferenceSession(head.SerializeToString(), so, providers=["CPUExecutionProvider"])
    o_fr = fs.run(list(FEATURE_NAMES), {"patch": ref.numpy()})
    o_fd = fs.run(list(FEATURE_NAMES), {"patch": dist.numpy()})
    feed = {f"ref_f{k}": o_fr[k] for k in range(5)} | {f"dist_f{k}": o_fd[k] for k in range(5)}
    o_d = hs.run(["distance"], feed)[0]
    diffs = [np.abs(a - b.numpy()).max() for a, b in zip(o_fr + o_fd, list(t_fr) + list(t_fd))]
    diffs.append(np.abs(o_d - t_d).max())
    return float(max(diffs))


def export(model: GraphicsLPIPS, out_dir, meta: dict, tol: float = PARITY_TOL, trunk_meta: dict | None = None) -> float:
    """Write out_dir/features.onnx and out_dir/head.onnx after checking parity (raises if > tol).

    With `trunk_meta` (contract 2) the features graph carries the trunk's own identity and the
    head names it in `tmqa.trunk`, so models trained on one frozen trunk share its file."""
    model = model.eval()
    if trunk_meta is not None:
        meta = meta | {"tmqa.trunk": f"{trunk_meta['name']} {trunk_meta['version']}"}
    feats, head = features_graph(model, trunk_meta or meta), head_graph(model, meta)
    diff = check_parity(model, feats, head)
    if not diff <= tol:
        raise RuntimeError(f"ONNX/torch parity {diff:.3g} exceeds {tol:g}; nothing written")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    onnx.save(feats, out / contract()["features_graph"]["file"])
    onnx.save(head, out / contract()["head_graph"]["file"])
    print(f"wrote {out / 'features.onnx'} and {out / 'head.onnx'}; parity vs torch: max abs diff {diff:.2e}")
    return diff
