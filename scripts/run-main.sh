#!/usr/bin/env bash
# The main job on a fresh machine: install what the build needs, build, and run the paper's
# crack wall with the integral of force error (Fig. 3): metrics on stdout, trace and plot in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
cargo run --release -p forcelab -- run assets/scenarios/paper-crack-integral.toml --csv out/crack.csv --plot out/crack.png
echo "trace: out/crack.csv, plot: out/crack.png"
