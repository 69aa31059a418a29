"""The Python package's speed (BENCHMARKS.md, "From Python"): Controller.step per call on each
arm, and forcelab.run against the CLI's run of the same scenario (both on the same build
profile: the wheel of scripts/python-package.sh and target/debug/forcelab).

    $(scripts/python-package.sh) forcelab-py/bench/bench.py [--bin target/debug/forcelab]
"""

import argparse
import json
import pathlib
import subprocess
import time

import numpy as np

import forcelab

REPO = pathlib.Path(__file__).resolve().parents[2]


def step_us(name: str, calls: int = 50_000, rounds: int = 5) -> tuple:
    c = forcelab.Controller(f"builtin:{name}")
    q = c.start_q.copy()
    wrench = np.zeros(3)
    out = np.zeros(c.dof)
    best_new, best_out = float("inf"), float("inf")
    t = 0.0
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            t += c.dt_secs
            c.step(t, q, None, wrench)
        best_new = min(best_new, (time.perf_counter() - t0) / calls * 1e6)
        t0 = time.perf_counter()
        for _ in range(calls):
            t += c.dt_secs
            c.step(t, q, None, wrench, out)
        best_out = min(best_out, (time.perf_counter() - t0) / calls * 1e6)
    assert c.status == "ok", c.status_message
    return c.dof, best_new, best_out


def run_s(name: str, binary: pathlib.Path, rounds: int = 7) -> tuple:
    py, cli, cli_loop = [], [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        forcelab.run(f"builtin:{name}")
        py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r = subprocess.run([str(binary), "run", f"builtin:{name}", "--json"], check=True, capture_output=True, text=True)
        cli.append(time.perf_counter() - t0)
        cli_loop.append(json.loads(r.stdout)["wall_s"])
    return min(py), min(cli), min(cli_loop)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", type=pathlib.Path, default=REPO / "target" / "debug" / "forcelab")
    args = ap.parse_args()
    print("| scenario | joints | Controller.step, new array (us) | with out= (us) |")
    print("|---|---|---|---|")
    for name in ["paper-crack-integral", "puma-flat-surface", "panda-crack-integral"]:
        dof, new, out = step_us(name)
        print(f"| {name} | {dof} | {new:.2f} | {out:.2f} |")
    print()
    print("| scenario | forcelab.run (s) | CLI process (s) | CLI's own loop, wall_s (s) | Python / CLI process |")
    print("|---|---|---|---|---|")
    for name in ["paper-crack-integral", "puma-flat-surface"]:
        py, cli, loop = run_s(name, args.bin)
        print(f"| {name} | {py:.4f} | {cli:.4f} | {loop:.4f} | {py / cli:.3f} |")


if __name__ == "__main__":
    main()
