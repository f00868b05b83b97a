"""`tmqa evaluate` on the comparison panel's scores of the transfer set (issue 21): every
metric column of `tmqa score --manifest panel_manifest.csv --metrics=hdrvdp2,icid,cmdm-visible`
(the default model's distance and predicted MOS, the baselines, HDR-VDP-2, iCID, CMDM_vis)
against the transferred TMQA labels (dataset.csv, the authors' CSV layout), per fold of the
5-fold leave-sources-out split bench/fidelity.py uses (sources sorted by name, source i in
fold i mod 5), written as the authors' fold files.

    ~/.venvs/tmqa/bin/python bench/panel/evaluate_transfer.py --transfer /work/transfer \\
        --scores /work/transfer/dataset/panel_manifest_scores.csv --out bench/panel/evaluate_transfer
"""
import argparse
import csv
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
N_FOLDS = 5
METRICS = "score,mos,psnr,ssim,ms_ssim,hdrvdp2,icid,cmdm_visible"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--transfer", required=True)
    p.add_argument("--scores", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--tmqa", default=str(REPO / "target/release/tmqa"))
    a = p.parse_args()
    out = Path(a.out)
    folds = out / "folds"
    folds.mkdir(parents=True, exist_ok=True)
    scored = {r["stimulus"] for r in csv.DictReader(open(a.scores))}
    labels = [r for r in csv.DictReader(open(Path(a.transfer) / "dataset.csv")) if r["stimulus"] in scored]
    sources = sorted({r["Model"] for r in labels})
    fold_of = {s: i % N_FOLDS for i, s in enumerate(sources)}
    with open(out / "labels.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(labels[0]), lineterminator="\n", quoting=csv.QUOTE_NONNUMERIC)
        w.writeheader()
        w.writerows({k: (float(v) if k in ("MOS", "CI") else v) for k, v in r.items()} for r in labels)
    for k in range(N_FOLDS):
        with open(folds / f"Transfer_20%_TestList_k{k}.csv", "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n", quoting=csv.QUOTE_NONNUMERIC)
            w.writerow(["Model", "stimulus", "MOS"])
            w.writerows([r["Model"], r["stimulus"], float(r["MOS"])] for r in labels if fold_of[r["Model"]] == k)
    run = subprocess.run([a.tmqa, "evaluate", "--scores", a.scores, "--mos", str(out / "labels.csv"),
                          "--folds", str(folds), "--metrics", METRICS, "-o", str(out)],
                         capture_output=True, text=True)
    (out / "evaluate.txt").write_text(run.stdout + run.stderr)
    print(run.stdout + run.stderr)
    run.check_returncode()


if __name__ == "__main__":
    main()
