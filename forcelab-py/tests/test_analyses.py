"""forcelab.sweep, forcelab.stability and forcelab.tune against the CLI's own commands."""

import csv
import json
import subprocess

import numpy as np
import pytest

import forcelab


def test_sweep_gives_the_clis_rows_whatever_the_threads(tmp_path, forcelab_bin):
    grid = {"controller.gamma": [0.0, 0.2, 0.4], "environment.stiffness": [20000.0, 60000.0]}
    one = forcelab.sweep("builtin:sweep-flat-wall", grid, jobs=1)
    two = forcelab.sweep("builtin:sweep-flat-wall", grid, jobs=2)
    out = tmp_path / "sweep.csv"
    subprocess.run(
        [str(forcelab_bin), "sweep", "builtin:sweep-flat-wall",
         "--grid", "controller.gamma=0:0.4:0.2", "--grid", "environment.stiffness=20000:60000:40000",
         "--out", str(out), "--jobs", "2"],
        check=True, capture_output=True,
    )
    with open(out, newline="") as f:
        cli = list(csv.DictReader(f))
    assert len(cli) == len(one["index"]) == 6
    assert one["index"].tolist() == list(range(6))
    assert one["status"] == two["status"] == [r["status"] for r in cli]
    for column in ["controller.gamma", "environment.stiffness", "rms_error_moving_n", "impact_peak_n", "steady_state_error_n"]:
        np.testing.assert_array_equal(one[column], two[column], err_msg=column)
        expected = np.array([float(r[column]) if r[column] else np.nan for r in cli])
        np.testing.assert_array_equal(one[column], expected, err_msg=column)
    assert one["controller.gamma"].tolist() == [0.0, 0.0, 0.2, 0.2, 0.4, 0.4]


def test_sweep_with_a_scenario_parameter_and_a_refused_point():
    s = forcelab.Scenario.load("builtin:sweep-flat-wall")
    s.set("task.force_desired_n", 30.0)
    r = forcelab.sweep(s, {"controller.gamma": [0.1, -1.0]})
    assert r["status"] == ["stable", "invalid"]
    assert "gamma" in r["message"][1]
    assert np.isnan(r["rms_error_moving_n"][1])
    plain = forcelab.sweep("builtin:sweep-flat-wall", {"controller.gamma": [0.1]})
    assert plain["impact_peak_n"][0] != r["impact_peak_n"][0], "the scenario's f_d reached the sweep"
    with pytest.raises(forcelab.ForceLabError, match="controller.nope"):
        forcelab.sweep("builtin:sweep-flat-wall", {"controller.nope": [1.0]})
    with pytest.raises(ValueError, match="at least one"):
        forcelab.sweep("builtin:sweep-flat-wall", {})


def test_stability_is_the_clis_json(forcelab_bin):
    s = forcelab.Scenario.load("builtin:sweep-flat-wall")
    s.set("controller.gamma", 0.2)
    ours = forcelab.stability(s)
    cli = json.loads(subprocess.run(
        [str(forcelab_bin), "stability", "builtin:sweep-flat-wall", "--set", "controller.gamma=0.2", "--json"],
        check=True, capture_output=True, text=True,
    ).stdout)
    assert ours == cli["summary"]
    assert ours["gamma"] == 0.2
    assert ours["gamma_bound"] is not None


def test_tune_never_reports_an_unacceptable_point_and_judges_the_scenarios_own():
    r = forcelab.tune(
        "builtin:sweep-flat-wall",
        {"controller.gamma": (0.05, 0.5), "controller.gains.force.b": (100.0, 1000.0, "log")},
        method="nelder-mead",
        max_points=8,
        jobs=2,
    )
    assert r["points"] == len(r["records"]) >= 2
    assert set(r["own"]["values"]) == {"controller.gamma", "controller.gains.force.b"}
    assert r["best"] is not None and r["best"]["acceptable"]
    acceptable = [x["objective"] for x in r["records"] if x["acceptable"]]
    assert r["best"]["objective"] == min(acceptable)
    # The own values are the first candidate; an 8-point budget is too small to converge.
    assert r["records"][0]["values"] == r["own"]["values"]
    assert r["best"]["objective"] <= r["own"]["objective"]
    assert r["converged"] is False and r["ending"].startswith("NOT converged: stopped at the budget of 8 points")
    s = forcelab.Scenario.load("builtin:sweep-flat-wall")
    for name, value in r["best"]["values"].items():
        s.set(name, value)
    assert forcelab.run(s).metrics["rms_error_moving_n"] == pytest.approx(r["best"]["objective"], rel=1e-12)
    with pytest.raises(forcelab.ForceLabError, match="controller.gamma=1.0:0.0: LOW must be below HIGH"):
        forcelab.tune("builtin:sweep-flat-wall", {"controller.gamma": (1.0, 0.0)})
