#!/usr/bin/env python3
"""Scores without images for the `tmqa evaluate` example (docs/evaluate.md): the distortion
parameters themselves (lod, qp, qt, ts, tq) and `hrc_mean`, the mean normalised MOS that the
stimuli of the same HRC (lod, qp, qt, ts, tq) got in the other folds (out of fold: a stimulus
never sees its own fold's MOS; the other folds' overall mean where its HRC was not rated there).

Standard library only. Example:
  python3 bench/evaluate_example.py ../shared/data/tmqa/tmqa_mos.csv /tmp/hrc_scores.csv
"""
import csv
import sys
from collections import defaultdict

PARAMS = ["lod", "qp", "qt", "ts", "tq"]


def main(mos_csv, out_csv):
    with open(mos_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    by_hrc = defaultdict(lambda: defaultdict(list))  # hrc -> fold -> [mos]
    by_fold = defaultdict(list)
    for r in rows:
        by_hrc[tuple(r[p] for p in PARAMS)][r["test_fold"]].append(float(r["mos"]))
        by_fold[r["test_fold"]].append(float(r["mos"]))
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stimulus", *PARAMS, "hrc_mean"])
        for r in rows:
            fold = r["test_fold"]
            others = [m for k, ms in by_hrc[tuple(r[p] for p in PARAMS)].items() if k != fold for m in ms]
            if not others:
                others = [m for k, ms in by_fold.items() if k != fold for m in ms]
            w.writerow([r["stimulus"], *(r[p] for p in PARAMS), repr(sum(others) / len(others))])
    print(f"wrote {out_csv}: {len(rows)} stimuli")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
