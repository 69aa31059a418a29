"""Scenario.load / set and forcelab.run against the CLI: the same trace, to the bit."""

import csv
import subprocess

import numpy as np
import pytest

import forcelab


def test_builtins_load_and_name_their_joints():
    names = forcelab.Scenario.builtins()
    assert "paper-crack-integral" in names and len(names) >= 20
    s = forcelab.Scenario.load("builtin:paper-crack-integral")
    assert s.name == "paper-crack-integral"
    assert s.source == "builtin:paper-crack-integral"
    assert s.duration_s == 6.0
    assert s.joint_names == ["joint1", "joint2", "joint3"]
    assert "[controller]" in s.text


def test_a_file_loads_and_bad_sources_are_refused_by_name(repo, tmp_path):
    s = forcelab.Scenario.load(repo / "assets" / "scenarios" / "sweep-flat-wall.toml")
    assert s.name == "sweep-flat-wall"
    with pytest.raises(forcelab.ForceLabError, match="no built-in scenario 'nope'"):
        forcelab.Scenario.load("builtin:nope")
    with pytest.raises(forcelab.ForceLabError, match="missing.toml: cannot read"):
        forcelab.Scenario.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text((repo / "assets" / "scenarios" / "sweep-flat-wall.toml").read_text().replace(
        "duration_s = 1.5", "duration_s = -1.0"))
    with pytest.raises(forcelab.ForceLabError, match=r"bad.toml:\d+:\d+: duration_s"):
        forcelab.Scenario.load(bad)


def test_set_checks_names_and_values_at_once():
    s = forcelab.Scenario.load("builtin:sweep-flat-wall")
    s.set("controller.gamma", 0.2)
    s.set("controller.gamma", 0.25)
    s.set("controller.control_rate_hz", 500.0)
    assert s.overrides == [("controller.gamma", 0.25), ("controller.control_rate_hz", 500.0)]
    with pytest.raises(forcelab.ForceLabError, match="controller.gamma"):
        s.set("controller.gamma", -1.0)
    with pytest.raises(forcelab.ForceLabError, match="controller.no_such_thing"):
        s.set("controller.no_such_thing", 1.0)
    assert s.overrides == [("controller.gamma", 0.25), ("controller.control_rate_hz", 500.0)], "a refused set changes nothing"
    c = s.copy()
    c.set("task.force_desired_n", 30.0)
    assert len(s.overrides) == 2 and len(c.overrides) == 3


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[i]) for r in body]) for i, name in enumerate(header)}


@pytest.mark.parametrize(
    "name,sets",
    [
        ("paper-crack-integral", []),
        ("puma-flat-surface", [("controller.gamma", 0.05), ("controller.control_rate_hz", 500.0)]),
    ],
)
def test_run_gives_the_clis_trace_bit_for_bit(tmp_path, forcelab_bin, name, sets):
    s = forcelab.Scenario.load(f"builtin:{name}")
    for n, v in sets:
        s.set(n, v)
    trace = forcelab.run(s)
    out = tmp_path / "run.csv"
    args = [str(forcelab_bin), "run", f"builtin:{name}", "--csv", str(out)]
    for n, v in sets:
        args += ["--set", f"{n}={v!r}"]
    subprocess.run(args, check=True, capture_output=True)
    cli = read_csv(out)
    assert trace.names == list(cli)
    for column in cli:
        assert trace[column].dtype == np.float64
        np.testing.assert_array_equal(trace[column], cli[column], err_msg=column)
    assert len(trace) == len(cli["time_s"]) > 1000
    assert trace.error is None
    assert trace.joint("tau").shape == (len(trace), trace.dof)
    assert trace.metrics["rms_error_moving_n"] > 0.0


def test_a_diverging_run_raises_or_returns_what_it_simulated():
    s = forcelab.Scenario.load("builtin:sweep-flat-wall")
    s.set("controller.gamma", 20.2)
    s.set("simulation.runaway_force_n", 100.0)
    with pytest.raises(forcelab.SimulationError, match="runaway contact force"):
        forcelab.run(s)
    trace = forcelab.run(s, check=False)
    assert trace.error is not None and "runaway contact force" in trace.error
    assert 0 < len(trace) < 1000
    with pytest.raises(KeyError, match="no trace column \"nope\""):
        trace["nope"]
