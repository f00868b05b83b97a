#!/usr/bin/env python3
"""Benchmark: all ten LoDs of the smithsonian scan (100k faces), ours vs pymeshlab, in one run.

- ours: the `simplify_levels` example, one progressive pass for L1..L10; its own timing of
  the simplification (source already loaded) and the process's wall time (load, simplify,
  write ten OBJs);
- pymeshlab: MeshLab's texture-aware quadric edge collapse with the paper's settings (docs/paper-conditions.md), (a) each
  level from the source, as a dataset generator that wants the paper's levels does, and
  (b) chained (L1 from the source, L2 from L1, ...), its fastest way to ten levels; the
  filter time only (the source is loaded once and copied).

Usage: /root/.venvs/tmqa-dev/bin/python bench/simplify_bench.py [--model NAME] [--no-build] [--rounds N]
"""

import argparse
import tempfile
import time
from pathlib import Path

import simplify_common as common


def meshlab_each_from_source(obj, targets):
    ms = common.load(obj)
    elapsed = 0.0
    for target in targets:
        ms.set_current_mesh(0)
        ms.generate_copy_of_current_mesh()
        started = time.perf_counter()
        common.meshlab_decimate(ms, target)
        elapsed += time.perf_counter() - started
        ms.delete_current_mesh()
    return elapsed


def meshlab_chained(obj, targets):
    ms = common.load(obj)
    started = time.perf_counter()
    for target in targets:
        common.meshlab_decimate(ms, target)
    return time.perf_counter() - started, ms.current_mesh().face_number()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="smithsonian_usnm1145291")
    parser.add_argument("--no-build", action="store_true", help="use the example binary as it is")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds of the three runs; the best of each is compared")
    args = parser.parse_args()
    if not args.no_build:
        common.build_ours()
    obj = dict(common.shared_models())[args.model]
    source = common.load(obj)  # held: a MeshSet's meshes die with it
    targets = common.lod_face_targets(source.current_mesh().face_number())
    ours, ours_wall, each, chained = [], [], [], []
    for round_ in range(args.rounds):
        with tempfile.TemporaryDirectory() as out:
            started = time.perf_counter()
            report = common.run_ours(obj, Path(out), range(1, 11))
            ours_wall.append(time.perf_counter() - started)
        ours.append(report["simplify_s"])
        each.append(meshlab_each_from_source(obj, targets))
        seconds, chained_faces = meshlab_chained(obj, targets)
        chained.append(seconds)
        print(f"round {round_ + 1}: ours {ours[-1]:.2f} s, pymeshlab each level {each[-1]:.2f} s, chained {chained[-1]:.2f} s", flush=True)
    ours_best, each_best, chained_best = min(ours), min(each), min(chained)
    print(f"{args.model}: {report['faces0']} faces, targets {targets}; best of {args.rounds} alternating rounds")
    print(f"ours, one progressive pass:      simplify {ours_best:7.2f} s   (process wall incl. load + 10 OBJ writes {min(ours_wall):.2f} s)")
    print(f"pymeshlab, each level from source: {each_best:7.2f} s   ratio pymeshlab/ours {each_best / ours_best:.1f}x")
    print(f"pymeshlab, chained L1->L10:        {chained_best:7.2f} s   ratio pymeshlab/ours {chained_best / ours_best:.1f}x"
          f"   (its L10 has {chained_faces} faces)")
    print(f"our L10 has {report['levels'][-1]['faces']} faces")


if __name__ == "__main__":
    main()
