#!/usr/bin/env bash
# Installs real robot description packages for the any-arm tests, outside the clone:
# Pinocchio's example-robot-data (Panda, UR, xArm7, Kinova, Z1, SO-101, Talos, ...: URDFs with
# STL / COLLADA / OBJ meshes behind package:// URIs) from PyPI, into
#   ${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}
# Nothing is vendored into the repository. Prints the folder that holds the package
# (PREFIX/share/example-robot-data); the tests read it from FORCELAB_ROBOTS_DIR. Safe to run
# again: a complete earlier download is reused.
set -euo pipefail
version="6.0.0"
cache="${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}"
prefix="$cache/example-robot-data-$version"
share="$prefix/share/example-robot-data"
if [ -f "$prefix/.complete" ]; then
  echo "$share"
  exit 0
fi
mkdir -p "$cache"
tmp="$(mktemp -d "$cache/download.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
echo "fetch-robots: downloading example-robot-data $version from PyPI into $cache" >&2
python3 -m pip download --quiet --no-deps --disable-pip-version-check \
  "example-robot-data==$version" -d "$tmp" >&2
wheel="$(ls "$tmp"/example_robot_data-*.whl)"
python3 - "$wheel" "$tmp/unpacked" <<'PY'
import sys, zipfile
wheel, out = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    members = [m for m in z.namelist() if m.startswith("cmeel.prefix/share/")]
    z.extractall(out, members)
PY
rm -rf "$prefix"
mv "$tmp/unpacked/cmeel.prefix" "$prefix"
touch "$prefix/.complete"
echo "$share"
