#!/usr/bin/env python3
"""Compares our LoD simplification with pymeshlab's texture-aware quadric edge collapse on
every shared model at L1, L5, L9 and L10 (paper section 3.3).

Geometry: symmetric RMS and Hausdorff distance to the source, with MeshLab's Hausdorff filter
(uniform-grid closest-point queries on the surfaces) in both directions (simplified -> source
and source -> simplified), the same number of face samples for both tools; distances are in
thousandths of the source's bounding-box diagonal. Symmetric RMS is the RMS over the samples
of both directions, Hausdorff the larger maximum.

Texture: with a `tmqa` binary (--tmqa, else $CARGO_TARGET_DIR/release/tmqa when built), the
albedo render (`tmqa render --mode albedo`, camera and normalisation from the source) of each
simplified mesh against the source's, PSNR over the pixels that either object covers
(`--mode mask`); without one the table is geometry only and says so.

Usage: /root/.venvs/tmqa-dev/bin/python bench/simplify_compare.py [--out DIR] [--samples N]
(CARGO_TARGET_DIR says where the `simplify_levels` example is built.)
"""

import argparse
import math
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import simplify_common as common
from PIL import Image

LEVELS = [1, 5, 9, 10]


def one_way(ms, sampled, target, samples):
    r = ms.get_hausdorff_distance(sampledmesh=sampled, targetmesh=target, samplevert=False, sampleedge=False,
                                  sampleface=True, samplenum=samples)
    return r["RMS"], r["max"], r["n_samples"]


def distances(source_obj, simplified_obj, samples):
    """(symmetric RMS, Hausdorff, bbox diagonal) between two OBJ files."""
    ms = common.load(source_obj)
    diagonal = ms.current_mesh().bounding_box().diagonal()
    ms.load_new_mesh(str(simplified_obj))
    rms1, max1, n1 = one_way(ms, 1, 0, samples)
    rms2, max2, n2 = one_way(ms, 0, 1, samples)
    rms = math.sqrt((n1 * rms1 ** 2 + n2 * rms2 ** 2) / (n1 + n2))
    return rms, max(max1, max2), diagonal


def render(tmqa, mesh, reference, mode, png):
    subprocess.run([str(tmqa), "render", str(mesh), "--reference", str(reference), "--mode", mode, "-o", str(png)],
                   check=True, capture_output=True)
    return np.asarray(Image.open(png).convert("RGB"), dtype=np.float64)


def albedo_psnr(tmqa, source_obj, simplified_obj, work):
    """PSNR (dB) of the simplified mesh's albedo render against the source's, over the
    pixels that either object covers."""
    ref = render(tmqa, source_obj, source_obj, "albedo", work / "ref_albedo.png")
    ref_mask = render(tmqa, source_obj, source_obj, "mask", work / "ref_mask.png").max(axis=2) > 127
    img = render(tmqa, simplified_obj, source_obj, "albedo", work / "albedo.png")
    mask = render(tmqa, simplified_obj, source_obj, "mask", work / "mask.png").max(axis=2) > 127
    covered = ref_mask | mask
    mse = ((ref - img)[covered] ** 2).mean()
    return float("inf") if mse == 0 else 10 * math.log10(255 ** 2 / mse)


def point_textures_at_source(meshlab_obj, source_obj):
    """MeshLab's MTL names textures relative to where it saved (and a texture it failed to
    read as dummy.png): point them at the source's files, as our OBJs do."""
    source_dir = source_obj.parent
    source_textures = sorted({line.split()[-1] for mtl in source_dir.glob("*.mtl") for line in mtl.read_text().splitlines()
                              if line.strip().startswith("map_Kd")})
    mtl = Path(str(meshlab_obj) + ".mtl")
    lines = []
    for line in mtl.read_text().splitlines():
        if line.strip().startswith("map_Kd"):
            name = line.split()[-1]
            if not (source_dir / name).is_file() and len(source_textures) == 1:
                name = source_textures[0]
            line = f"map_Kd {(source_dir / name).resolve()}"
        lines.append(line)
    mtl.write_text("\n".join(lines) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="where the simplified OBJs go (default: a temporary directory)")
    parser.add_argument("--samples", type=int, default=200_000)
    parser.add_argument("--models", nargs="*", help="only these shared models (default: all)")
    parser.add_argument("--no-build", action="store_true", help="use the example binary as it is")
    parser.add_argument("--tmqa", type=Path, default=common.TARGET_DIR / "release" / "tmqa", help="tmqa CLI for the renders")
    args = parser.parse_args()
    tmqa = args.tmqa if args.tmqa.is_file() else None
    if not args.no_build:
        common.build_ours()
    out = args.out or Path(tempfile.mkdtemp(prefix="simplify_compare_"))
    if tmqa is None:
        print(f"Geometry only: no tmqa binary at {args.tmqa} for the albedo-render PSNR columns.")
    print(f"distances x 1e-3 of the bounding-box diagonal, {args.samples} face samples per direction\n")
    print("| model | level | target | faces ours | faces MeshLab | RMS ours | RMS MeshLab | RMS ratio | Hausdorff ours | Hausdorff MeshLab"
          + (" | PSNR ours | PSNR MeshLab |" if tmqa else " |"))
    print("|---" * (12 if tmqa else 10) + "|")
    ratios = []
    for name, obj in common.shared_models():
        if args.models and name not in args.models:
            continue
        source = common.load(obj)  # held: a MeshSet's meshes die with it
        f0 = source.current_mesh().face_number()
        targets = common.lod_face_targets(f0)
        ours_dir, meshlab_dir = out / "ours" / name, out / "meshlab" / name
        meshlab_dir.mkdir(parents=True, exist_ok=True)
        report = common.run_ours(obj, ours_dir, LEVELS)
        ours_faces = {entry["level"]: entry["faces"] for entry in report["levels"]}
        for level in LEVELS:
            target = targets[level - 1]
            ms = common.load(obj)
            common.meshlab_decimate(ms, target)
            meshlab_obj = meshlab_dir / f"L{level}.obj"
            ms.save_current_mesh(str(meshlab_obj), save_textures=False)
            point_textures_at_source(meshlab_obj, obj)
            meshlab_faces = ms.current_mesh().face_number()
            rows = [(f"L{level}", ours_dir / f"L{level}.obj", ours_faces[level])]
            # MeshLab may stop short of the target (no valid collapse left): then the level's
            # row compares meshes of different sizes, and one more row compares ours at
            # MeshLab's face count, the comparison the target is about.
            short = meshlab_faces > 1.01 * target
            if short:
                at_dir = ours_dir / f"at_meshlab_L{level}"
                extra = common.run_ours(obj, at_dir, [f"f{meshlab_faces}"])
                rows.append((f"L{level} at MeshLab's faces", at_dir / f"F{meshlab_faces}.obj", extra["levels"][0]["faces"]))
            rms_m, hd_m, diagonal = distances(obj, meshlab_obj, args.samples)
            psnr_m = albedo_psnr(tmqa, obj, meshlab_obj, meshlab_dir) if tmqa else None
            scale = 1e3 / diagonal
            for label, ours_obj, faces in rows:
                rms_o, hd_o, _ = distances(obj, ours_obj, args.samples)
                # Below 2000 faces both leave the source as it is: no ratio to take.
                unchanged = rms_m * scale < 1e-6
                ratio = float("nan") if unchanged else rms_o / rms_m
                same_size = abs(faces - meshlab_faces) <= 0.01 * meshlab_faces
                if not unchanged and same_size:
                    ratios.append(ratio)
                row = (f"| {name} | {label} | {target} | {faces} | {meshlab_faces} | {rms_o * scale:.4f} | "
                       f"{rms_m * scale:.4f} | {ratio:.3f}{'' if same_size else ' (sizes differ)'} | {hd_o * scale:.3f} | {hd_m * scale:.3f} |")
                if tmqa:
                    row += f" {albedo_psnr(tmqa, obj, ours_obj, ours_obj.parent):.2f} | {psnr_m:.2f} |"
                print(row, flush=True)
    if ratios:
        geometric_mean = math.exp(sum(map(math.log, ratios)) / len(ratios))
        print(f"\nRMS ratio ours/MeshLab over the rows of equal face counts: geometric mean {geometric_mean:.3f}, worst {max(ratios):.3f} (target <= 1.1)")
    print(f"meshes in {out}")


if __name__ == "__main__":
    main()
