#!/usr/bin/env bash
# All tests on a fresh machine: install what the build needs, fetch the real robot description
# packages the any-arm tests load, Pinocchio, their independent reference, and xacro (into a
# cache outside the clone), then every test of the workspace, the one-node Slurm cluster's included;
# then build and install the Python package and run its tests (pytest, MuJoCo among them).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
FORCELAB_ROBOTS_DIR="$(scripts/fetch-robots.sh)"
FORCELAB_PINOCCHIO_PYTHON="$(scripts/fetch-pinocchio.sh)"
FORCELAB_XACRO="$(scripts/fetch-xacro.sh)"
export FORCELAB_ROBOTS_DIR FORCELAB_PINOCCHIO_PYTHON FORCELAB_XACRO
export FORCELAB_REQUIRE_ROBOTS=1
# The Slurm test (tests/cli_slurm.rs) fails instead of skipping when Slurm cannot start.
export FORCELAB_REQUIRE_SLURM=1
cargo test --workspace
# The Python package, built by maturin from the same tree, and its tests (forcelab-py/tests).
py="$(scripts/python-package.sh)"
"$py" -m pytest -q forcelab-py/tests
