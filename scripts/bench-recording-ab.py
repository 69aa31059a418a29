#!/usr/bin/env python3
"""The recording overhead of two forcelab binaries, A and B, measured in the same rounds.

Each round runs A and B (their order alternating), each without and with `--rrd` (that order
alternating too), so both see the same drift of this shared machine. Reports per binary the median
of the paired differences in process wall time, the median baseline, and the median wait for the
recording after the run (`recording_finish_s`).

Usage: scripts/bench-recording-ab.py BINARY_A BINARY_B SCENARIO ROUNDS
e.g.   scripts/bench-recording-ab.py /tmp/forcelab-old target/release/forcelab builtin:paper-crack-integral 150
"""
import json
import statistics as st
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def wall_ms(binary, scenario, opts):
    """Process wall time (ms) and the report's wait for the recording (ms)."""
    t = time.perf_counter()
    out = subprocess.run([binary, "run", scenario, "--json", *opts], capture_output=True, text=True, check=True).stdout
    return (time.perf_counter() - t) * 1e3, (json.loads(out)["recording_finish_s"] or 0.0) * 1e3


def main() -> None:
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    a, b, scenario, rounds = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    rrd = Path(tempfile.mkdtemp()) / "ab.rrd"
    res = {k: {"diff": [], "base": [], "wait": []} for k in ("A", "B")}
    warmup = 2
    for i in range(rounds + warmup):
        order = [("A", a), ("B", b)] if i % 2 == 0 else [("B", b), ("A", a)]
        for name, binary in order:
            variants = [("without", []), ("with", ["--rrd", str(rrd)])]
            if (i // 2) % 2:
                variants.reverse()
            row = {v: wall_ms(binary, scenario, opts) for v, opts in variants}
            if i >= warmup:
                res[name]["diff"].append(row["with"][0] - row["without"][0])
                res[name]["base"].append(row["without"][0])
                res[name]["wait"].append(row["with"][1])
    for name, r in res.items():
        d, base = st.median(r["diff"]), st.median(r["base"])
        print(
            f"{name}: recording adds {d:+.2f} ms = {100 * d / base:+.1f} % of {base:.1f} ms, "
            f"waited {st.median(r['wait']):.2f} ms after the run (medians of {rounds})"
        )


if __name__ == "__main__":
    main()
