#!/usr/bin/env bash
# Side by side with Pinocchio: builds both harnesses, checks that they model the same
# mechanisms, runs them interleaved and prints the table. See README.md beside this file.
#
#   benches/compare/run.sh            # 31 interleaved rounds (about 45 s of timing)
#   ROUNDS=51 benches/compare/run.sh
#   PORTABLE=1 benches/compare/run.sh # both built for baseline x86-64 (no -march=native, no
#                                     # target-cpu): the like-for-like check of `cargo bench`
#
# Environment: VENV (default benches/compare/.venv), BUILD (default benches/compare/build),
# OUT (default results/compare), PIN_VERSION (default 4.1.0), ROUNDS (default 31),
# CXX (default g++), PLOT=0 to skip the PNG, PYTHON (default python3, to create the venv).
# Needs the network once (pip install of `pin` and `cmeel-eigen` into the venv).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cd "$root"
VENV="${VENV:-$here/.venv}"
BUILD="${BUILD:-$here/build}"
OUT="${OUT:-$root/results/compare}"
PIN_VERSION="${PIN_VERSION:-4.1.0}"
ROUNDS="${ROUNDS:-31}"
CXX="${CXX:-g++}"
PORTABLE="${PORTABLE:-0}"
if [ "$PORTABLE" = 1 ]; then
  march=""
  rustflags=""
  BUILD="${BUILD%/}-portable"
  OUT="${OUT%/}-portable"
else
  march="-march=native"
  rustflags="${RUSTFLAGS:--C target-cpu=native}"
fi
PYTHON="${PYTHON:-python3}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
mkdir -p "$BUILD" "$OUT"

echo "== venv with pin==$PIN_VERSION and cmeel-eigen ($VENV)"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
if ! "$VENV/bin/python" -c "import pinocchio, sys; sys.exit(pinocchio.__version__ != '$PIN_VERSION')" 2>/dev/null; then
  "$VENV/bin/pip" install --quiet "pin==$PIN_VERSION" cmeel-eigen
fi
# cmeel-eigen is not a dependency of `pin` in every release: make sure the headers are there
site="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
prefix="$site/cmeel.prefix"
if [ ! -d "$prefix/include/eigen3" ]; then
  "$VENV/bin/pip" install --quiet cmeel-eigen
fi
[ -f "$prefix/include/pinocchio/config.hpp" ] || { echo "no Pinocchio headers under $prefix"; exit 1; }

echo "== build the Pinocchio harness (header-only, -O3 ${march:-baseline})"
bin_pin="$BUILD/pinocchio_compare"
if [ ! -x "$bin_pin" ] || [ "$here/pinocchio.cpp" -nt "$bin_pin" ]; then
  # the Boost defines are those of Pinocchio's CMake target pinocchio::pinocchio_headers;
  # -w silences GCC's false -Wstringop-overread inside Eigen's AVX-512 stores
  nice "$CXX" -std=c++17 -O3 $march -DNDEBUG -w \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -I"$prefix/include" -I"$prefix/include/eigen3" \
    "$here/pinocchio.cpp" -o "$bin_pin"
fi
"$CXX" --version | head -1

echo "== build ours (cargo bench profile, ${rustflags:-baseline})"
export RUSTFLAGS="$rustflags"
bin_ours="$(nice cargo bench --bench compare --no-run --message-format=json 2>/dev/null |
  "$VENV/bin/python" -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "compare":
        print(m["executable"])')"
[ -x "$bin_ours" ] || { echo "could not build the compare bench"; exit 1; }
rustc --version

echo "== the same mechanisms? (H, tau = RNEA(q, qd, qdd) and ABA(q, qd, tau) at a shared state)"
{ "$bin_ours" check; "$bin_pin" check; } > "$OUT/check.txt"
"$VENV/bin/python" "$here/table.py" check "$OUT/check.txt"

echo "== memory of Data"
{ "$bin_ours" memory; "$bin_pin" memory; } > "$OUT/memory.txt"

echo "== timing: $ROUNDS interleaved rounds"
: > "$OUT/raw.txt"
for r in $(seq 1 "$ROUNDS"); do
  "$bin_ours" time 1 >> "$OUT/raw.txt"
  "$bin_pin" time 1 >> "$OUT/raw.txt"
  echo "round $r/$ROUNDS done"
done

echo "== where our time goes: CRBA forward dynamics phase by phase (ours)"
"$bin_ours" phases > "$OUT/phases.txt"

echo "== table"
"$VENV/bin/python" "$here/table.py" table "$OUT/raw.txt" "$OUT/memory.txt" "$OUT/compare.csv" | tee "$OUT/table.md"
"$VENV/bin/python" "$here/table.py" phases "$OUT/phases.txt" | tee "$OUT/phases.md"


if [ "${PLOT:-1}" != 0 ]; then
  echo "== scaling plot"
  nice cargo bench --bench compare_plot -- "$OUT/compare.csv" "$OUT/compare_scaling.png" "$OUT/phases.txt"
  # for docs/img: a palette PNG is a sixth of the size
  if command -v pngquant >/dev/null; then
    pngquant --quality 60-90 --speed 1 -f -o "$OUT/compare_scaling_small.png" "$OUT/compare_scaling.png"
  fi
fi
echo "== machine"
lscpu | grep -E "Model name|^CPU\(s\)|MHz|L1d|L2|L3" || true
date -u
