#!/usr/bin/env bash
# The morph .glb imports into Blender as shape keys (Basis = the source, the target key = the
# target, with its animation). Run by ctest when Blender is installed (Debian `blender` and
# `python3-numpy`; not installed by scripts/setup).
# Usage: tests/blender_test.sh MESHMORPH DATA_DIR REPO_DIR
set -euo pipefail
meshmorph=$1 data=$2 repo=$3
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$meshmorph" morph "$data/sphere.off" "$data/cow.off" --features "$repo/examples/sphere-cow.features.json" -o "$dir/sphere-cow.glb" --quiet >/dev/null
bbox() { "$meshmorph" info "$1" --json | python3 -c 'import json,sys; b=json.load(sys.stdin)["bounding_box"]; print(",".join(str(x) for x in b["min"] + b["max"]))'; }
blender -b --factory-startup --python-exit-code 1 --python "$repo/tools/blender/import_check.py" -- \
  "$dir/sphere-cow.glb" "$(bbox "$data/sphere.off")" "$(bbox "$data/cow.off")" cow > "$dir/blender.log" 2>&1 || { cat "$dir/blender.log"; exit 1; }
grep '^blender-check:' "$dir/blender.log"
