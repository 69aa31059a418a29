#!/usr/bin/env bash
# The main job on a fresh machine: install what the build needs, build, and open the tuning GUI on
# the embedded default scenario (the paper's crack wall with the integral of force error). Without
# a display it says so and runs the same scenario headless instead: metrics on stdout, the trace,
# a plot and a rendered frame in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release -p forcelab
forcelab=target/release/forcelab
if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  exec "$forcelab" gui "$@"
fi
echo "no display: running the default scenario headless (out/)" >&2
mkdir -p out
"$forcelab" run builtin:paper-crack-integral --csv out/crack.csv --plot out/crack.png
"$forcelab" render builtin:paper-crack-integral --time 2.5 --out out/crack-render.png
echo "trace: out/crack.csv, plot: out/crack.png, frame: out/crack-render.png"
