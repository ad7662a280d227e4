#!/usr/bin/env bash
# Loads every URDF of example-robot-data with `planar inspect` and the documented options per
# robot (docs/urdf.md), and prints a table: file, result, degrees of freedom, warnings.
#
# Usage: scripts/example_robot_data.sh [ROBOTS_DIR] [PLANAR]
#   ROBOTS_DIR  the package's robots folder (default: the one that `pip install
#               example-robot-data` made in the site-packages of $PYTHON, else python3)
#   PLANAR      the binary (default: target/release/planar, else target/debug/planar)
# A development aid: the robots are not part of the repository, and the test suite does not
# depend on them.
set -u
here="$(cd "$(dirname "$0")/.." && pwd)"
python="${PYTHON:-python3}"
dir="${1:-}"
if [ -z "$dir" ]; then
    # the package installs its data under cmeel's prefix in site-packages
    site="$("$python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])' 2>/dev/null)"
    dir="$site/cmeel.prefix/share/example-robot-data/robots"
fi
planar="${2:-}"
if [ -z "$planar" ]; then
    planar="$here/target/release/planar"
    [ -x "$planar" ] || planar="$here/target/debug/planar"
fi
[ -d "$dir" ] || { echo "no robots folder at $dir" >&2; exit 2; }
dir="$(cd "$dir" && pwd -P)"
[ -x "$planar" ] || { echo "no planar binary at $planar (cargo build --release)" >&2; exit 2; }

# the options a robot needs beyond --lock-nonplanar, and why (docs/urdf.md, "Published robots")
options_for() {
    case "$1" in
        */romeo.urdf) echo "--lock-massless" ;;           # massless finger subtrees
        */romeo_laas_small.urdf) echo "--repair-inertia" ;; # one slightly indefinite tensor
        */tiago.urdf | */tiago_dual.urdf | */tiago_no_hand.urdf) echo "--repair-inertia" ;;
        */TwoDofs.urdf | */iris.urdf) echo "--plane xy" ;;  # every axis vertical: horizontal robots
        *) echo "" ;;
    esac
}

printf '%-58s %-6s %4s %8s  %s\n' file result dof warnings options
loaded=0
total=0
while IFS= read -r f; do
    total=$((total + 1))
    rel="${f#"$dir"/}"
    extra="$(options_for "$f")"
    # shellcheck disable=SC2086
    out="$("$planar" inspect "$f" --lock-nonplanar $extra --json 2>&1)"
    if [ $? -eq 0 ]; then
        loaded=$((loaded + 1))
        read -r dof warnings < <(printf '%s' "$out" | "$python" -c 'import json, sys; d = json.load(sys.stdin); print(d["dof"], len(d["warnings"]))')
        printf '%-58s %-6s %4s %8s  %s\n' "$rel" ok "$dof" "$warnings" "--lock-nonplanar $extra"
    else
        printf '%-58s %-6s %4s %8s  %s\n' "$rel" FAIL - - "--lock-nonplanar $extra"
        printf '    %s\n' "$(printf '%s' "$out" | head -c 300)"
    fi
done < <(find "$dir" -name '*.urdf' | sort)
echo "$loaded of $total load"
