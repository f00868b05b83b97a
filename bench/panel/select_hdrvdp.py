"""The paper's stimulus selection (section 4.1) with tmqa: HDR-VDP-2 as the pivot, LPIPS as the
other measure, each mapped to a pseudo-MOS by a logistic fitted on rated stimuli.

    ~/.venvs/tmqa/bin/python bench/panel/select_hdrvdp.py --transfer /work/transfer \\
        --panel /work/transfer/dataset/panel_manifest_scores.csv --out bench/panel/select_hdrvdp

Inputs: the transfer set (python -m tmqa_train transfer-data), whose stimuli were scored with
LPIPS-Alex (`transfer_manifest_scores.csv`, `--model lpips-alex`), and the panel's scores of a
sub-manifest of it (`tmqa score --manifest panel_manifest.csv --metrics=hdrvdp2,...`). The
paper calibrated its two logistics on another rated dataset (the vertex-colour meshes of
Nehmé et al. 2021, not available here); this calibrates them on the transfer labels of the
candidates themselves (raw MOS = 5 - 4 x normalised MOS), so the pseudo-MOS plane is the one
the labels imply. Writes OUT/scores.csv (stimulus, hdrvdp2, lpips), OUT/rated.csv, and runs
`tmqa select` into OUT/selection.csv and OUT/selection.png.
"""
import argparse
import csv
import json
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--transfer", required=True)
    p.add_argument("--panel", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--tmqa", default=str(REPO / "target/release/tmqa"))
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    dataset = Path(a.transfer) / "dataset"
    lpips = {r["stimulus"]: r["score"] for r in csv.DictReader(open(dataset / "transfer_manifest_scores.csv"))}
    labels = {r["stimulus"]: float(r["mos"]) for r in csv.DictReader(open(Path(a.transfer) / "measures.csv"))}
    panel = list(csv.DictReader(open(a.panel)))
    with open(out / "scores.csv", "w", newline="") as f, open(out / "rated.csv", "w", newline="") as g:
        scores, rated = csv.writer(f, lineterminator="\n"), csv.writer(g, lineterminator="\n")
        scores.writerow(["stimulus", "hdrvdp2", "lpips"])
        rated.writerow(["stimulus", "hdrvdp2", "lpips", "mos"])
        for r in panel:
            s = r["stimulus"]
            scores.writerow([s, r["hdrvdp2"], lpips[s]])
            rated.writerow([s, r["hdrvdp2"], lpips[s], f"{5 - 4 * labels[s]:.6f}"])
    manifest = Path(a.panel).with_name(Path(a.panel).name.replace("_scores.csv", ".csv"))
    run = subprocess.run([a.tmqa, "select", "--manifest", str(manifest), "--scores", str(out / "scores.csv"),
                          "--pivot", "hdrvdp2", "--other", "lpips", "--calibrate", str(out / "rated.csv"),
                          "--n", str(a.n), "-o", str(out / "selection.csv"), "--json"],
                         check=True, capture_output=True, text=True)
    result = json.loads(run.stdout)
    (out / "select.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
