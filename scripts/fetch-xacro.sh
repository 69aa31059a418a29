#!/usr/bin/env bash
# Installs xacro (the PyPI package; it runs without ROS) into a virtual environment in a cache
# outside the clone, for the tests that load `.urdf.xacro` descriptions (tests/cli_xacro.rs):
#   ${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}/xacro-VERSION
# Prints the `xacro` program's path; ForceLab reads it from FORCELAB_XACRO (else `xacro` on the
# PATH). Safe to run again: a complete earlier install is reused.
set -euo pipefail
version="2.2.0"
cache="${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}"
venv="$cache/xacro-$version"
if [ -f "$venv/.complete" ]; then
  echo "$venv/bin/xacro"
  exit 0
fi
mkdir -p "$cache"
rm -rf "$venv"
echo "fetch-xacro: installing xacro==$version from PyPI into $venv" >&2
python3 -m venv "$venv" >&2
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "xacro==$version" >&2
"$venv/bin/xacro" --help > /dev/null
touch "$venv/.complete"
echo "$venv/bin/xacro"
