#!/usr/bin/env bash
# The main job on the bundled default scene: simulate it, reconstruct it,
# evaluate the reconstruction against the known strands (with each guide
# point's error in errors.ply), print the metrics and write the reports (the
# HTML one has a 3D view). Each step runs only when its subcommand exists in this
# build; nothing is ever faked.
set -euo pipefail
build="${1:-build}"
hairlab="$build/hairlab"
out="${HAIRLAB_DEMO_OUT:-out/demo}"
scene="scenes/default.json"
mkdir -p "$out"

has() { "$hairlab" "$1" --help >/dev/null 2>&1; }
step() { printf '\n== %s\n' "$*"; }

ran=()
if has simulate && [ -f "$scene" ]; then
  step "simulate $scene -> $out/capture"
  "$hairlab" simulate --scene "$scene" --out "$out/capture"
  "$hairlab" info "$out/capture"
  ran+=(simulate)
else
  echo "demo: 'hairlab simulate' is not in this build yet; skipping the synthetic capture"
fi

if has reconstruct && [ -d "$out/capture" ]; then
  step "reconstruct $out/capture -> $out/recon"
  "$hairlab" reconstruct --capture "$out/capture" --out "$out/recon"
  ran+=(reconstruct)
fi

if has evaluate && [ -d "$out/recon" ]; then
  step "evaluate $out/recon against $out/capture/truth"
  "$hairlab" evaluate --truth "$out/capture" --recon "$out/recon" --json "$out/evaluation.json" \
    --errors "$out/errors.ply" | tee "$out/evaluation.txt"
  ran+=(evaluate)
  if has report; then
    # The 3D view colours the guides by these per-point errors.
    "$hairlab" report --recon "$out/recon" --evaluation "$out/evaluation.json" \
      --errors "$out/errors.ply" --out "$out/report.html"
  fi
fi

# The real Kinect v2 capture beside the checkout, when present: import and describe it.
real="../shared/data/kinect/iai_alberttjc"
if has import && [ -d "$real" ]; then
  step "import the real iai_kinect2 capture $real -> $out/real_capture"
  "$hairlab" import iai --recording "$real:kinect0:0000" --out "$out/real_capture"
  "$hairlab" info "$out/real_capture"
  ran+=(import)
fi

report="$out/report.md"
{
  echo "# hairlab demo report"
  echo
  echo "Steps run: ${ran[*]:-none}"
  echo
  if [ -f "$out/evaluation.txt" ]; then
    echo '## Evaluation (reconstruction vs. true strands, null model beside)'
    echo
    echo '```'
    cat "$out/evaluation.txt"
    echo '```'
  fi
  for f in "$out"/recon/figures/*.png; do
    [ -f "$f" ] && echo "![$(basename "$f")](recon/figures/$(basename "$f"))"
  done
} > "$report.tmp" && mv "$report.tmp" "$report"
if [ -f "$out/report.html" ]; then
  echo "demo: HTML report with a 3D view (opens offline): $out/report.html"
fi
if [ -f "$out/errors.ply" ]; then
  echo "demo: in Blender: blender --factory-startup --python scripts/blender/import_hairlab.py --" \
    "$out/recon --head $out/capture/truth/head.obj --errors $out/errors.ply"
fi
echo
echo "demo: report written to $report"
