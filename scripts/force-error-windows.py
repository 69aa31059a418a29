#!/usr/bin/env python3
"""The largest force error of a run's trace CSV (`forcelab run S --csv t.csv`) after 3 s, and in
three windows: 1 s from the path's start, the motion between, 1.5 s from the path's stop; in %
of f_d, signed (measured minus desired). Usage: force-error-windows.py TRACE.csv [LABEL]."""
import csv
import sys

rows = list(csv.DictReader(open(sys.argv[1])))
label = sys.argv[2] if len(sys.argv) > 2 else sys.argv[1]
t = [float(r["time_s"]) for r in rows]
e = [float(r["force_n"]) - float(r["force_desired_n"]) for r in rows]
f_d = float(rows[0]["force_desired_n"])
path = [float(r["path_desired_m"]) for r in rows]
moving = [j for j in range(1, len(t)) if path[j] != path[j - 1]]
if not moving:
    sys.exit(f"{sys.argv[1]}: the path never moves")
start, stop = t[moving[0]], t[moving[-1]]


def worst(lo, hi):
    window = [j for j in range(len(t)) if lo <= t[j] < hi]
    k = max(window, key=lambda j: abs(e[j]))
    return 100.0 * e[k] / f_d, t[k]


after3 = worst(3.0, float("inf"))
print(
    f"{label}: after 3 s {abs(after3[0]):.1f} % at {after3[1]:.3f} s | start {worst(start - 0.01, start + 1)[0]:+.1f} % "
    f"| moving {worst(start + 1, stop - 0.01)[0]:+.1f} % | stop {worst(stop - 0.01, stop + 1.5)[0]:+.1f} %"
)
