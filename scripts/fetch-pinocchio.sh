#!/usr/bin/env bash
# Installs Pinocchio (the `pin` package from PyPI) into a virtual environment in a cache outside
# the clone, as the independent reference the any-arm tests compare ForceLab's dynamics with:
#   ${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}/pinocchio-VERSION
# Prints the environment's python; the tests read it from FORCELAB_PINOCCHIO_PYTHON. Safe to
# run again: a complete earlier install is reused.
set -euo pipefail
version="4.1.0"
cache="${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}"
venv="$cache/pinocchio-$version"
if [ -f "$venv/.complete" ]; then
  echo "$venv/bin/python"
  exit 0
fi
mkdir -p "$cache"
rm -rf "$venv"
echo "fetch-pinocchio: installing pin==$version from PyPI into $venv" >&2
python3 -m venv "$venv" >&2
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "pin==$version" >&2
"$venv/bin/python" -c "import pinocchio" >&2
touch "$venv/.complete"
echo "$venv/bin/python"
