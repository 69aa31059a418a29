#!/usr/bin/env bash
# ForceLab's RNEA, CRBA and forward dynamics beside Pinocchio's (C++, from the `pin` wheel's
# headers and libraries) and dynibo's (crates.io), on the same URDF, in one run: each program
# prints the median ns per call over 195 batches of 1024 random states, and the three take turns
# ROUNDS times (default 3) so that the machine's load falls on all of them alike.
#
#   scripts/bench-dynamics-references.sh [URDF ...]
#
# Default: the xArm7 of example-robot-data (joint placements turned by 1.5708, not exactly
# pi/2: ForceLab's general pass) and its Panda with the fingers fixed (a 7-DOF chain on
# coordinate axes: the axis-aligned pass; dynibo refuses the finger's mimic). Needs g++,
# Debian's libeigen3-dev and liburdfdom-headers-dev (installed when missing), cargo, and the
# network for the first run (the wheel and the crate). ForceLab is the tests' build
# (`cargo build --workspace`, its dynamics at opt-level 2), Pinocchio g++ -O3, dynibo cargo's
# release profile. Results: BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${ROUNDS:-3}"
robots="$(scripts/fetch-robots.sh)"
pin_python="$(scripts/fetch-pinocchio.sh)"
prefix="$("$pin_python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
work="${XDG_CACHE_HOME:-$HOME/.cache}/forcelab/dynamics-references"
mkdir -p "$work/dynibo/src"

if [ ! -d /usr/include/eigen3 ] || [ ! -f /usr/include/urdf_model/model.h ]; then
  apt-get install -y -q libeigen3-dev liburdfdom-headers-dev >&2 ||
    { apt-get update -q >&2 && apt-get install -y -q libeigen3-dev liburdfdom-headers-dev >&2; }
fi

cat > "$work/pinocchio.cpp" <<'EOF'
// Pinocchio's RNEA, CRBA (world convention) and ABA: median ns per call over batches of 1024
// random states in [-1, 1].
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>
int main(int argc, char** argv) {
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], model);
  pinocchio::Data data(model);
  const int n = model.nv;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::VectorXd> q(1024, Eigen::VectorXd(n)), v(1024, Eigen::VectorXd(n)), a(1024, Eigen::VectorXd(n));
  for (int k = 0; k < 1024; ++k)
    for (int j = 0; j < n; ++j) { q[k][j] = u(rng); v[k][j] = u(rng); a[k][j] = u(rng); }
  double check = 0;
  auto median = [&](const char* name, auto f) {
    std::vector<double> t;
    for (int r = 0; r < 195; ++r) {
      auto s = std::chrono::steady_clock::now();
      for (int k = 0; k < 1024; ++k) check += f(k);
      t.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - s).count() / 1024);
    }
    std::sort(t.begin(), t.end());
    std::printf("%s_ns %.1f\n", name, t[t.size() / 2]);
  };
  median("rnea", [&](int k) { return pinocchio::rnea(model, data, q[k], v[k], a[k])[0]; });
  median("crba", [&](int k) { return pinocchio::crba(model, data, q[k], pinocchio::Convention::WORLD)(0, 0); });
  median("forward_dynamics", [&](int k) { return pinocchio::aba(model, data, q[k], v[k], a[k], pinocchio::Convention::WORLD)[0]; });
  std::printf("# %d joints, checksum %.4e\n", n, check);
}
EOF
if [ ! -x "$work/pinocchio" ] || [ "$work/pinocchio.cpp" -nt "$work/pinocchio" ]; then
  echo "bench-dynamics-references: compiling the Pinocchio program (about 2 min)" >&2
  g++ -O3 -DNDEBUG -std=c++17 \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
    -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_WITH_URDFDOM \
    "$work/pinocchio.cpp" -I"$prefix/include" -I/usr/include/eigen3 -L"$prefix/lib" \
    -lpinocchio_parsers -lpinocchio_default -Wl,-rpath,"$prefix/lib" -o "$work/pinocchio"
fi

cat > "$work/dynibo/Cargo.toml" <<'EOF'
[package]
name = "dynibo-bench"
version = "0.1.0"
edition = "2024"

[dependencies]
dynibo = "=0.5.3"

[workspace]
EOF
cat > "$work/dynibo/src/main.rs" <<'EOF'
//! dynibo's RNEA, mass matrix and ABA: median ns per call over batches of 1024 random states.
use std::time::Instant;
type State = (Vec<f64>, Vec<f64>, Vec<f64>);
fn median(name: &str, states: &[State], check: &mut f64, f: &mut dyn FnMut(&State) -> f64) {
    let mut times = Vec::new();
    for _ in 0..195 {
        let t = Instant::now();
        for s in states {
            *check += f(s);
        }
        times.push(t.elapsed().as_nanos() as f64 / states.len() as f64);
    }
    times.sort_by(f64::total_cmp);
    println!("{name}_ns {:.1}", times[times.len() / 2]);
}
fn main() {
    let path = std::env::args().nth(1).expect("a URDF");
    let mut robot = dynibo::Robot::from_urdf(&path).expect("dynibo loads it");
    let n = robot.joint_count();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed as f64 / u64::MAX as f64) * 2.0 - 1.0
    };
    let mut vector = |n: usize| (0..n).map(|_| rnd()).collect::<Vec<f64>>();
    let states: Vec<State> = (0..1024).map(|_| (vector(n), vector(n), vector(n))).collect();
    let (mut out, mut mass, mut check) = (vec![0.0; n], vec![0.0; n * n], 0.0);
    median("rnea", &states, &mut check, &mut |s| {
        robot.inverse_dynamics(&s.0, &s.1, &s.2, &[], &mut out).expect("rnea");
        out[0]
    });
    median("crba", &states, &mut check, &mut |s| {
        robot.mass_matrix(&s.0, &mut mass).expect("mass matrix");
        mass[0]
    });
    median("forward_dynamics", &states, &mut check, &mut |s| {
        robot.forward_dynamics(&s.0, &s.1, &s.2, &[], &mut out).expect("aba");
        out[0]
    });
    println!("# {n} joints, checksum {check:.4e}");
}
EOF
(cd "$work/dynibo" && cargo build --release --quiet)
# The same package set as the tests' build (sim-core and forcelab-model at opt-level 2 there).
cargo build --workspace --quiet

erd="$robots/robots"
panda7="$work/panda7.urdf"
python3 - "$erd/panda_description/urdf/panda.urdf" "$panda7" <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
def fixed(m):
    j = m.group(0)
    if "finger_joint" in j:
        j = re.sub(r'type="prismatic"', 'type="fixed"', j)
        j = re.sub(r"<mimic[^>]*/>", "", j)
        j = re.sub(r"<limit[^>]*/>", "", j)
    return j
open(sys.argv[2], "w").write(re.sub(r"<joint .*?</joint>", fixed, text, flags=re.S))
EOF
if [ "$#" -eq 0 ]; then
  set -- "$erd/xarm_description/urdf/xarm7.urdf" "$panda7"
fi
for urdf in "$@"; do
  echo "== $urdf"
  for _ in $(seq "$rounds"); do
    echo "pinocchio: $("$work/pinocchio" "$urdf" | head -3 | tr '\n' ' ')"
    echo "dynibo:    $("$work/dynibo/target/release/dynibo-bench" "$urdf" | head -3 | tr '\n' ' ')"
    echo "forcelab:  $(target/debug/forcelab model bench "$urdf" --package-path example-robot-data="$robots" 2>&1 |
      grep -E '_ns' | head -3 | tr '\n' ' ')"
  done
done
