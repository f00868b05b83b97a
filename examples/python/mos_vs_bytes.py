"""Score a small grid of distortions of one mesh from Python and plot predicted MOS against
the stimulus's size in bytes (a rate-quality plot, as `tmqa rd` draws from the CLI).

    pip install <the tmqa wheel> matplotlib
    python examples/python/mos_vs_bytes.py [MESH] [-o mos_vs_bytes.png]

MESH defaults to the built-in pebble. Each stimulus is made in memory by `tmqa.distort`, the
reference is rendered once by the `Metric` (its reference cache) and every stimulus is scored
against it; one series per JPEG quality, the level of detail along each series.
"""

from __future__ import annotations

import argparse

import matplotlib.pyplot as plt
import tmqa

LODS = [1, 4, 7, 10]
QUALITIES = [90, 50, 10]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mesh", nargs="?", default="builtin:pebble")
    parser.add_argument("-o", "--output", default="mos_vs_bytes.png")
    args = parser.parse_args()

    reference = tmqa.load_mesh(args.mesh)
    metric = tmqa.Metric()  # tmqa-fused: a distance and a predicted MOS
    grid = [(lod, tq) for tq in QUALITIES for lod in LODS]
    stimuli = [tmqa.distort(reference, lod=lod, qp=11, qt=10, tq=tq) for lod, tq in grid]
    scores = metric.score_many(reference, stimuli)

    fig, ax = plt.subplots(figsize=(6, 4))
    for tq in QUALITIES:
        points = [(s.sizes["total_bytes"], r.mos, lod) for (lod, q), s, r in zip(grid, stimuli, scores) if q == tq]
        ax.plot([p[0] / 1000 for p in points], [p[1] for p in points], "o-", label=f"JPEG Q{tq}")
        for kb, mos, lod in points:
            ax.annotate(f"L{lod}", (kb / 1000, mos), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("stimulus size (kB: Draco mesh + JPEG texture)")
    ax.set_ylabel(f"predicted MOS ({metric.model['name']})")
    ax.set_ylim(1, 5)
    ax.set_title(f"{reference.name}: MOS against bytes")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    for (lod, tq), s, r in zip(grid, stimuli, scores):
        print(f"L{lod:<2} Q{tq:<3} {s.sizes['total_bytes']:>9} bytes  MOS {r.mos:.2f} ({r.mos_label})")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
