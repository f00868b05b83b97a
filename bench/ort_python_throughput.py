"""onnxruntime-python on the embedded model's graphs, the same work as the Rust example
`inference_throughput`: features of N reference and N distorted patches, then the head;
best of R runs. Prints one JSON line. Usage: python ort_python_throughput.py MODEL_DIR N R"""
import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort

model_dir, pairs, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
options = ort.SessionOptions()
options.intra_op_num_threads = os.cpu_count()
options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
features = ort.InferenceSession(os.path.join(model_dir, "features.onnx"), options, providers=["CPUExecutionProvider"])
head = ort.InferenceSession(os.path.join(model_dir, "head.onnx"), options, providers=["CPUExecutionProvider"])
rng = np.random.default_rng(0)
ref = rng.uniform(-1, 1, (pairs, 3, 64, 64)).astype(np.float32)
dist = np.clip(ref + rng.normal(0, 0.1, ref.shape).astype(np.float32), -1, 1)
names = [o.name for o in features.get_outputs()]
best = float("inf")
for _ in range(repeats):
    start = time.perf_counter()
    fr = features.run(None, {"patch": ref})
    fd = features.run(None, {"patch": dist})
    feeds = {f"ref_{n}": a for n, a in zip(names, fr)}
    feeds.update({f"dist_{n}": a for n, a in zip(names, fd)})
    head.run(None, feeds)
    best = min(best, time.perf_counter() - start)
print(json.dumps({"backend": f"onnxruntime-python {ort.__version__}", "pairs": pairs, "repeats": repeats,
                  "best_s": round(best, 6), "pairs_per_s": round(pairs / best, 1)}))
