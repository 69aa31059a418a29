"""Long calls release the GIL and stop on Ctrl-C."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import forcelab


def long_scenario():
    s = forcelab.Scenario.load("builtin:sweep-flat-wall")
    s.set("duration_s", 200.0)
    return s


def test_a_run_releases_the_gil():
    s = long_scenario()
    errors = []

    def work():
        try:
            forcelab.run(s)
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    thread = threading.Thread(target=work, daemon=True)
    thread.start()
    time.sleep(0.2)
    # While the run is in Rust, this thread runs Python code: count what it gets done.
    count, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 0.3:
        count += 1
    assert thread.is_alive(), "the run should still be going"
    assert count > 10_000, f"only {count} loop turns in 0.3 s: the GIL was held"
    thread.join()
    assert not errors, errors


def test_ctrl_c_stops_a_long_run_with_keyboard_interrupt():
    code = textwrap.dedent(
        """
        import sys, time, forcelab
        s = forcelab.Scenario.load("builtin:sweep-flat-wall")
        s.set("duration_s", 500.0)
        print("started", flush=True)
        t0 = time.perf_counter()
        try:
            forcelab.run(s)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print(f"interrupted after {time.perf_counter() - t0:.2f} s", flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    t0 = time.perf_counter()
    os.kill(p.pid, signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    assert out.startswith("interrupted after"), out
    assert time.perf_counter() - t0 < 5.0


def test_ctrl_c_stops_a_sweep():
    code = textwrap.dedent(
        """
        import forcelab
        s = forcelab.Scenario.load("builtin:sweep-flat-wall")
        s.set("duration_s", 300.0)
        print("started", flush=True)
        try:
            forcelab.sweep(s, {"controller.gamma": [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45]}, jobs=2)
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    os.kill(p.pid, signal.SIGINT)
    out, _ = p.communicate(timeout=120)
    assert out.strip() == "interrupted", out
