#!/usr/bin/env bash
# tmqa's iCID (crates/tmqa-metric/src/icid.rs) against the authors' iCID.m (iCID_Metric
# 1.00, 2014/02/27) run under GNU Octave on N real render pairs (bench/panel/make_pairs.sh),
# spread evenly over pairs.csv. Prints pairs, max and median relative difference and the time
# per pair of each, for Octave as MATLAB computes it (bench/panel/octave_matlab_compat) and,
# with RAW=1, also for Octave's own complex semantics. Dev-only: needs octave with its image
# package (apt: octave octave-image) and the reference code outside the repo:
#
#   ICID_REF=/path/to/iCID_Metric bash bench/panel/icid_compare.sh [PAIRS.csv] [N]
#
# ICID_REF is matlab/cid_icid/iCID/iCID_Metric of a snapshot of GitHub's Netflix/vmaf.
# Defaults: /work/panel-pairs/pairs.csv, N = 50. Per-pair values go to $OUT (default
# /tmp/icid_compare).
set -euo pipefail
: "${ICID_REF:?set ICID_REF to the iCID_Metric folder (Netflix/vmaf matlab/cid_icid/iCID/iCID_Metric)}"
repo="$(cd "$(dirname "$0")/../.." && pwd)"
pairs="${1:-/work/panel-pairs/pairs.csv}"
n="${2:-50}"
out="${OUT:-/tmp/icid_compare}"
mkdir -p "$out"

# N rows spread evenly over the file (every model, every distortion level).
python3 - "$pairs" "$n" "$out/list.csv" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
n = min(int(sys.argv[2]), len(rows))
pick = [rows[i * len(rows) // n] for i in range(n)]
with open(sys.argv[3], "w") as f:
    f.write("pair,reference_png,distorted_png\n")
    for r in pick:
        f.write(f"{r['pair']},{r['reference_png']},{r['distorted_png']}\n")
EOF

cargo build --release -q -p tmqa-metric --example panel_pairs --manifest-path "$repo/Cargo.toml"
RAYON_NUM_THREADS=1 /usr/bin/time -f "%U %S" -o "$out/ours.cpu" \
  "${CARGO_TARGET_DIR:-$repo/target}/release/examples/panel_pairs" icid "$out/list.csv" > "$out/ours.csv"

octave_run() {
  /usr/bin/time -f "%U %S" -o "${1%.csv}.cpu" octave --no-gui --quiet "$repo/bench/panel/icid_octave.m" "$ICID_REF" "$out/list.csv" "$@" 2>&1 \
    | grep -v 'X11 DISPLAY\|disabling GUI\|execution_exception' || true
}
octave_run "$out/octave.csv" "$repo/bench/panel/octave_matlab_compat"
[ "${RAW:-0}" = 1 ] && octave_run "$out/octave_raw.csv"

python3 - "$out" <<'EOF'
import csv, os, statistics, sys
out = sys.argv[1]
def cpu(name):
    user, sys_ = open(os.path.join(out, name)).read().split()[-2:]
    return float(user) + float(sys_)
def load(name):
    return {r["pair"]: (float(r["value"]), float(r["seconds"])) for r in csv.DictReader(open(os.path.join(out, name)))}
ours = load("ours.csv")
t_ours = statistics.mean(s for _, s in ours.values())
c_ours = cpu("ours.cpu") / len(ours)
print(f"{'reference':<34} {'pairs':>5} {'max rel diff':>12} {'median rel':>10}"
      f" {'wall s/pair ours':>16} {'ref':>6} {'CPU s/pair ours':>15} {'ref':>6}")
for name, label in [("octave.csv", "iCID.m, Octave, MATLAB semantics"), ("octave_raw.csv", "iCID.m, Octave as is")]:
    if not os.path.exists(os.path.join(out, name)):
        continue
    ref = load(name)
    rel = [abs(ours[p][0] - v) / abs(v) for p, (v, _) in ref.items()]
    t_ref = statistics.mean(s for _, s in ref.values())
    c_ref = cpu(name.replace(".csv", ".cpu")) / len(ref)
    print(f"{label:<34} {len(rel):>5} {max(rel):>12.2e} {statistics.median(rel):>10.2e}"
          f" {t_ours:>16.3f} {t_ref:>6.2f} {c_ours:>15.3f} {c_ref:>6.2f}")
vals = [v for v, _ in ours.values()]
print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
print(f"iCID over the pairs: min {min(vals):.4g}, median {statistics.median(vals):.4g}, max {max(vals):.4g}")
EOF
