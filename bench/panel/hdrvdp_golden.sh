#!/usr/bin/env bash
# Dev-only: regenerates crates/tmqa-hdrvdp/tests/golden/ (PNG pairs and values.json) from the
# reference HDR-VDP 2.2.2 run under GNU Octave (set-up: hdrvdp_env.sh).
#
#   bench/panel/hdrvdp_golden.sh OUTDIR [PAIRS_CSV] [ROWS]
#
# Besides the synthetic pairs made by hdrvdp_golden.m, crops 96 x 112 pixels from the centre of
# the render pairs in rows ROWS (default "1 26", 1-based) of PAIRS_CSV (default
# /work/panel-pairs/pairs.csv; skipped when absent), test = distorted, at the study's ppd.
set -euo pipefail
OUT=$(cd "${1:?usage: hdrvdp_golden.sh OUTDIR [PAIRS_CSV] [ROWS]}" && pwd)
PAIRS=${2:-/work/panel-pairs/pairs.csv}
ROWS=${3:-1 26}
PPD=38.61238790594677
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
source "$ROOT/bench/panel/hdrvdp_env.sh"
CELL="{}"
if [ -f "$PAIRS" ]; then
  CELL=$(python3 - "$PAIRS" "$PPD" $ROWS <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
ppd = sys.argv[2]
items = []
for k in sys.argv[3:]:
    r = rows[int(k) - 1]
    # 550 x 650 renders: rows 228..323, columns 270..381 (1-based) hold the object's centre
    items.append(f"{{'render_{k}', '{r['distorted_png']}', '{r['reference_png']}', 228, 270, 96, 112, {ppd}}}")
print("{" + ", ".join(items) + "}")
PY
)
fi
hdrvdp_octave "hdrvdp_golden('$OUT', $CELL);"
