#!/usr/bin/env bash
# CMDM (tmqa-cmdm) against MEPP2's CMDM on the panel's mesh pairs (bench/panel/make_pairs.sh):
# for each pair the reference and distorted OBJ are written as coloured OFF (the texture
# sampled at the vertices by tmqa_cmdm::vertex_colours, so both sides read the same input),
# scored by ours and by MEPP2, and the global scores and per-vertex maps compared.
#
#   CMDM_REF_BIN=/path/to/mepp2_cmdm_dump TMQA_LAB2000HL=/path/to/MEPP2/FEVV/Filters/CGAL/Surface_mesh/CMDM/resources \
#     bash bench/panel/cmdm_compare.sh [PAIRS_CSV] [WORK_DIR]
#
# CMDM_REF_BIN is MEPP2's example_CMDM (commit d977d05, built outside this repository with
# its CGAL/Boost/Eigen dependencies from Debian) extended to print both directions at full
# precision and write both per-vertex maps: `BIN ORIGINAL.off DEGRADED.off PREFIX` prints
# lines `cmdm X`, `d2r X`, `r2d X`, `seconds_cmdm S` and writes PREFIX.distorted_map.txt and
# PREFIX.reference_map.txt (one value per vertex, MEPP2's vertex order). This repository
# ships neither MEPP2 nor a recipe to build it.
#
# CMDM_MANIFOLD=1 first drops, from both meshes of a pair, the triangles MEPP2 would copy
# vertices for (tmqa_cmdm::manifold_triangles), so both sides read the same clean meshes.
#
# Writes WORK_DIR/cmdm_pairs.tsv (one row per pair) and prints the summary table that
# bench/panel/cmdm_results.md records.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
pairs="${1:-/work/panel-pairs/pairs.csv}"
work="$(mkdir -p "${2:-/tmp/cmdm-bench}" && cd "${2:-/tmp/cmdm-bench}" && pwd)"
ref="${CMDM_REF_BIN:?set CMDM_REF_BIN to MEPP2's CMDM driver (see the header)}"
: "${TMQA_LAB2000HL:?set TMQA_LAB2000HL to MEPP2's CMDM/resources folder}"
export TMQA_LAB2000HL
cargo build --release -p tmqa-cmdm --example cmdm_pair --manifest-path "$repo/Cargo.toml" >&2
ours="$repo/target/release/examples/cmdm_pair"
tsv="$work/cmdm_pairs.tsv"
printf 'pair\tstimulus\tfaces_ref\tfaces_dist\tcopied\tours\tmepp2\trel_global\tmap_max_rel\tmap_median_rel\tours_s\tmepp2_s\n' > "$tsv"
tail -n +2 "$pairs" | while IFS=, read -r pair model stimulus _rp _dp robj dobj; do
  prefix="$work/$pair"
  json="$("$ours" "$robj" "$dobj" "$prefix" ${CMDM_MANIFOLD:+--manifold})"
  rc=0
  "$ref" "$prefix.reference.off" "$prefix.distorted.off" "$prefix.mepp2" > "$prefix.mepp2.log" 2>&1 || rc=$?
  if [ "$rc" -ne 0 ]; then
    # MEPP2 dies on some meshes (see cmdm_results.md): the row says so and the summary
    # counts it apart.
    printf '%s\t%s\t\t\t\t%s\tMEPP2 failed (exit %s)\t\t\t\t\t\n' "$pair" "$stimulus" \
      "$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["cmdm"])' "$json")" "$rc" >> "$tsv"
    tail -n 1 "$tsv" >&2
    continue
  fi
  python3 - "$prefix" "$pair" "$stimulus" "$json" >> "$tsv" <<'PY'
import json, statistics, sys
prefix, pair, stimulus, ours = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
mepp2 = dict(l.split()[:2] for l in open(prefix + ".mepp2.log") if l.split()[:1] in (["cmdm"], ["seconds_cmdm"]))
rel = lambda a, b: abs(a - b) / abs(b) if b != 0 else abs(a - b)
worst, per_vertex = 0.0, []
for side in ("distorted", "reference"):
    a = [float(x) for x in open(f"{prefix}.ours.{side}_map.txt")]
    b = [float(x) for x in open(f"{prefix}.mepp2.{side}_map.txt")][: len(a)]  # MEPP2's copies come last
    scale = max(abs(x) for x in b) or 1.0
    worst = max(worst, max(abs(x - y) for x, y in zip(a, b)) / scale)
    per_vertex += [rel(x, y) for x, y in zip(a, b) if y != 0]
m = float(mepp2["cmdm"])
print(f"{pair}\t{stimulus}\t{ours['faces'][0]}\t{ours['faces'][1]}\t{sum(ours['copied'])}\t{ours['cmdm']:.9g}\t{m:.9g}\t"
      f"{rel(ours['cmdm'], m):.3e}\t{worst:.3e}\t{statistics.median(per_vertex):.3e}\t{ours['seconds_cmdm']:.3f}\t{float(mepp2['seconds_cmdm']):.3f}")
PY
  tail -n 1 "$tsv" >&2
done
python3 - "$tsv" <<'PY'
import csv, statistics, sys
all_rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
rows = [r for r in all_rows if r["rel_global"]]
failed = [r["pair"] for r in all_rows if not r["rel_global"]]
g = [float(r["rel_global"]) for r in rows]
mx = [float(r["map_max_rel"]) for r in rows]
md = [float(r["map_median_rel"]) for r in rows]
o = [float(r["ours_s"]) for r in rows]
m = [float(r["mepp2_s"]) for r in rows]
print("| metric | reference | pairs | global: max rel. diff | global: median | map: max abs. diff / map max | map: median per-vertex rel. diff | time/pair ours (median, max) | time/pair MEPP2 (median, max) |")
print("|---|---|---|---|---|---|---|---|---|")
print(f"| CMDM | MEPP2 d977d05 example_CMDM | {len(rows)} | {max(g):.2e} | {statistics.median(g):.2e} | {max(mx):.2e} | {statistics.median(md):.2e} "
      f"| {statistics.median(o):.3f} s, {max(o):.3f} s | {statistics.median(m):.3f} s, {max(m):.3f} s |")
print(f"\nMEPP2 failed on {len(failed)} of {len(all_rows)} pairs: {', '.join(failed) or 'none'}")
PY
