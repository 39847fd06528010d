#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the Debian 12 packages LISN needs to build and test. Idempotent: when every package
# is already installed it does nothing (and needs no root, no network).
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev        # Eigen 3.4: geometry in core
  libbox2d-dev         # Box2D 2.4.1: the simulator
  nlohmann-json3-dev   # nlohmann-json 3.11: tasks, results, modulation
  catch2               # Catch2 2.13: tests
  libcpp-httplib-dev   # cpp-httplib 0.11.4: the VLM client and the fake server in tests
  libstb-dev           # stb_image_write (PNG, JPEG) and stb_truetype (text) for the renderer
  fonts-dejavu-core    # DejaVu Sans: the font of wall signs and labels
  clang-14 libfuzzer-14-dev  # the fuzz targets (tests/fuzz/), built with libFuzzer
  slurm-wlm munge      # a one-node Slurm for the scheduler test (tests/slurm_test.sh)
  pybind11-dev python3-dev  # the lisn Python package (src/python)
  python3-numpy python3-pytest  # its arrays, and its tests (tests/python)
  chromium             # the report's browser test (tests/report_test.sh), headless
  ffmpeg               # lisn_render --video (tests/video_test.sh)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
