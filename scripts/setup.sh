#!/usr/bin/env bash
# Installs the system packages ForceLab's build and tests need (Debian/Ubuntu), if missing:
# fontconfig and freetype for plotters' text, a font, pkg-config. Safe to run again.
set -euo pipefail
packages=(pkg-config libfontconfig1-dev libfreetype-dev fonts-dejavu-core)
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
