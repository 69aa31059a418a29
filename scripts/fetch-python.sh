#!/usr/bin/env bash
# Installs the Python side of the tests into a virtual environment in a cache outside the clone:
# maturin (builds the `forcelab` package from forcelab-py/), pytest, numpy, and MuJoCo, the
# independent simulator the Python controller drives in python/tests/test_mujoco.py, and
# mcap-ros2-support, the MCAP project's ROS 2 bag writer (forcelab-py/tests/test_fit_bag.py):
#   ${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}/python-TAG
# Prints the environment's python. Safe to run again: a complete earlier install is reused.
set -euo pipefail
maturin="1.16.0"
pytest="9.2.0"
numpy="2.4.6"
mujoco="4.2.0"
mcap_ros2="0.6.0"
tag="maturin$maturin-pytest$pytest-numpy$numpy-mujoco$mujoco-mcapros2$mcap_ros2"
cache="${FORCELAB_ROBOTS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/robots}"
venv="$cache/python-$tag"
if [ -f "$venv/.complete" ]; then
  echo "$venv/bin/python"
  exit 0
fi
mkdir -p "$cache"
rm -rf "$venv"
echo "fetch-python: installing maturin, pytest, numpy, mujoco and mcap-ros2-support from PyPI into $venv" >&2
python3 -m venv "$venv" >&2
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
  "maturin==$maturin" "pytest==$pytest" "numpy==$numpy" "mujoco==$mujoco" "mcap-ros2-support==$mcap_ros2" >&2
"$venv/bin/python" -c "import mujoco, numpy, pytest, mcap_ros2.writer" >&2
touch "$venv/.complete"
echo "$venv/bin/python"
