#!/usr/bin/env bash
# Reproduces the paper's Figures 2-10 into results/paper_figures/
# from reconstructions of the default capture:
#   scripts/paper_figures.sh BUILD_DIR [CAPTURE_DIR] [OUT_DIR]
# CAPTURE_DIR: an existing capture of scenes/default.json seed 1; without it the
# capture is simulated into the work folder first. OUT_DIR defaults to
# results/paper_figures. Work files go to ${WORK:-/tmp/hairlab-paper-figures}.
# Three reconstructions (default; connect3d off; long connection off, for the
# before/after of Figures 7 and 8), then scripts/paper_figures.py collects and
# downscales. Needs python3 with matplotlib and PIL (Debian: python3-matplotlib).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: $0 BUILD_DIR [CAPTURE_DIR] [OUT_DIR]" >&2; exit 2; }
hairlab="$(cd "$1" && pwd)/hairlab"
capture="${2:-}"
out="${3:-$root/results/paper_figures}"
work="${WORK:-/tmp/hairlab-paper-figures}"
mkdir -p "$work"

python=""
for p in python3 /usr/bin/python3; do
  if command -v "$p" >/dev/null 2>&1 && "$p" -c "import matplotlib, PIL" 2>/dev/null; then python="$p"; break; fi
done
[ -n "$python" ] || { echo "paper_figures: needs python3 with matplotlib and PIL (apt-get install python3-matplotlib)" >&2; exit 1; }

if [ -z "$capture" ]; then
  capture="$work/capture"
  [ -f "$capture/capture.json" ] ||
    "$hairlab" simulate --scene "$root/scenes/default.json" --seed 1 --out "$capture" --quiet
fi

run() {  # run NAME [--set k=v ...]
  local name="$1"; shift
  rm -rf "$work/$name"
  "$hairlab" reconstruct --capture "$capture" --out "$work/$name" --quiet "$@"
  "$hairlab" convert "$work/$name/guides.hair" "$work/$name/guides.obj" --quiet
}
run recon
run no_connect --set connect3d.enabled=false --no-figures
run short_only --set connect3d.long_enabled=false --no-figures
"$python" "$root/scripts/paper_figures.py" "$work/recon" "$work/no_connect" "$work/short_only" "$out"
