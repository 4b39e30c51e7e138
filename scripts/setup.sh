#!/usr/bin/env bash
# Installs the Debian bookworm packages hairlab builds with. Idempotent: it
# asks dpkg what is present and installs only what is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config
  libeigen3-dev libopencv-dev libopencv-contrib-dev libopenexr-dev libembree-dev
  libceres-dev libnanoflann-dev nlohmann-json3-dev libtbb-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-matplotlib python3-numpy
  libjs-three
)
# libjs-three: three.js, inlined into the report's 3D view (eval/report_view3d.h).
# CI extras: the real Slurm test of the sweep engine (tests/slurm/), and the
# programs the users'-tools tests open results with (tests/tools/): Blender
# for scripts/blender/import_hairlab.py, Chromium for the report (about a
# minute to install both, with --no-install-recommends).
if [ "${HAIRLAB_SETUP_EXTRAS:-0}" = 1 ]; then
  packages+=(slurm-wlm munge blender chromium)
fi
# The fuzz build (make fuzz, tests/fuzz/): clang with libFuzzer. The normal
# build stays gcc.
if [ "${HAIRLAB_SETUP_FUZZ:-0}" = 1 ]; then
  packages+=(clang)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo="sudo"
  else
    echo "setup: missing packages and not root (no sudo): ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
