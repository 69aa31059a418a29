#!/usr/bin/env bash
# For each paper scenario: record a Rerun .rrd, verify it with the Rerun CLI, take a screenshot
# in the real Rerun viewer (rerun-sdk 0.36.3 from PyPI, under Xvfb on the software adapter), and
# check that the screenshot shows the 3-D view and the plots (not a blank or error screen).
#
# Usage: scripts/rerun-screenshots.sh [OUT_DIR]   (default out/rerun). Needs root or sudo for apt.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/rerun}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
need=()
for p in xvfb libgl1-mesa-dri libegl1 mesa-vulkan-drivers libvulkan1 python3-venv; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "screenshots: installing ${need[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

venv="${FORCELAB_RERUN_VENV:-target/rerun-venv}"
if [ ! -x "$venv/bin/rerun" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q "rerun-sdk==0.36.3" pillow
fi
rerun="$venv/bin/rerun"
python="$venv/bin/python"

# The dev build, with exactly the package and feature set `cargo test --workspace` builds (a plain
# `cargo build -p forcelab` unifies features differently and would rebuild half the tree).
cargo test --workspace --no-run --quiet
forcelab="${CARGO_TARGET_DIR:-target}/debug/forcelab"

# The real arms' cache, found before HOME and XDG_CACHE_HOME are replaced below.
robots="${FORCELAB_ROBOTS_DIR:-$(scripts/fetch-robots.sh)}"

# A scratch HOME: the viewer writes its settings there, and analytics stay off. Keep rustup's and
# cargo's homes where they are.
export RUSTUP_HOME="${RUSTUP_HOME:-$HOME/.rustup}" CARGO_HOME="${CARGO_HOME:-$HOME/.cargo}"
export HOME="$(mktemp -d)"
export XDG_RUNTIME_DIR="$(mktemp -d)"
export XDG_CACHE_HOME="$HOME/.cache"
"$rerun" analytics disable >/dev/null 2>&1 || true

display=":$((90 + RANDOM % 9))"
# The screen is larger than the viewer's window (at its top left): the pointer starts at the
# screen's centre, outside the window, so no hover tooltip covers the 3-D view.
Xvfb "$display" -screen 0 2800x1800x24 -nolisten tcp >/dev/null 2>&1 &
xvfb_pid=$!
trap 'kill $xvfb_pid 2>/dev/null || true' EXIT
export DISPLAY="$display"
# llvmpipe's GL lacks the R32Float render target the viewer needs; lavapipe's Vulkan has it.
export WGPU_BACKEND=vulkan
sleep 1

status=0
# Record SCENARIO_FILE as NAME, verify the recording, screenshot it in the viewer, check the shot.
shoot() {
  local s="$1" toml="$2"
  local rrd="$out/$s.rrd" png="$out/$s.png"
  rm -f "$rrd" "$png"
  "$forcelab" run "$toml" --rrd "$rrd" >/dev/null
  "$rerun" rrd verify "$rrd" >/dev/null 2>"$out/$s.verify.log" || { echo "FAIL $s: rrd verify"; cat "$out/$s.verify.log"; status=1; return; }
  # The viewer was seen to write the PNG and still exit with code 102: judge by the file.
  timeout 180 "$rerun" "$rrd" --screenshot-to "$png" --window-size 1280x800 >"$out/$s.viewer.log" 2>&1 || true
  if ! "$python" scripts/check_screenshot.py "$png"; then
    echo "FAIL $s: screenshot (viewer log: $out/$s.viewer.log)"
    status=1
    return
  fi
  echo "ok   $s: $rrd verified, $png"
}
for s in paper-crack-no-integral paper-crack-integral paper-sinusoid conventional-impedance-crack puma-flat-surface puma-curved-sheet; do
  shoot "$s" "assets/scenarios/$s.toml"
done
# A mesh arm: the Panda from example-robot-data (scripts/fetch-robots.sh, cached outside the
# clone), on the crack scenario `forcelab scenario new` writes for it.
"$forcelab" scenario new --urdf "$robots/robots/panda_description/urdf/panda.urdf" --task crack --out "$out/panda-crack.toml" >/dev/null
shoot panda-crack "$out/panda-crack.toml"
exit $status
