#!/usr/bin/env bash
# Smoke check of a run-time-configurable vectorCodedSource fvOption with the OpenFOAM v1912
# set-up made by scripts/setup-openfoam.sh.
#
# Builds tiny 1-D channel cases (1 x 5 x 1 cells, cyclic in x, empty in z, noSlip bottom, slip top)
# under $RUNS (owned by the unprivileged account), runs simpleFoam (laminar) with a coded
# momentum source whose codeAddSup reads "myCoeff" from the option's coeffs dictionary at run time,
# and checks:
#   A  fresh case: compiles the library (timed)
#   B  fresh case with A's .so copied into dynamicCode/platforms/$WM_OPTIONS/lib: no compilation
#   C  as B but a different myCoeff: same library name (sha1), the new value is used
#   D  layout with a <type>Coeffs sub-dictionary, A's .so copied: same sha1, loads
#   E  endTime 0: does constructing the fvOptions compile the code?
# Usage: scripts/smoke-coded-source.sh  (as root: runs the solver through runuser -u $FRICOLL_USER)
set -euo pipefail

PREFIX=${FRICOLL_PREFIX:-/opt/fricoll}
RUN_USER=${FRICOLL_USER:-fricoll}
ENV_JSON=$PREFIX/openfoam-env.json
KEEP=${SMOKE_KEEP:-0}           # 1: keep the case directories

die() { echo "smoke: ERROR: $*" >&2; exit 1; }
now() { date +%s.%N; }
dt() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }

[ -f "$ENV_JSON" ] || die "$ENV_JSON missing: run scripts/setup-openfoam.sh first"

# ---- environment from the JSON (jq or python3)
ENVARGS=()
if command -v jq >/dev/null; then
    while IFS= read -r -d '' kv; do ENVARGS+=("$kv"); done \
        < <(jq -j 'to_entries[] | "\(.key)=\(.value)\u0000"' "$ENV_JSON")
elif command -v python3 >/dev/null; then
    while IFS= read -r -d '' kv; do ENVARGS+=("$kv"); done \
        < <(python3 -c 'import json,sys
for k, v in json.load(open(sys.argv[1])).items(): sys.stdout.write(k + "=" + v + "\0")' "$ENV_JSON")
else
    die "need jq or python3 to read $ENV_JSON"
fi
WM_OPTIONS=$(printf '%s\n' "${ENVARGS[@]}" | sed -n 's/^WM_OPTIONS=//p')
[ -n "$WM_OPTIONS" ] || die "WM_OPTIONS missing in $ENV_JSON"

if [ "$(id -u)" -eq 0 ]; then
    getent passwd "$RUN_USER" >/dev/null || die "account $RUN_USER missing: run setup-openfoam.sh"
    AS_USER=(runuser -u "$RUN_USER" --)
    RUN_HOME=$(getent passwd "$RUN_USER" | cut -d: -f6)
else
    AS_USER=()
    RUN_USER=$(id -un)
    RUN_HOME=$(getent passwd "$RUN_USER" | cut -d: -f6)
fi
RUNS=${SMOKE_RUNS:-$RUN_HOME/runs}
[ -d "$RUNS" ] || die "$RUNS missing"

foam() {  # foam <case> <app> [args...]: run an OpenFOAM app as the account, clean environment
    local case=$1; shift
    # PWD must match the working directory, else OpenFOAM warns "PWD is invalid"
    (cd "$case" && "${AS_USER[@]}" env -i "${ENVARGS[@]}" PWD="$case" "$@" -case "$case")
}

ROOT=$("${AS_USER[@]}" mktemp -d "$RUNS/smoke.XXXXXX")
chmod 0755 "$ROOT"
cleanup() { [ "$KEEP" = 1 ] || rm -rf "$ROOT"; }
trap cleanup EXIT

# ---- case writer: make_case <dir> <myCoeff> <endTime> <layout: flat|coeffs>
# v1912 (CodedSource.C, CodedSourceIO.C): the code context is the option's coeffs_ dictionary
# (= <type>Coeffs sub-dictionary if present, else the option dictionary itself); codeCorrect,
# codeAddSup and codeConstrain (old name codeSetValue) are mandatory, codeInclude, codeOptions,
# codeLibs, code, localCode optional; "name" is read from the option dictionary itself.
header() {
    cat <<EOF
FoamFile
{
    version     2.0;
    format      ascii;
    class       $1;
    object      $2;
}
EOF
}

CODE_ENTRIES='
        codeInclude
        #{
            #include "fvCFD.H"
        #};

        codeCorrect
        #{
        #};

        codeAddSup
        #{
            // read at run time from the option'"'"'s coefficient dictionary: not part of the sha1
            const scalar g = coeffs_.get<scalar>("myCoeff");
            const fvMesh& m = mesh();                        // or the member mesh_
            const vectorField& C = m.C().primitiveField();   // cell centres
            const scalarField& V = m.V();
            vectorField& Su = eqn.source();
            forAll(C, celli)
            {
                Su[celli] -= vector(g, 0, 0)*V[celli];       // body force +g in x
            }
            if (m.time().timeIndex() == 1)
            {
                Info<< "codedSource: myCoeff = " << g << ", first cell centre " << C[0]
                    << ", nCells " << C.size() << endl;
            }
        #};

        codeConstrain
        #{
        #};'

make_case() {
    local d=$1 coeff=$2 endTime=$3 layout=$4
    mkdir -p "$d/0" "$d/constant" "$d/system"
    { header dictionary blockMeshDict; cat <<'EOF'
convertToMeters 1;
vertices ( (0 0 0) (0.2 0 0) (0.2 1 0) (0 1 0) (0 0 0.2) (0.2 0 0.2) (0.2 1 0.2) (0 1 0.2) );
blocks ( hex (0 1 2 3 4 5 6 7) (1 5 1) simpleGrading (1 1 1) );
edges ();
boundary
(
    left   { type cyclic; neighbourPatch right; faces ((0 4 7 3)); }
    right  { type cyclic; neighbourPatch left;  faces ((1 2 6 5)); }
    bottom { type wall;  faces ((0 1 5 4)); }
    top    { type patch; faces ((3 7 6 2)); }
    frontAndBack { type empty; faces ((0 3 2 1) (4 5 6 7)); }
);
mergePatchPairs ();
EOF
    } >"$d/system/blockMeshDict"
    { header dictionary controlDict; cat <<EOF
application     simpleFoam;
startFrom       startTime;
startTime       0;
stopAt          endTime;
endTime         $endTime;
deltaT          1;
writeControl    timeStep;
writeInterval   $( [ "$endTime" = 0 ] && echo 1 || echo "$endTime" );
writeFormat     ascii;
writePrecision  10;
runTimeModifiable false;
EOF
    } >"$d/system/controlDict"
    { header dictionary fvSchemes; cat <<'EOF'
ddtSchemes      { default steadyState; }
gradSchemes     { default Gauss linear; }
divSchemes      { default none; div(phi,U) bounded Gauss linearUpwind grad(U);
                  div((nuEff*dev2(T(grad(U))))) Gauss linear; }
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes { default linear; }
snGradSchemes   { default corrected; }
EOF
    } >"$d/system/fvSchemes"
    { header dictionary fvSolution; cat <<'EOF'
solvers
{
    p { solver PCG; preconditioner DIC; tolerance 1e-10; relTol 0; }
    U { solver smoothSolver; smoother symGaussSeidel; tolerance 1e-12; relTol 0; }
}
SIMPLE { nNonOrthogonalCorrectors 0; pRefCell 0; pRefValue 0; consistent yes; }
relaxationFactors { equations { U 0.9; } fields { p 1; } }
EOF
    } >"$d/system/fvSolution"
    { header dictionary transportProperties; echo 'transportModel Newtonian;'; echo 'nu 1;'; } \
        >"$d/constant/transportProperties"
    { header dictionary turbulenceProperties; echo 'simulationType laminar;'; } \
        >"$d/constant/turbulenceProperties"
    { header volVectorField U; cat <<'EOF'
dimensions      [0 1 -1 0 0 0 0];
internalField   uniform (0 0 0);
boundaryField
{
    left   { type cyclic; }
    right  { type cyclic; }
    bottom { type noSlip; }
    top    { type slip; }
    frontAndBack { type empty; }
}
EOF
    } >"$d/0/U"
    { header volScalarField p; cat <<'EOF'
dimensions      [0 2 -2 0 0 0 0];
internalField   uniform 0;
boundaryField
{
    left   { type cyclic; }
    right  { type cyclic; }
    bottom { type zeroGradient; }
    top    { type zeroGradient; }
    frontAndBack { type empty; }
}
EOF
    } >"$d/0/p"
    { header dictionary fvOptions
      if [ "$layout" = flat ]; then cat <<EOF
momentumSource
{
    type            vectorCodedSource;
    active          yes;
    name            smokeSource;      // library lib<name>_<sha1>.so; must be at this level
    selectionMode   all;
    fields          (U);
    myCoeff         $coeff;
$CODE_ENTRIES
}
EOF
      else cat <<EOF
momentumSource
{
    type            vectorCodedSource;
    active          yes;
    name            smokeSource;      // read from this level, not from the Coeffs sub-dictionary
    vectorCodedSourceCoeffs
    {
        selectionMode   all;
        fields          (U);
        myCoeff         $coeff;
$CODE_ENTRIES
    }
}
EOF
      fi
    } >"$d/system/fvOptions"
    chown -R "$RUN_USER:" "$d" 2>/dev/null || true
    chmod -R go+rX "$d"
}

libdir() { echo "$1/dynamicCode/platforms/$WM_OPTIONS/lib"; }
top_ux() {  # x-velocity of the last (top) cell at the last time
    local t; t=$(ls -1 "$1" | grep -E '^[0-9.e+-]+$' | sort -g | tail -n1)
    grep '^internalField' "$1/$t/U" | grep -o '([^()]*)' | sed -n '5{s/[()]//g;p}' | awk '{print $1}'
}
run_case() {  # run_case <dir> <label>: blockMesh + simpleFoam, prints timing
    local d=$1 label=$2 t0 t1
    foam "$d" blockMesh >"$d/log.blockMesh" 2>&1 || { tail "$d/log.blockMesh"; die "blockMesh $label"; }
    t0=$(now)
    foam "$d" simpleFoam >"$d/log.simpleFoam" 2>&1 || { tail -n 30 "$d/log.simpleFoam"; die "simpleFoam $label"; }
    t1=$(now)
    local compiled=no
    grep -q "Creating new library\|Invoking wmake" "$d/log.simpleFoam" && compiled=yes
    printf '%-28s simpleFoam %6ss  compiled=%s  lib=%s\n' "$label" "$(dt "$t0" "$t1")" "$compiled" \
        "$(ls "$(libdir "$d")" 2>/dev/null | tr '\n' ' ')"
    { grep -h "codedSource: myCoeff" "$d/log.simpleFoam" || true; } | head -n1 | sed 's/^/    /'
}
copy_lib() { "${AS_USER[@]}" mkdir -p "$(libdir "$2")"; "${AS_USER[@]}" cp "$(libdir "$1")"/*.so "$(libdir "$2")/"; }

echo "simpleFoam -dry-run: $("${AS_USER[@]}" env -i "${ENVARGS[@]}" simpleFoam -help-full 2>&1 | grep -q -- '-dry-run' && echo accepted || echo 'not an option in v1912')"

# H = 1, nu = 1, body force g: u(y) = g (y - y^2/2), u(top cell centre y=0.9) = 0.495 g
make_case "$ROOT/A" 1 200 flat
run_case  "$ROOT/A" "A flat, compile"
echo "    top-cell Ux = $(top_ux "$ROOT/A")  (5-cell FV solution 0.5; exact u(0.9) = 0.495)"

make_case "$ROOT/B" 1 200 flat
copy_lib  "$ROOT/A" "$ROOT/B"
run_case  "$ROOT/B" "B flat, copied .so"

make_case "$ROOT/C" 2 200 flat
copy_lib  "$ROOT/A" "$ROOT/C"
run_case  "$ROOT/C" "C myCoeff=2, copied .so"
echo "    top-cell Ux = $(top_ux "$ROOT/C")  (expected 1.0 = 2 x A)"

make_case "$ROOT/D" 1 200 coeffs
copy_lib  "$ROOT/A" "$ROOT/D"
run_case  "$ROOT/D" "D Coeffs subdict, copied .so"

make_case "$ROOT/E" 1 0 flat
run_case  "$ROOT/E" "E endTime 0, no .so"
if [ -d "$ROOT/E/dynamicCode" ]; then echo "    endTime 0 created dynamicCode/"
else echo "    endTime 0: fvOptions constructed, no dynamicCode/ (library is built at the first addSup)"; fi

# F: -dry-run (one time step on a simplified mesh) as a compile-only step
make_case "$ROOT/F" 1 200 flat
foam "$ROOT/F" blockMesh >"$ROOT/F/log.blockMesh" 2>&1 || die "blockMesh F"
t0=$(now)
foam "$ROOT/F" simpleFoam -dry-run >"$ROOT/F/log.dryRun" 2>&1 || { tail -n 30 "$ROOT/F/log.dryRun"; die "simpleFoam -dry-run"; }
t1=$(now)
printf '%-28s simpleFoam %6ss  lib=%s  times written: %s\n' "F -dry-run, no .so" "$(dt "$t0" "$t1")" \
    "$(ls "$(libdir "$ROOT/F")" 2>/dev/null | tr '\n' ' ')" \
    "$(ls -1 "$ROOT/F" | grep -E '^[0-9.e+-]+$' | grep -vx 0 | tr '\n' ' ')"

[ "$KEEP" = 1 ] && echo "cases kept in $ROOT"
echo "smoke: OK"
