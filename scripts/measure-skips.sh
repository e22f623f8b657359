#!/usr/bin/env bash
# Measure what fricoll's pipeline saves by what it skips (docs/model.md, "What is skipped").
# Runs the default scene once with `fricoll run`, then variants of its case by hand with the
# same OpenFOAM environment: fields written every iteration, a 2-D column (20 cells down the
# slope instead of 1), foamToVTK. As root the solver runs as the account fricoll, as fricoll does.
# Usage: scripts/measure-skips.sh [WORKDIR]   (pin with: taskset -c 1 scripts/measure-skips.sh)
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=${1:-$ROOT/fricoll-out/skips}
rm -rf "$OUT"; mkdir -p "$OUT"
"$ROOT/.venv/bin/fricoll" run --out "$OUT/base" --quiet --no-plot --json > "$OUT/base.json"
if [ "$(id -u)" -eq 0 ]; then WORK=/var/lib/fricoll/runs; AS=(runuser -u fricoll --); else WORK=$OUT; AS=(); fi
ENVV=$(python3 -c "import json; print(' '.join(f'{k}={v}' for k, v in json.load(open('/opt/fricoll/openfoam-env.json')).items()))")
mk() {
    local c=$WORK/skips-$1
    rm -rf "$c"; cp -r "$OUT/base/case" "$c"
    rm -rf "$c"/[1-9]* "$c/constant/polyMesh" "$c"/log.*
    [ "$(id -u)" -eq 0 ] && chown -R fricoll: "$c"
    echo "$c"
}
run() {  # run CASE APP: prints wall seconds
    local c=$1 app=$2 t0 t1
    t0=$(date +%s.%N)
    (cd "$c" && "${AS[@]}" env -i $ENVV PWD="$c" FOAM_SIGFPE=true "$app" -case "$c" > "$c/log.$app" 2>&1)
    t1=$(date +%s.%N)
    awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }'
}
c=$(mk final); run "$c" blockMesh > /dev/null
echo "simpleFoam, last field write only:   $(run "$c" simpleFoam) s ($(grep -c '^Time =' "$c/log.simpleFoam") iterations)"
echo "foamToVTK of the final fields:       $(run "$c" foamToVTK) s"
c=$(mk every); sed -i 's/^writeInterval .*/writeInterval 1;/' "$c/system/controlDict"; run "$c" blockMesh > /dev/null
echo "simpleFoam, fields written each step: $(run "$c" simpleFoam) s ($(ls -d "$c"/[0-9]* | wc -l) time folders)"
c=$(mk wide); sed -i 's/hex (0 1 2 3 4 5 6 7) (1 /hex (0 1 2 3 4 5 6 7) (20 /' "$c/system/blockMeshDict"; run "$c" blockMesh > /dev/null
echo "simpleFoam, 2-D column 20 x cells:   $(run "$c" simpleFoam) s ($(grep -c '^Time =' "$c/log.simpleFoam") iterations)"
python3 - "$OUT/base.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
print("fricoll run breakdown [s]:", {k: round(v, 4) for k, v in d["timings_s"].items()})
PY
rm -rf "$WORK"/skips-*
