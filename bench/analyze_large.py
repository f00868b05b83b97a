#!/usr/bin/env python3
"""`tmqa analyze` on a table the size of the paper's whole grid (dev script).

  analyze_large.py [--tmqa PATH] [--sources 55] [--keep DIR]

Writes a stimuli table (manifest.csv, the columns of tmqa_conditions::dataset::STIMULI_COLUMNS)
and a scores table (manifest_scores.csv: stimulus, model, score, mos, ...) for SOURCES x the
paper's 6250 parameter combinations (55 sources: 343,750 stimuli, the paper's section 6), the
predicted MOS a made-up function of the levels plus noise, in a temporary folder, then runs
`tmqa analyze` on it (with --source-factor, the largest model: 321 columns) and prints its wall
time, CPU time and peak memory. The tables are shuffled so that the join by stimulus is
exercised.
"""
import argparse
import os
import random
import subprocess
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
LOD = range(1, 11)
QP = [7, 8, 9, 10, 11]
QT = [6, 7, 8, 9, 10]
TS = [2048, 1440, 1024, 712, 512]
TQ = [90, 75, 50, 25, 10]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tmqa", default=os.path.join(REPO, "target/release/tmqa"))
    parser.add_argument("--sources", type=int, default=55)
    parser.add_argument("--keep", help="write the tables and the report here instead of a temporary folder")
    args = parser.parse_args()
    rng = random.Random(343750)
    folder = args.keep or tempfile.mkdtemp()
    os.makedirs(folder, exist_ok=True)
    rows = []
    for s in range(args.sources):
        model = f"source{s:02d}"
        offset, density = rng.uniform(-0.5, 0.5), rng.uniform(0.0, 1.0)
        for lod in LOD:
            for qp in QP:
                for qt in QT:
                    for ts in TS:
                        for tq in TQ:
                            name = f"{model}_simpL{lod}_qp{qp}_qt{qt}_decompJPEG_{ts}x{ts}_Q{tq}"
                            mos = (3.5 + offset - 0.05 * lod * (1 + density) - 0.4 * (11 - qp) * (1 - 0.05 * lod)
                                   - 0.3 * (10 - qt) + 0.0002 * ts + 0.005 * tq + rng.gauss(0, 0.3))
                            rows.append((name, model, lod, qp, qt, ts, tq, mos))
    rng.shuffle(rows)
    start = time.perf_counter()
    with open(os.path.join(folder, "manifest.csv"), "w") as f:
        f.write("stimulus,model,lod,qp,qt,ts,tq,faces,vertices,mesh_bytes,texture_bytes,total_bytes,path\n")
        for name, model, lod, qp, qt, ts, tq, _ in rows:
            f.write(f"{name},{model},{lod},{qp},{qt},{ts},{tq},1000,500,1,1,2,{model}/{name}.obj\n")
    rng.shuffle(rows)
    with open(os.path.join(folder, "manifest_scores.csv"), "w") as f:
        f.write("stimulus,model,score,view_scores,patches,mos,psnr,ssim,ms_ssim,metric\n")
        for name, model, *_, mos in rows:
            f.write(f"{name},{model},{(5 - mos) / 10:.6f},{(5 - mos) / 10:.6f},64,{mos:.6f},30.0,0.9,0.9,bench\n")
    print(f"{len(rows)} stimuli of {args.sources} sources written to {folder} in {time.perf_counter() - start:.1f} s "
          f"(scores table {os.path.getsize(os.path.join(folder, 'manifest_scores.csv')) / 1e6:.0f} MB, "
          f"stimuli table {os.path.getsize(os.path.join(folder, 'manifest.csv')) / 1e6:.0f} MB)")
    command = ["/usr/bin/time", "-f", "%e %U %S %M", args.tmqa, "analyze",
               os.path.join(folder, "manifest_scores.csv"), "--source-factor", "-o", os.path.join(folder, "report")]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        print(result.stdout, result.stderr)
        raise SystemExit(result.returncode)
    wall, user, system, peak = result.stderr.strip().splitlines()[-1].split()
    print(result.stdout.strip())
    print(f"tmqa analyze: {wall} s wall, {float(user) + float(system):.1f} s CPU, {int(peak) / 1024:.0f} MiB peak")


if __name__ == "__main__":
    main()
