#!/usr/bin/env python3
"""Draco checks for tmqa's quantization and mesh sizes (dev script; not needed by the tests).

  draco_compare.py vectors OUT.json
      Writes the reference vectors that crates/tmqa-distort/tests/quantize.rs checks bit for
      bit: a small deterministic mesh and, for several (qp, qt), the positions and texture
      coordinates that Google's decoder returns (DracoPy 2.2, preserve_order=True).

  draco_compare.py models TMQA [MODEL_DIR...]
      On the shared models (default: ../shared/models/*/ with an OBJ): for L1/L5/L10 x the
      paper's (qp, qt) corners, checks that `tmqa distort`'s quantized OBJ equals, bit for
      bit, DracoPy's decoding of the unquantized stimulus, and prints tmqa's Draco size next
      to `draco_encoder -cl 7` on the same mesh.

Run with the dev venv: /root/.venvs/tmqa-dev/bin/python bench/draco_compare.py ...
"""
import json
import os
import struct
import subprocess
import tempfile

import cli_modes  # bench/cli_modes.py, beside this script
import DracoPy
import numpy as np

with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "contract", "conditions.json")) as f:
    LEVEL = json.load(f)["distortions"]["draco_compression_level"]


def f32_hex(values):
    return [struct.pack(">f", float(v)).hex() for v in values]


def decode_preserving_order(points, faces, bits):
    """DracoPy's decoding of `points` (N x 3 float32) quantized to `bits`."""
    data = DracoPy.encode(points, faces, quantization_bits=bits, compression_level=LEVEL, preserve_order=True)
    mesh = DracoPy.decode(data)
    return np.asarray(mesh.points, dtype=np.float32).reshape(-1, 3)


def write_vectors(out_path):
    rng = np.random.default_rng(20230)
    n = 120
    # A wide, off-origin range exercises the float rounding of min, range and delta.
    positions = (rng.normal(size=(n, 3)) * np.array([3.7, 0.011, 120.0]) + np.array([1234.567, -0.5, 7.25])).astype(np.float32)
    uvs = rng.uniform(-0.3, 1.2, size=(n, 2)).astype(np.float32)
    faces = np.array([[i, (i + 1) % n, (i + 7) % n] for i in range(n)], dtype=np.uint32)
    cases = []
    for qp, qt in [(7, 6), (8, 7), (9, 8), (10, 9), (11, 10), (1, 1), (14, 12), (20, 16), (30, 30)]:
        p = decode_preserving_order(positions, faces, qp)
        # Texture coordinates ride as (u, v, 0) points: a zero third component changes
        # neither the per-axis minimum of u, v nor the range (the largest extent).
        t = decode_preserving_order(np.column_stack([uvs, np.zeros(n, np.float32)]), faces, qt)[:, :2]
        cases.append({"qp": qp, "qt": qt, "positions": [f32_hex(r) for r in p], "uvs": [f32_hex(r) for r in t]})
    doc = {
        "about": "Google Draco decoder output (DracoPy {}, preserve_order=True, compression_level={}) for the mesh below; "
        "written by bench/draco_compare.py vectors".format(getattr(DracoPy, "__version__", "2.2"), LEVEL),
        "positions": [f32_hex(r) for r in positions],
        "uvs": [f32_hex(r) for r in uvs],
        "faces": faces.tolist(),
        "cases": cases,
    }
    with open(out_path, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    print("wrote", out_path, os.path.getsize(out_path), "bytes")


def read_obj(path):
    v, vt, fv, ft = [], [], [], []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                v.append([float(x) for x in parts[1:4]])
            elif parts[0] == "vt":
                vt.append([float(x) for x in parts[1:3]])
            elif parts[0] == "f":
                corners = [c.split("/") for c in parts[1:4]]
                fv.append([int(c[0]) - 1 for c in corners])
                ft.append([int(c[1]) - 1 for c in corners])
    return (np.array(v, np.float32), np.array(vt, np.float32), np.array(fv, np.uint32), np.array(ft, np.uint32))


def tmqa_distort(tmqa, src, out, **params):
    cmd = [tmqa, "distort", src, "-o", out, "--json", "--name", "m"]
    for key, value in params.items():
        cmd += ["--" + key, str(value)]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


def compare_models(tmqa, model_dirs):
    print("| model | LoD | faces | qp | qt | bit-exact pos/uv | tmqa bytes | draco_encoder bytes | diff |")
    print("|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for d in model_dirs:
        objs = sorted(x for x in os.listdir(d) if x.endswith(".obj"))
        if not objs:
            continue
        src = os.path.join(d, objs[0])
        name = os.path.basename(d.rstrip("/"))
        with tempfile.TemporaryDirectory() as tmp:
            for lod in [1, 5, 10]:
                plain_dir = os.path.join(tmp, f"plain{lod}")
                plain = tmqa_distort(tmqa, src, plain_dir, lod=lod)
                v, vt, fv, ft = read_obj(plain["path"])
                # draco_encoder would encode OBJ materials as an extra attribute; the stimulus
                # size counts connectivity, positions and texture coordinates only.
                geometry_only = os.path.join(tmp, f"geometry{lod}.obj")
                with open(plain["path"]) as src_obj, open(geometry_only, "w") as dst:
                    dst.writelines(line for line in src_obj if not line.startswith(("mtllib", "usemtl")))
                for qp, qt in [(11, 10), (9, 8), (7, 6)]:
                    q = tmqa_distort(tmqa, src, os.path.join(tmp, "q"), lod=lod, qp=qp, qt=qt)
                    qv, qvt, _, _ = read_obj(q["path"])
                    ref_v = decode_preserving_order(v, fv, qp)
                    ref_t = decode_preserving_order(np.column_stack([vt, np.zeros(len(vt), np.float32)]), ft, qt)[:, :2]
                    exact = np.array_equal(ref_v.view(np.uint32), qv.view(np.uint32)) and np.array_equal(ref_t.view(np.uint32), qvt.view(np.uint32))
                    drc = os.path.join(tmp, "ref.drc")
                    subprocess.run(["draco_encoder", "-i", geometry_only, "-o", drc, "-cl", str(LEVEL), "-qp", str(qp), "-qt", str(qt)], check=True, capture_output=True)
                    ref_size = os.path.getsize(drc)
                    diff = (q["mesh_bytes"] - ref_size) / ref_size * 100
                    worst = max(worst, abs(diff))
                    print(f"| {name} | L{lod} | {q['faces']} | {qp} | {qt} | {'yes' if exact else 'NO'} | {q['mesh_bytes']} | {ref_size} | {diff:+.2f}% |")
    print(f"worst size difference: {worst:.2f}%")


def main():
    cli_modes.run(__doc__, write_vectors, compare_models)


if __name__ == "__main__":
    main()
