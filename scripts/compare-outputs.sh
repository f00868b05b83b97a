#!/usr/bin/env bash
# Runs two tmqa executables on the same inputs and compares every output byte for byte:
# renders (every mode, several views, their JSON sidecars), single stimuli, a dataset sub-grid
# with its manifest, scores of meshes, of images and of the manifest, characterisation, and
# every subcommand's --help. Timings are taken out of the JSON and CSV results before the
# comparison (they are measurements, not results), and the render sidecar's `mask_threshold`
# is read under its new name `coverage_alpha_threshold` (renamed by issue 15: it is not the
# patch rule's mask threshold); nothing else is changed. Both runs write to the same paths,
# since paths are part of the outputs.
#
#   bash scripts/compare-outputs.sh BASE_BIN NEW_BIN [WORK_DIR]
#
# Needs ../shared/models (the real models). Exit status 0 when every output is identical.
set -euo pipefail

work=${3:-$(mktemp -d)}
# Both are called `tmqa` (the name is in the help text).
mkdir -p "$work/base-bin" "$work/new-bin"
ln -sf "$(realpath "$1")" "$work/base-bin/tmqa"
ln -sf "$(realpath "$2")" "$work/new-bin/tmqa"
base_bin=$work/base-bin/tmqa
new_bin=$work/new-bin/tmqa
models=${TMQA_SHARED:-$(dirname "$0")/../../shared}/models
models=$(realpath "$models")
export NODEVICE_SELECT=1

# Keys and columns holding wall-clock measurements.
strip_timings() {
    python3 - "$@" <<'EOF'
import csv, json, sys
for path in sys.argv[1:]:
    if path.endswith(".json"):
        renamed = {"mask_threshold": "coverage_alpha_threshold"}
        def clean(v):
            if isinstance(v, dict):
                return {renamed.get(k, k): clean(x) for k, x in v.items()
                        if k not in ("timings", "seconds", "elapsed_s", "render_s")}
            if isinstance(v, list):
                return [clean(x) for x in v]
            return v
        with open(path) as f:
            text = f.read()
        docs = [clean(json.loads(line)) for line in text.splitlines() if line.strip()] \
            if not text.lstrip().startswith(("{\n", "[\n")) else [clean(json.loads(text))]
        with open(path, "w") as f:
            for d in docs:
                f.write(json.dumps(d, sort_keys=True) + "\n")
    elif path.endswith(".csv"):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows:
            continue
        drop = {i for i, name in enumerate(rows[0]) if name.endswith(("_ms", "_s", "seconds"))}
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            for r in rows:
                w.writerow([c for i, c in enumerate(r) if i not in drop])
EOF
}

run_all() {
    local bin=$1 out=$2
    rm -rf "$out"
    mkdir -p "$out/help" "$out/render" "$out/distort" "$out/score" "$out/char"
    local cow=$models/spot_cow/cow.obj
    local helmet=$models/khronos_damagedhelmet/model.obj
    local helmet_gltf=$models/khronos_damagedhelmet/gltf/DamagedHelmet.gltf
    local avocado=$models/khronos_avocado/model.obj

    for cmd in "" render distort dataset score merge characterize demo select playlists videos mos study rd; do
        # An older build may lack a subcommand: its help file then says so (and differs).
        "$bin" $cmd --help >"$out/help/${cmd:-main}.txt" 2>&1 || echo "(exit $?)" >>"$out/help/${cmd:-main}.txt"
    done

    for mode in full shading albedo mask; do
        "$bin" render "$cow" --mode "$mode" -o "$out/render/cow_$mode.png"
    done
    "$bin" render "$helmet" --views 3 -o "$out/render/helmet.png"
    "$bin" render "$helmet_gltf" --yaw 30 --pitch 20 -o "$out/render/helmet_gltf.png"
    "$bin" render builtin:pebble --width 320 --height 240 -o "$out/render/pebble.png"

    "$bin" distort "$cow" --lod 5 --qp 9 --qt 8 --ts 512 --tq 50 -o "$out/distort/a" --json >"$out/distort/a.json"
    "$bin" distort "$avocado" --lod 9 --qp 7 -o "$out/distort/b" --json >"$out/distort/b.json"
    "$bin" distort "$helmet_gltf" --qt 6 --ts 712 --tq 10 -o "$out/distort/c" --json >"$out/distort/c.json"
    "$bin" render "$out/distort/a/"*.obj --reference "$cow" -o "$out/render/cow_distorted.png"

    "$bin" dataset "cow=$cow" "avocado=$avocado" -o "$out/dataset" \
        --lod 1,10 --qp 7,11 --qt 10 --ts 512 --tq 90,10 >/dev/null 2>&1
    "$bin" score --manifest "$out/dataset/manifest.csv" --metrics >/dev/null 2>&1

    "$bin" score "$cow" "$out/distort/a/"*.obj --metrics --json >"$out/score/mesh.json"
    "$bin" score "$cow" "$out/distort/a/"*.obj --views 2 --model lpips-alex --json \
        --heatmap "$out/score/heat.png" >"$out/score/views.json"
    "$bin" score --images "$out/render/cow_full.png" "$out/render/cow_distorted.png" \
        --mask "$out/render/cow_mask.png" --json >"$out/score/images.json"
    "$bin" characterize "$cow" "$avocado" --json >"$out/char/char.json"
    "$bin" characterize "$cow" "$avocado" >"$out/char/char.csv"

    find "$out" \( -name '*.json' -o -name '*.csv' \) -print0 | xargs -0 bash -c 'strip_timings "$@"' _
}
export -f strip_timings

# Both write into the same folder (paths are part of the outputs), moved aside afterwards.
rm -rf "$work/base" "$work/new"
run_all "$base_bin" "$work/run" && mv "$work/run" "$work/base"
run_all "$new_bin" "$work/run" && mv "$work/run" "$work/new"

(cd "$work/base" && find . -type f | sort) >"$work/base.files"
(cd "$work/new" && find . -type f | sort) >"$work/new.files"
status=0
if ! diff "$work/base.files" "$work/new.files"; then
    echo "the two runs wrote different files"
    status=1
fi
same=0
while read -r f; do
    if cmp -s "$work/base/$f" "$work/new/$f"; then
        same=$((same + 1))
    else
        echo "differs: $f"
        status=1
    fi
done <"$work/base.files"
echo "$same of $(wc -l <"$work/base.files") files byte-identical (work dir $work)"
exit $status
