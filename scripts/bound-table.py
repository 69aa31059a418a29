#!/usr/bin/env python3
"""The table of docs/integral-gain.md: for every shipped scenario with an integral bound and six
generated real-arm scenarios, the reported small-signal bound against the loop's own boundary
from long two-copy runs (`forcelab stability FILE --verify-s SECONDS --own --json`).

    python3 scripts/bound-table.py [--seconds 60] [--jobs 2] [--bin target/debug/forcelab]

Prints the Markdown table's rows (sorted by name) and, per row, the time the command took.
"""

import argparse
import concurrent.futures
import json
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
GENERATED = [(arm, task) for arm in ("panda", "puma560", "ur5e") for task in ("curved", "flat")]


def check(forcelab: str, path: pathlib.Path, name: str, seconds: float):
    start = time.monotonic()
    out = subprocess.run(
        [forcelab, "stability", str(path), "--verify-s", str(seconds), "--own", "--json"],
        capture_output=True,
        text=True,
    )
    took = time.monotonic() - start
    if out.returncode != 0:
        return name, None, took, out.stderr.strip()
    return name, json.loads(out.stdout), took, ""


def row(name: str, report: dict, took: float) -> str:
    s = report["summary"]
    c = report.get("check")
    method = s["small_signal"][0]["method"] if s["small_signal"] else "-"
    method = "probe" if method == "simulated_probe" else method
    if not c:
        return f"| {name} | {method} | - | - | - | - | - | - | {took:.0f} |"
    own = c["own"]
    ratio = f"{c['bound'] / own:.3f}" if own else "-"
    own_text = f"{own:.4f}" if own else "none found"
    yes = lambda b: "yes" if b else "no"  # noqa: E731
    above = "YES" if c["rings_down_above"] else "no"
    return (
        f"| {name} | {method} | {c['stiffness_n_per_m']:.0f}, {c['path_position_m']:.3f} | "
        f"{c['bound']:.4f} | {own_text} | {ratio} | {yes(c['rings_down_below'])} | {above} | {took:.0f} |"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--bin", default=str(ROOT / "target/debug/forcelab"))
    ap.add_argument("--only", default="", help="only the rows whose name contains this")
    args = ap.parse_args()
    cases = []
    with tempfile.TemporaryDirectory() as tmp:
        for arm, task in GENERATED:
            out = pathlib.Path(tmp) / f"{arm}-{task}.toml"
            made = subprocess.run(
                [args.bin, "scenario", "new", "--urdf", str(ROOT / f"assets/{arm}.urdf"), "--task", task, "--out", str(out)],
                capture_output=True,
                text=True,
            )
            if made.returncode != 0:
                print(f"scenario new {arm} {task} failed: {made.stderr.strip()}", file=sys.stderr)
                return 1
            cases.append((f"generated: {arm} {task}", out))
        for path in sorted((ROOT / "assets/scenarios").glob("*.toml")):
            if path.stem.startswith("conventional"):
                continue  # no gamma to bound
            cases.append((path.stem, path))
        cases = [c for c in cases if args.only in c[0]]
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            done = list(pool.map(lambda c: check(args.bin, c[1], c[0], args.seconds), cases))
    failed = 0
    for name, report, took, err in sorted(done, key=lambda d: d[0]):
        if report is None:
            print(f"| {name} | failed: {err} |")
            failed += 1
        else:
            print(row(name, report, took))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
