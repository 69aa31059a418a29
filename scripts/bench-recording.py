#!/usr/bin/env python3
"""What `--rrd` adds to a run's wall time (BENCHMARKS.md, "Rerun recording overhead").

Runs `forcelab run SCENARIO --json` without and with `--rrd` in alternating pairs (the order
flips every pair) and reports medians: the whole process's wall time, the simulation loop
(`wall_s`) and the time spent finishing the recording (`recording_finish_s`), and the median of
the paired differences in process wall time. Pairs, medians and alternation because this shared
2-core machine's timings drift by tens of percent from minute to minute.

Usage: scripts/bench-recording.py FORCELAB_BINARY SCENARIO [PAIRS] [--outputs] [-- EXTRA RUN OPTIONS]
e.g.   scripts/bench-recording.py target/release/forcelab builtin:paper-crack-integral 60

--outputs: both variants also write the CSV and the plot (a run as a user makes it; the recording
is completed while those are written). EXTRA RUN OPTIONS go to the variant with --rrd only.
"""
import json
import statistics as st
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    args = sys.argv[1:]
    extra = []
    if "--" in args:
        extra = args[args.index("--") + 1 :]
        args = args[: args.index("--")]
    if len(args) < 2:
        sys.exit(__doc__)
    outputs = "--outputs" in args
    args = [a for a in args if a != "--outputs"]
    binary, scenario = args[0], args[1]
    pairs = int(args[2]) if len(args) > 2 else 40
    scratch = Path(tempfile.mkdtemp())
    rrd = scratch / "bench.rrd"
    common = ["--csv", str(scratch / "trace.csv"), "--plot", str(scratch / "plot.png")] if outputs else []
    variants = {"without": common, "with": [*common, "--rrd", str(rrd), *extra]}
    samples = {k: {"process": [], "loop": [], "finish": []} for k in variants}
    diffs = []
    warmup = 3
    for i in range(pairs + warmup):
        order = list(variants.items())
        if i % 2:
            order.reverse()
        row = {}
        for name, opts in order:
            t = time.perf_counter()
            out = subprocess.run(
                [binary, "run", scenario, "--json", *opts], capture_output=True, text=True, check=True
            ).stdout
            wall_ms = (time.perf_counter() - t) * 1e3
            report = json.loads(out)
            row[name] = (wall_ms, report["wall_s"] * 1e3, (report["recording_finish_s"] or 0.0) * 1e3)
        if i < warmup:
            continue
        for name, (p, l, f) in row.items():
            samples[name]["process"].append(p)
            samples[name]["loop"].append(l)
            samples[name]["finish"].append(f)
        diffs.append(row["with"][0] - row["without"][0])
    for name, s in samples.items():
        print(
            f"{name:7s} --rrd: process {st.median(s['process']):6.1f} ms, loop {st.median(s['loop']):6.1f} ms, "
            f"finishing the recording {st.median(s['finish']):5.2f} ms (medians of {pairs})"
        )
    base = st.median(samples["without"]["process"])
    d = st.median(diffs)
    print(f"recording adds {d:+.2f} ms = {100 * d / base:+.1f} % (median of {pairs} paired differences); file {rrd.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
