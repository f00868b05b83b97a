#!/usr/bin/env bash
# Dev-only: holds tmqa-hdrvdp to the reference HDR-VDP 2.2.2 MATLAB code run under GNU Octave.
#
#   bench/panel/hdrvdp_compare.sh [PAIRS_CSV] [N] [PPD]
#
# PAIRS_CSV  default /work/panel-pairs/pairs.csv (columns pair,model,stimulus,reference_png,
#            distorted_png,...); the first N (default 50) rows are compared, test = distorted.
# PPD        default 38.61238790594677 (the study display of docs/metrics.md, section HDR-VDP-2).
# HDRVDP_DIR, WORK: see hdrvdp_env.sh (the Octave set-up and its shims).
# Writes $WORK/compare_{matlab,octave}.tsv (per pair) and prints the agreement table.
set -euo pipefail
PAIRS=${1:-/work/panel-pairs/pairs.csv}
N=${2:-50}
PPD=${3:-38.61238790594677}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
[ -f "$PAIRS" ] || { echo "no pairs file $PAIRS" >&2; exit 2; }
source "$ROOT/bench/panel/hdrvdp_env.sh"
mkdir -p "$WORK/ref" "$WORK/matlab" "$WORK/octave"
rm -f "$WORK"/ref/* "$WORK"/matlab/* "$WORK"/octave/*

# test (distorted) and reference PNG of the first N pairs
python3 - "$PAIRS" "$N" > "$WORK/list.txt" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))[: int(sys.argv[2])]
for r in rows:
    print(r["distorted_png"], r["reference_png"])
PY

# Ours twice: as shipped (MATLAB's imresize) and with Octave's imresize, to isolate that one
# difference. The reference once, under Octave.
(cd "$ROOT" && cargo build --release -q -p tmqa-hdrvdp --example hdrvdp_pairs)
"$ROOT/target/release/examples/hdrvdp_pairs" "$WORK/list.txt" "$PPD" "$WORK/matlab"
(cd "$ROOT" && cargo build --release -q -p tmqa-hdrvdp --example hdrvdp_pairs --features octave-imresize \
   --target-dir "$WORK/target")
"$WORK/target/release/examples/hdrvdp_pairs" "$WORK/list.txt" "$PPD" "$WORK/octave"
hdrvdp_octave "hdrvdp_ref('$WORK/list.txt', $PPD, '$WORK/ref');"
for v in matlab octave; do
  hdrvdp_octave "hdrvdp_cmp('$WORK/ref', '$WORK/$v', '$WORK/compare_$v.tsv');"
done

python3 - "$WORK" <<'PY'
import statistics, sys
def rel(a, b):
    return abs(a - b) / max(abs(a), 1e-12)
print("| tmqa-hdrvdp build | pairs | Q rel. diff max / median | P_det rel. diff max / median "
      "| P_map abs. diff max / median | pixels > 1e-3 (worst pair) | s per pair: Octave / ours |")
print("|---|---|---|---|---|---|---|")
for v, label in (("matlab", "default (MATLAB imresize)"), ("octave", "`--features octave-imresize`")):
    rows = [list(map(float, l.split())) for l in open(f"{sys.argv[1]}/compare_{v}.tsv") if l.strip()]
    dq = [rel(r[1], r[2]) for r in rows]
    dp = [rel(r[3], r[4]) for r in rows]
    dm = [r[5] for r in rows]
    tr = statistics.median(r[7] for r in rows)
    to = statistics.median(r[8] for r in rows)
    print(f"| {label} | {len(rows)} | {max(dq):.1e} / {statistics.median(dq):.1e} "
          f"| {max(dp):.1e} / {statistics.median(dp):.1e} | {max(dm):.1e} / {statistics.median(dm):.1e} "
          f"| {100 * max(r[6] for r in rows):.3f} % | {tr:.2f} / {to:.2f} (x{tr / to:.1f}) |")
    over = [int(r[0]) for r in rows if r[5] > 1e-3]
    print(f"<!-- {v}: pairs with a P_map difference over 1e-3: {over} -->")
rows = [list(map(float, l.split())) for l in open(f"{sys.argv[1]}/compare_matlab.tsv") if l.strip()]
print(f"\nReference Q: {min(r[1] for r in rows):.3f} .. {max(r[1] for r in rows):.3f}; "
      f"P_det: {min(r[3] for r in rows):.4f} .. {max(r[3] for r in rows):.4f}")
PY
