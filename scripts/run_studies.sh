#!/usr/bin/env bash
# Regenerates the committed study results (results/README.md): runs each study with
# `hairlab sweep` (resumable: a re-run continues where it stopped) and copies
# its summary (summary.md, best.csv, effects.csv, plots/*.png) and rows.csv
# into results/<study>/.
#
#   scripts/run_studies.sh BUILD_DIR [STUDY ...]      (default: ablations coefficients_oat)
#
# Environment:
#   SEEDS=1,2       seeds to run (overrides the study files' seeds; "" = the study's own)
#   JOBS=1          points at once
#   OUT=out/studies sweep folders (large: captures, rows; not committed)
#   CAPTURES=DIR    existing captures to reuse (DIR/<scene stem>/, when scene and seed match),
#                   e.g. captures simulated earlier for the same scenes and seeds
#   RESULTS=results where the summaries go
# Simulated captures are shared by all studies through OUT/captures.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: $0 BUILD_DIR [STUDY ...]" >&2; exit 2; }
hairlab="$(cd "$1" && pwd)/hairlab"
shift
studies=("$@")
[ ${#studies[@]} -gt 0 ] || studies=(ablations coefficients_oat)
seeds="${SEEDS-1,2}"
jobs="${JOBS:-1}"
out="${OUT:-$root/out/studies}"
results="${RESULTS:-$root/results}"
mkdir -p "$out"

for s in "${studies[@]}"; do
  study="$root/experiments/studies/$s.json"
  [ -f "$study" ] || { echo "run_studies: no study $study" >&2; exit 1; }
  args=(sweep --study "$study" --out "$out/$s" --jobs "$jobs" --capture-cache "$out/captures")
  [ -n "$seeds" ] && args+=(--seeds "$seeds")
  [ -n "${CAPTURES:-}" ] && args+=(--reuse-captures "$CAPTURES")
  echo "run_studies: $s"
  "$hairlab" "${args[@]}"
  dest="$results/$s"
  rm -rf "$dest"
  mkdir -p "$dest/plots"
  cp "$out/$s/summary/summary.md" "$out/$s/summary/best.csv" "$out/$s/summary/effects.csv" "$dest/"
  # The rows name each point's output folders; commit them relative to OUT
  # (large outputs stay out of git, and machine paths with them).
  sed "s#$out/#OUT/#g" "$out/$s/rows.csv" > "$dest/rows.csv"
  if compgen -G "$out/$s/summary/plots/*.png" >/dev/null; then
    cp "$out/$s/summary/plots/"*.png "$dest/plots/"
  else
    rmdir "$dest/plots"
  fi
  echo "run_studies: $s -> $dest"
done
