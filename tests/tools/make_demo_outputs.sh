#!/usr/bin/env bash
# The users'-tools tests' fixture: the demo's outputs, made by running
# scripts/demo.sh itself (what `make demo` runs: the bundled default scene
# simulated, reconstructed, evaluated with --errors, and its HTML report) with
# the build's hairlab, into OUT_DIR instead of out/demo.
# Usage: make_demo_outputs.sh BUILD_DIR OUT_DIR
set -euo pipefail
build="$(cd "$1" && pwd)"
out="$2"
source="$(cd "$(dirname "$0")/../.." && pwd)"
rm -rf "$out"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
cd "$source"
start=$(date +%s)
HAIRLAB_DEMO_OUT="$out" bash scripts/demo.sh "$build"
# demo.sh skips a step whose subcommand is missing; the tests need them all.
for f in capture/truth/head.obj recon/guides.hair recon/strands.hair evaluation.json errors.ply \
         report.html; do
  if [ ! -s "$out/$f" ]; then
    echo "fixture: scripts/demo.sh did not write $out/$f" >&2
    exit 1
  fi
done
echo "fixture: the demo's outputs in $out ($(( $(date +%s) - start )) s)"
