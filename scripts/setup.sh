#!/usr/bin/env bash
# Installs the system packages ForceLab's build and tests need (Debian/Ubuntu), if missing:
# fontconfig and freetype for plotters' text, a font, pkg-config; a software GPU for the
# renderer's tests (Mesa's lavapipe Vulkan driver, and llvmpipe through EGL/GL as a second
# backend); Xvfb and the X11 client libraries winit loads at run time, for the window test;
# pip, when Python has none, for scripts/fetch-robots.sh; Slurm (munge, slurmctld, slurmd and
# the client commands) for the test of scripts/slurm/, which starts its own one-node cluster
# on free localhost ports with its own slurm.conf (on a desktop with systemd, Debian's packages
# also enable their services; the test does not use them); a C and a C++ compiler for the C API's
# test program and C++ example (forcelab-capi/tests/c_program.rs).
# Safe to run again.
set -euo pipefail
packages=(pkg-config libfontconfig1-dev libfreetype-dev fonts-dejavu-core
  mesa-vulkan-drivers libvulkan1 libegl1 libgl1-mesa-dri
  xvfb xauth libx11-xcb1 libxkbcommon-x11-0 libxcursor1 libxrandr2 libxi6
  munge slurmctld slurmd slurm-client
  gcc g++)
# scripts/fetch-robots.sh downloads the robot descriptions with pip.
python3 -m pip --version >/dev/null 2>&1 || packages+=(python3-pip)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "setup: please install ${missing[*]} (or your system's equivalents)" >&2
  exit 1
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "setup: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
