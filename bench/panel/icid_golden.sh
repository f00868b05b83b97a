#!/usr/bin/env bash
# Golden values of crates/tmqa-metric/tests/icid.rs: the authors' iCID.m (iCID_Metric 1.00)
# under GNU Octave with MATLAB's semantics (bench/panel/octave_matlab_compat) on small pairs
# committed beside them: two crops of real render pairs, a procedural pair large enough to be
# downsampled (shorter side 400 px: f = 2) with saturated colours whose filtered a*, b* pass
# the table's +-128 clip, and the non-default options on them.
#
#   ICID_REF=/path/to/iCID_Metric bash bench/panel/icid_golden.sh [PAIRS.csv]
#
# PAIRS.csv (default /work/panel-pairs/pairs.csv) gives the renders the crops are cut from.
# Needs python with numpy and pillow (PYTHON, default ~/.venvs/tmqa/bin/python) and octave
# with its image package. Writes crates/tmqa-metric/tests/golden/icid.json and icid_*.png.
set -euo pipefail
: "${ICID_REF:?set ICID_REF to the iCID_Metric folder (Netflix/vmaf matlab/cid_icid/iCID/iCID_Metric)}"
repo="$(cd "$(dirname "$0")/../.." && pwd)"
pairs="${1:-/work/panel-pairs/pairs.csv}"
py="${PYTHON:-$HOME/.venvs/tmqa/bin/python}"
gold="$repo/crates/tmqa-metric/tests/golden"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$gold"

"$py" - "$pairs" "$gold" "$tmp/list.csv" <<'EOF'
import csv, sys
import numpy as np
from PIL import Image

pairs, gold, listing = sys.argv[1:]
rows = list(csv.DictReader(open(pairs)))
cases = []

def save(name, ref, dist, options=""):
    for tag, img in (("ref", ref), ("dist", dist)):
        Image.fromarray(img).save(f"{gold}/icid_{name}_{tag}.png", optimize=True)
    cases.append((name, name, options))

# Crops of two real pairs (a mild and a severe stimulus), 160 x 128 around the image centre.
# First stimulus of the first model, fifth of the fifth (the models' order of pairs.csv).
for name, row in (("render_mild", rows[0]), ("render_severe", rows[min(28, len(rows) - 1)])):
    ref = np.asarray(Image.open(row["reference_png"]).convert("RGB"))
    dist = np.asarray(Image.open(row["distorted_png"]).convert("RGB"))
    y0, x0 = ref.shape[0] // 2 - 64, ref.shape[1] // 2 - 80
    save(name, ref[y0:y0 + 128, x0:x0 + 160], dist[y0:y0 + 128, x0:x0 + 160])

# Procedural 420 x 400: smooth gradients, saturated blue / yellow / magenta blocks with sharp
# edges; distorted by a colour shift, a 3 x 3 blur and coarse quantisation of the top half.
y, x = np.mgrid[0:400, 0:420].astype(float)
img = np.stack([128 + 100 * np.sin(x / 23 + y / 57), 128 + 90 * np.cos(y / 31), 96 + 64 * np.sin((x - y) / 45)], -1)
for (y0, x0, colour) in ((40, 40, (0, 0, 255)), (40, 200, (255, 255, 0)), (220, 120, (255, 0, 255)), (250, 300, (0, 255, 0))):
    img[y0:y0 + 90, x0:x0 + 80] = colour
ref = np.clip(np.rint(img), 0, 255).astype(np.uint8)
d = ref.astype(float) * [0.92, 1.0, 1.06] + [6, -4, 0]
pad = np.pad(d, ((1, 1), (1, 1), (0, 0)), mode="edge")
d = sum(pad[i:i + 400, j:j + 420] for i in range(3) for j in range(3)) / 9
d[:200] = np.floor(d[:200] / 24) * 24
save("synthetic", ref, np.clip(np.rint(d), 0, 255).astype(np.uint8))

cases += [
    ("synthetic_hue_preserving", "synthetic", "Intent=hue-preserving"),
    ("synthetic_chromatic_omit67", "synthetic", "Intent=chromatic;Omit_Maps67=true"),
    ("synthetic_no_downsampling", "synthetic", "Downsampling=false"),
    ("render_severe_no_iam", "render_severe", "IAM=NONE"),
]
with open(listing, "w") as f:
    f.write("pair,reference_png,distorted_png,options\n")
    for case, images, options in cases:
        f.write(f"{case},{gold}/icid_{images}_ref.png,{gold}/icid_{images}_dist.png,{options}\n")
EOF

octave --no-gui --quiet "$repo/bench/panel/icid_octave.m" "$ICID_REF" "$tmp/list.csv" "$tmp/values.csv" \
  "$repo/bench/panel/octave_matlab_compat" 2>&1 | grep -v 'X11 DISPLAY\|disabling GUI\|execution_exception' || true

python3 - "$tmp/list.csv" "$tmp/values.csv" "$gold/icid.json" "$(octave --version | head -1)" <<'EOF'
import csv, json, sys
listing, values, out, octave = sys.argv[1:]
vals = {r["pair"]: float(r["value"]) for r in csv.DictReader(open(values))}
cases = []
for r in csv.DictReader(open(listing)):
    opts = dict(kv.split("=") for kv in r["options"].split(";") if kv)
    cases.append({
        "name": r["pair"],
        "reference": r["reference_png"].rsplit("/", 1)[1],
        "distorted": r["distorted_png"].rsplit("/", 1)[1],
        "options": opts,
        "icid": vals[r["pair"]],
    })
json.dump({
    "reference": "iCID.m of iCID_Metric 1.00 (2014/02/27), GitHub Netflix/vmaf matlab/cid_icid/iCID/iCID_Metric",
    "runner": f"{octave}, image package, bench/panel/octave_matlab_compat (MATLAB's real ifft2)",
    "command": "ICID_REF=.../iCID_Metric bash bench/panel/icid_golden.sh /work/panel-pairs/pairs.csv",
    "cases": cases,
}, open(out, "w"), indent=2)
print(open(out).read())
EOF
du -ch "$gold"/icid* | tail -1
