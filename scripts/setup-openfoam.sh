#!/usr/bin/env bash
# Set up OpenFOAM v1912 (Debian bookworm package) so that coded fvOptions can compile:
#   1. Debian packages (solver binaries, compiler, off-screen GL for pyvista)
#   2. headers + wmake from Debian's source package, unpacked to $FRICOLL_PREFIX/OpenFOAM-v1912
#   3. the unprivileged account that runs coded objects (OpenFOAM refuses them as root),
#      home /var/lib/$FRICOLL_USER/home (0700); root-owned /var/lib/$FRICOLL_USER/runs (0711)
#      and /var/lib/$FRICOLL_USER/cache (0755); an old layout (home = /var/lib/fricoll) is migrated
#   4. $FRICOLL_PREFIX/openfoam-env.json: the environment the solvers are run with
#      (what the tree's etc/bashrc sets, plus FOAM_LIBBIN=/usr/lib), checked with simpleFoam -help
#
# Idempotent: every step checks its result first; a second call does no network access.
# Environment overrides: FRICOLL_PREFIX (default /opt/fricoll), FRICOLL_USER (default fricoll).
set -euo pipefail

PREFIX=${FRICOLL_PREFIX:-/opt/fricoll}
RUN_USER=${FRICOLL_USER:-fricoll}
FOAM_VERSION=v1912
TREE=$PREFIX/OpenFOAM-$FOAM_VERSION
ENV_JSON=$PREFIX/openfoam-env.json
ENV_STAMP=$PREFIX/.openfoam-env.stamp
BASHRC_ARGS=(WM_MPLIB=SYSTEMOPENMPI WM_LABEL_SIZE=32 WM_COMPILER=Gcc WM_PRECISION_OPTION=DP)
BASE_PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
SRC_LIST=/etc/apt/sources.list.d/fricoll-debian-src.sources

# Debian packages: solvers, the compilers used by wmake (v1912's wmake/src Allmake builds lemon.c
# and wmkdepend.cc: gcc + g++, no flex), bzip2 for the orig tarball, pyvista's off-screen GL.
PACKAGES=(openfoam gcc g++ make bzip2 libegl1 libegl-mesa0 libgl1-mesa-dri)
# Source directories whose lnInclude trees the coded templates include.
LNINCLUDE_DIRS=(
    src/OpenFOAM src/finiteVolume src/meshTools src/fvOptions src/OSspecific/POSIX
    src/TurbulenceModels/turbulenceModels src/TurbulenceModels/incompressible
    src/transportModels src/transportModels/incompressible src/sampling
)
REMOVE_DIRS=(tutorials doc applications modules)

export DEBIAN_FRONTEND=noninteractive
export LC_ALL=C

t_start=$(date +%s.%N)
step_start=$t_start
IS_ROOT=0
[ "$(id -u)" -eq 0 ] && IS_ROOT=1
if [ "$IS_ROOT" -eq 1 ]; then
    # serialise concurrent calls (parallel CI jobs on one machine)
    mkdir -p /run/lock
    exec 9>/run/lock/fricoll-setup-openfoam.lock
    flock 9
fi

die() { echo "setup-openfoam: ERROR: $*" >&2; exit 1; }
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
report() {  # report <step> <status>
    printf '[setup-openfoam] %-34s %s (%ss)\n' "$1" "$2" "$(elapsed "$step_start")"
    step_start=$(date +%s.%N)
}
need_root() {
    [ "$IS_ROOT" -eq 1 ] || die "$1 is missing; run this script as root (e.g. sudo $0) to install it."
}

APT_UPDATED=0
apt_update_once() {
    [ "$APT_UPDATED" -eq 1 ] && return 0
    apt-get update -qq >/dev/null || die "apt-get update failed (are the Debian mirrors reachable?)"
    APT_UPDATED=1
}

missing_packages() {
    local p st
    for p in "${PACKAGES[@]}"; do
        st=$(dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null || true)
        [ "${st:0:2}" = "ii" ] || echo "$p"
    done
}

tree_ok()      { [ -f "$TREE/etc/bashrc" ] && [ -f "$TREE/.fricoll-unpacked" ]; }
wmake_ok()     { [ -f "$TREE/.fricoll-wmake-built" ]; }
lninclude_ok() { [ -f "$TREE/.fricoll-lninclude" ] &&
                 [ "$(cat "$TREE/.fricoll-lninclude")" = "${LNINCLUDE_DIRS[*]}" ]; }

# Write a deb-src entry copied from the existing Debian entry (URI, suites, keyring).
ensure_deb_src() {
    [ -f "$SRC_LIST" ] && return 0
    # an existing deb-src entry will do (a second one only makes apt warn about duplicates)
    if grep -qsE '^Types:.*deb-src' /etc/apt/sources.list.d/*.sources ||
       grep -qsE '^deb-src[[:space:]]' /etc/apt/sources.list /etc/apt/sources.list.d/*.list; then
        return 0
    fi
    local uri="" suites="" keyring="" comps="main" f=/etc/apt/sources.list.d/debian.sources
    if [ -f "$f" ]; then
        # first stanza (paragraph) of debian.sources: the main archive
        uri=$(awk -v RS= 'NR==1' "$f" | sed -n 's/^URIs:[[:space:]]*//p' | awk '{print $1}')
        suites=$(awk -v RS= 'NR==1' "$f" | sed -n 's/^Suites:[[:space:]]*//p')
        keyring=$(awk -v RS= 'NR==1' "$f" | sed -n 's/^Signed-By:[[:space:]]*//p')
        comps=$(awk -v RS= 'NR==1' "$f" | sed -n 's/^Components:[[:space:]]*//p')
    elif [ -f /etc/apt/sources.list ]; then
        read -r _ uri suites comps < <(grep -E '^deb[[:space:]]+(http|https)://' /etc/apt/sources.list \
                                        | grep -v security | head -n1 || true)
    fi
    uri=${uri:-http://deb.debian.org/debian}
    suites=${suites:-bookworm}
    comps=${comps:-main}
    keyring=${keyring:-/usr/share/keyrings/debian-archive-keyring.gpg}
    {
        echo "# Added by setup-openfoam.sh: OpenFOAM headers and wmake come from the source package."
        echo "Types: deb-src"
        echo "URIs: $uri"
        echo "Suites: $suites"
        echo "Components: $comps"
        echo "Signed-By: $keyring"
    } > "$SRC_LIST.tmp"
    mv "$SRC_LIST.tmp" "$SRC_LIST"
    APT_UPDATED=0   # the Sources index is needed now
}

# ---------------------------------------------------------------- 1. packages
mapfile -t MISSING < <(missing_packages)
NEED_TREE=0
tree_ok || NEED_TREE=1
if [ "${#MISSING[@]}" -gt 0 ]; then
    need_root "Debian package(s) ${MISSING[*]}"
    # one apt-get update for both steps on a fresh machine
    if [ "$NEED_TREE" -eq 1 ]; then ensure_deb_src; fi
    apt_update_once
    apt_log=$(mktemp)
    if ! apt-get install -y -q --no-install-recommends "${MISSING[@]}" >"$apt_log" 2>&1; then
        tail -n 20 "$apt_log" >&2
        die "apt-get install ${MISSING[*]} failed"
    fi
    rm -f "$apt_log"
    mapfile -t STILL < <(missing_packages)
    [ "${#STILL[@]}" -eq 0 ] || die "packages still missing after apt-get install: ${STILL[*]}"
    [ -x /usr/bin/simpleFoam ] || die "/usr/bin/simpleFoam missing although package openfoam is installed"
    report "packages (${#MISSING[@]} installed)" done
else
    [ -x /usr/bin/simpleFoam ] || die "/usr/bin/simpleFoam missing although package openfoam is installed"
    report "packages" "already present"
fi

# ---------------------------------------------------------------- 2. headers + wmake
# Helper: run a command in a clean environment with the tree's bashrc sourced.
# Usage: foam_bash <command string> [args...]; the args are "$@" inside the command.
foam_bash() {
    env -i PATH="$BASE_PATH" HOME="${HOME:-/root}" USER="$(id -un)" LC_ALL=C \
        bash --norc --noprofile -c \
        'tree=$1; cmd=$2; shift 2
         source "$tree/etc/bashrc" '"${BASHRC_ARGS[*]}"' >/dev/null 2>&1 || true
         export FOAM_LIBBIN=/usr/lib
         set -e; eval "$cmd"' \
        foam_bash "$TREE" "$@"
}

status2="already present"
sub=""   # sub-step timings
lap() { sub+="${sub:+, }$1 $(elapsed "$lap_start")s"; lap_start=$(date +%s.%N); }
lap_start=$(date +%s.%N)
if ! tree_ok; then
    need_root "OpenFOAM source tree $TREE"
    mkdir -p "$PREFIX"
    chmod 0755 "$PREFIX"
    ensure_deb_src
    apt_update_once
    dl=$(mktemp -d "${TMPDIR:-/tmp}/fricoll-src.XXXXXX")
    trap 'rm -rf "$dl"' EXIT
    chmod 0755 "$dl"
    # let apt's sandbox user write the download (else: "Download is performed unsandboxed")
    getent passwd _apt >/dev/null && chown _apt "$dl"
    (cd "$dl" && apt-get source -qq --download-only openfoam >/dev/null) \
        || die "apt-get source --download-only openfoam failed (deb-src entry: $SRC_LIST)"
    lap download
    orig=$(ls "$dl"/openfoam_*.orig.tar.* 2>/dev/null | head -n1 || true)
    [ -n "$orig" ] || die "no openfoam_*.orig.tar.* in the downloaded source package"
    stage=$PREFIX/.unpack
    rm -rf "$stage"
    mkdir -p "$stage"
    tar -xf "$orig" -C "$stage" --no-same-owner \
        || die "unpacking $orig failed (is bzip2 installed?)"
    top=$(find "$stage" -mindepth 1 -maxdepth 1 -type d | head -n1)
    [ -n "$top" ] && [ -f "$top/etc/bashrc" ] || die "unexpected layout of $orig (no */etc/bashrc)"
    for d in "${REMOVE_DIRS[@]}"; do rm -rf "${top:?}/$d"; done
    chmod -R u+rwX,go+rX,go-w "$top"
    touch "$top/.fricoll-unpacked"
    rm -rf "$TREE"
    mv "$top" "$TREE"
    rm -rf "$stage" "$dl"
    trap - EXIT
    lap unpack
    status2="done"
fi
if ! wmake_ok; then
    need_root "wmake build in $TREE"
    foam_bash 'cd "$WM_DIR/src" && ./Allmake' >"$TREE/.fricoll-wmake.log" 2>&1 \
        || die "building wmake helpers failed (gcc/g++/make missing?); see $TREE/.fricoll-wmake.log"
    touch "$TREE/.fricoll-wmake-built"
    lap wmake
    status2="done"
fi
if ! lninclude_ok; then
    need_root "lnInclude trees in $TREE"
    foam_bash 'cd "$WM_PROJECT_DIR"; for d in "$@"; do
                   [ -d "$d" ] || { echo "missing source dir $d" >&2; exit 1; }
                   wmakeLnInclude -u "$d"
               done' "${LNINCLUDE_DIRS[@]}" >"$TREE/.fricoll-lninclude.log" 2>&1 \
        || die "wmakeLnInclude failed; see $TREE/.fricoll-lninclude.log"
    echo "${LNINCLUDE_DIRS[*]}" >"$TREE/.fricoll-lninclude"
    lap lnInclude
    status2="done"
fi
report "headers + wmake ($TREE)" "$status2${sub:+ [$sub]}"

# ---------------------------------------------------------------- 3. account (before the JSON)
# The account is created before the environment is captured so that the user-dependent
# variables (WM_PROJECT_USER_DIR, FOAM_USER_LIBBIN, ...) point at the account's home.
# Layout (see pylib/fricoll/foam/environment.py for the threat model):
#   $BASE        root:root 0755     $BASE/home   account 0700 (the account's $HOME)
#   $BASE/runs   root:root 0711     $BASE/cache  root:root 0755
# A machine set up by the old script (home = $BASE owned by the account, runs/ and cache/ owned
# by it) is migrated: the cache's content, which the account could have replaced, is removed.
status3="already present"
BASE=/var/lib/$RUN_USER
if [ "$IS_ROOT" -eq 1 ]; then
    RUN_HOME=$BASE/home
    if ! getent passwd "$RUN_USER" >/dev/null; then
        useradd --system --user-group --home-dir "$RUN_HOME" --no-create-home \
                --shell /usr/sbin/nologin "$RUN_USER" || die "useradd $RUN_USER failed"
        status3="done"
    fi
    RUN_GROUP=$(id -gn "$RUN_USER")
    [ "$(id -u "$RUN_USER")" -ne 0 ] || die "account $RUN_USER is root"
    fix_dir() {  # fix_dir <path> <owner:group> <mode>
        if [ -L "$1" ] || { [ -e "$1" ] && [ ! -d "$1" ]; }; then
            die "$1 exists and is not a folder (a symlink?): remove it and re-run"
        fi
        if [ ! -d "$1" ]; then
            mkdir "$1" || die "cannot create $1"
            status3="done"
        fi
        if [ "$(stat -c '%U:%G %a' "$1")" != "$2 $3" ]; then
            chown -h "$2" "$1" && chmod "$3" "$1" || die "cannot set $2 $3 on $1"
            status3="done"
        fi
    }
    fix_dir "$BASE" root:root 755
    if [ -d "$BASE/cache" ] && [ "$(stat -c %U "$BASE/cache")" != root ]; then
        # written by the account under the old layout: nothing in it can be trusted
        find "$BASE/cache" -mindepth 1 -delete
        status3="done (migrated)"
    fi
    fix_dir "$BASE/runs" root:root 711
    fix_dir "$BASE/cache" root:root 755
    fix_dir "$RUN_HOME" "$RUN_USER:$RUN_GROUP" 700
    if [ "$(getent passwd "$RUN_USER" | cut -d: -f6)" != "$RUN_HOME" ]; then
        # usermod refuses while the account runs a process (another run): wait for a gap
        for _ in $(seq 120); do
            usermod -d "$RUN_HOME" "$RUN_USER" 2>/dev/null && break
            sleep 1
        done
        [ "$(getent passwd "$RUN_USER" | cut -d: -f6)" = "$RUN_HOME" ] \
            || die "usermod -d $RUN_HOME $RUN_USER failed (processes of $RUN_USER still running?)"
        status3="done (migrated)"
    fi
else
    # the environment was captured for the account if it exists, else for the caller
    getent passwd "$RUN_USER" >/dev/null || RUN_USER=$(id -un)
    RUN_HOME=$(getent passwd "$RUN_USER" | cut -d: -f6)
    status3="skipped (not root)"
fi
report "account $RUN_USER ($RUN_HOME)" "$status3"

# ---------------------------------------------------------------- 4. environment JSON
json_escape() {  # JSON string literal of $1
    local s=$1 out="" c i
    s=${s//\\/\\\\}
    s=${s//\"/\\\"}
    s=${s//$'\n'/\\n}
    s=${s//$'\t'/\\t}
    s=${s//$'\r'/\\r}
    for ((i = 0; i < ${#s}; i++)); do
        c=${s:i:1}
        if [[ "$c" < " " ]]; then printf -v c '\\u%04x' "'$c"; fi
        out+=$c
    done
    printf '"%s"' "$out"
}

stamp_key="tree=$TREE user=$RUN_USER home=$RUN_HOME args=${BASHRC_ARGS[*]} $(stat -c %Y "$TREE/etc/bashrc")"
if [ -f "$ENV_JSON" ] && [ -f "$ENV_STAMP" ] && [ "$(cat "$ENV_STAMP")" = "$stamp_key" ]; then
    report "environment ($ENV_JSON)" "already present"
else
    [ -w "$PREFIX" ] || need_root "$ENV_JSON"
    declare -A before=() after=()
    capture() {  # capture <name of assoc array> <source bashrc: 0|1>
        local -n arr=$1
        local kv
        while IFS= read -r -d '' kv; do
            arr["${kv%%=*}"]=${kv#*=}
        done < <(env -i PATH="$BASE_PATH" HOME="$RUN_HOME" USER="$RUN_USER" LOGNAME="$RUN_USER" \
                     bash --norc --noprofile -c \
                     'if [ "$1" = 1 ]; then source "$2"/etc/bashrc "${@:3}" >/dev/null 2>&1 || true; fi
                      env -0' capture "$2" "$TREE" "${BASHRC_ARGS[@]}")
    }
    capture before 0
    capture after 1
    declare -A out=()
    for k in "${!after[@]}"; do
        case $k in _|PWD|OLDPWD|SHLVL|BASH_FUNC_*) continue ;; esac
        if [ "${before[$k]+set}" != set ] || [ "${before[$k]}" != "${after[$k]}" ]; then
            out[$k]=${after[$k]}
        fi
    done
    [ "${out[WM_PROJECT_VERSION]:-}" = "$FOAM_VERSION" ] \
        || die "sourcing $TREE/etc/bashrc did not set WM_PROJECT_VERSION=$FOAM_VERSION"
    [ -n "${out[WM_DIR]:-}" ] || die "sourcing $TREE/etc/bashrc did not set WM_DIR"
    out[FOAM_LIBBIN]=/usr/lib
    p=${out[PATH]:-$BASE_PATH}
    for d in "${out[WM_DIR]}" /usr/bin /bin; do
        case ":$p:" in *":$d:"*) ;; *) p="$p:$d" ;; esac
    done
    out[PATH]=$p
    # Verify: the Debian solver runs with exactly this environment.
    envargs=()
    for k in "${!out[@]}"; do envargs+=("$k=${out[$k]}"); done
    if ! help_out=$(cd / && env -i "${envargs[@]}" /usr/bin/simpleFoam -help 2>&1); then
        echo "$help_out" | tail -n 20 >&2
        die "/usr/bin/simpleFoam -help fails with the captured environment"
    fi
    grep -q 'Usage: simpleFoam' <<<"$help_out" || die "unexpected output of simpleFoam -help"
    # Write the JSON (sorted keys, one per line) atomically.
    mapfile -t keys < <(printf '%s\n' "${!out[@]}" | sort)
    {
        echo "{"
        n=${#keys[@]}
        for ((i = 0; i < n; i++)); do
            k=${keys[i]}
            sep=","; [ "$i" -eq $((n - 1)) ] && sep=""
            printf '  %s: %s%s\n' "$(json_escape "$k")" "$(json_escape "${out[$k]}")" "$sep"
        done
        echo "}"
    } >"$ENV_JSON.tmp"
    chmod 0644 "$ENV_JSON.tmp"
    mv "$ENV_JSON.tmp" "$ENV_JSON"
    echo "$stamp_key" >"$ENV_STAMP"
    report "environment ($ENV_JSON)" done
fi

printf '[setup-openfoam] total %ss\n' "$(elapsed "$t_start")"
