#!/usr/bin/env bash
# Dev-only: holds tmqa-hdrvdp to the reference HDR-VDP 2.2.2 MATLAB code run under GNU Octave.
#
#   bench/panel/hdrvdp_compare.sh [PAIRS_CSV] [N] [PPD]
#
# PAIRS_CSV  default /work/panel-pairs/pairs.csv (columns pair,model,stimulus,reference_png,
#            distorted_png,...); the first N (default 50) rows are compared, test = distorted.
# PPD        default 38.61238790594677 (the study display of docs/metrics.md, section HDR-VDP-2).
# HDRVDP_DIR, WORK: see hdrvdp_env.sh (the Octave set-up and its shims).
set -euo pipefail
PAIRS=${1:-/work/panel-pairs/pairs.csv}
N=${2:-50}
PPD=${3:-38.61238790594677}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
[ -f "$PAIRS" ] || { echo "no pairs file $PAIRS" >&2; exit 2; }
source "$ROOT/bench/panel/hdrvdp_env.sh"
mkdir -p "$WORK/out"
rm -f "$WORK"/out/*

# test (distorted) and reference PNG of the first N pairs
python3 - "$PAIRS" "$N" > "$WORK/list.txt" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))[: int(sys.argv[2])]
for r in rows:
    print(r["distorted_png"], r["reference_png"])
PY

(cd "$ROOT" && cargo build --release -q -p tmqa-hdrvdp --example hdrvdp_pairs)
"$ROOT/target/release/examples/hdrvdp_pairs" "$WORK/list.txt" "$PPD" "$WORK/out"

hdrvdp_octave "hdrvdp_ref('$WORK/list.txt', $PPD, '$WORK/out');"

python3 - "$WORK/out/compare.tsv" <<'PY'
import statistics, sys
rows = [list(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
rel = lambda a, b: abs(a - b) / max(abs(a), 1e-12)
dq = [rel(r[1], r[2]) for r in rows]
dp = [rel(r[3], r[4]) for r in rows]
dm = [r[5] for r in rows]
tr = statistics.median(r[6] for r in rows)
to = statistics.median(r[7] for r in rows)
print(f"| pairs | Q rel. diff max / median | P_det rel. diff max / median | P_map abs. diff max / median | s per pair: Octave / ours |")
print(f"|---|---|---|---|---|")
print(f"| {len(rows)} | {max(dq):.2e} / {statistics.median(dq):.2e} | {max(dp):.2e} / {statistics.median(dp):.2e} "
      f"| {max(dm):.2e} / {statistics.median(dm):.2e} | {tr:.3f} / {to:.3f} (x{tr / to:.1f}) |")
print(f"Q range of the reference: {min(r[1] for r in rows):.3f} .. {max(r[1] for r in rows):.3f}; "
      f"P_det range: {min(r[3] for r in rows):.4f} .. {max(r[3] for r in rows):.4f}")
PY
