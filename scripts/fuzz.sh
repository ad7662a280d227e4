#!/usr/bin/env bash
# Runs the fuzz targets of the text formats we read (URDF, scenario TOML) for many cases in a
# release build: `scripts/fuzz.sh [CASES]` (default 100000 per target).
set -euo pipefail
cd "$(dirname "$0")/.."
cases="${1:-100000}"
export PLANAR_FUZZ_CASES="$cases"
start=$(date +%s)
for target in urdf_fuzz scenario_fuzz; do
  echo "== $target: $cases cases per property"
  cargo test --release --test "$target" -- --test-threads 2
done
echo "== done in $(( $(date +%s) - start )) s"
