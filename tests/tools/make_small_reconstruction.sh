#!/usr/bin/env bash
# The users'-tools tests' fixture: a tiny synthetic capture (tiny_scene.json),
# its reconstruction, its evaluation with per-point errors and its report,
# made by the real `hairlab` the way a user makes them (scripts/demo.sh's
# steps). Usage: make_small_reconstruction.sh HAIRLAB OUT_DIR
set -euo pipefail
hairlab="$1"
out="$2"
here="$(cd "$(dirname "$0")" && pwd)"
rm -rf "$out"
mkdir -p "$out"
"$hairlab" simulate --scene "$here/tiny_scene.json" --out "$out/capture"
"$hairlab" reconstruct --capture "$out/capture" --out "$out/recon"
"$hairlab" evaluate --truth "$out/capture" --recon "$out/recon" --json "$out/evaluation.json" \
  --errors "$out/errors.ply" > "$out/evaluation.txt"
"$hairlab" report --recon "$out/recon" --evaluation "$out/evaluation.json" \
  --errors "$out/errors.ply" --out "$out/report.html"
echo "fixture: $out"
