#!/usr/bin/env bash
# Builds the Python package `forcelab` (forcelab-py/: PyO3 + maturin, one abi3 wheel for
# CPython >= 3.9) on the dev profile the tests build (sim-core and the controller at opt-level
# 2, Cargo.toml), into target/wheels/, and installs it into the Python environment of
# scripts/fetch-python.sh (maturin, pytest, numpy, MuJoCo). Prints that environment's python.
# For a wheel of your own: `maturin build --release -m forcelab-py/Cargo.toml`.
set -euo pipefail
cd "$(dirname "$0")/.."
py="$(scripts/fetch-python.sh)"
bin="$(dirname "$py")"
rm -f target/wheels/forcelab-*.whl
"$bin/maturin" build --profile dev -i "$py" -m forcelab-py/Cargo.toml --out target/wheels >&2
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/forcelab-*.whl >&2
echo "$py"
