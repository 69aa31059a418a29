#!/usr/bin/env bash
# The main job on a fresh machine: install what the build needs, build, and open the tuning GUI on
# the embedded default scenario (the paper's crack wall with the integral of force error). Without
# a display it says so and runs the same scenario headless instead: metrics on stdout, the trace,
# a plot and a rendered frame in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# The tests' own build (the same profile and package set as `cargo test --workspace`, the README's
# second command), so that the second command compiles nothing again: one build of the tree, not
# two. sim-core, the controller and the app are optimised in it (opt-level 2, Cargo.toml).
cargo test --workspace --no-run
forcelab=target/debug/forcelab
if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  exec "$forcelab" gui "$@"
fi
echo "no display: running the default scenario headless (out/)" >&2
mkdir -p out
"$forcelab" run builtin:paper-crack-integral --csv out/crack.csv --plot out/crack.png
"$forcelab" render builtin:paper-crack-integral --time 2.5 --out out/crack-render.png
echo "trace: out/crack.csv, plot: out/crack.png, frame: out/crack-render.png"
