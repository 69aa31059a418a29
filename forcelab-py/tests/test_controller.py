"""forcelab.Controller: the simulator's trace from a Python loop around ForceLab's plant, the
faults a robot's loop can hand it, and its state."""

import math

import numpy as np
import pytest

import forcelab


def closed_loop(scenario):
    plant = forcelab.Plant(scenario)
    controller = forcelab.Controller(scenario)
    steps = 0
    while not plant.finished:
        t, q, wrench = plant.sense()
        controller.step(t, q, None, wrench)
        assert controller.status == "ok", (t, controller.status_message)
        plant.actuate(controller)
        steps += 1
    return plant.trace(), steps


@pytest.mark.parametrize("name", ["paper-crack-integral", "puma-flat-surface"])
def test_the_python_controller_around_the_plant_gives_the_simulators_trace(name):
    s = forcelab.Scenario.load(f"builtin:{name}")
    own = forcelab.run(s)
    native, steps = closed_loop(s)
    trace = forcelab.Trace(native)
    assert steps == len(own) > 5000
    for column in own.names:
        # The same code with the same numbers: equal to the bit (the issue asks 1e-12).
        np.testing.assert_array_equal(trace[column], own[column], err_msg=column)


def crack_controller(**kw):
    return forcelab.Controller("builtin:paper-crack-integral", **kw)


def test_bad_input_gives_the_safe_output_and_a_status_never_an_exception():
    c = crack_controller()
    q0 = c.start_q
    hold = c.torques.copy()
    assert c.step(0.0, q0[:2], None, np.zeros(3)).tolist() == hold.tolist()
    assert c.status == "wrong_length"
    assert "length" in c.status_message
    nan = q0.copy()
    nan[1] = math.nan
    c.step(0.0, nan, None, [0.0, 0.0, 0.0])
    assert c.status == "not_finite"
    c.step(0.0, q0, None, [0.0, 0.0, 0.0, 1.0])
    assert c.status == "wrong_length"
    assert c.faults == 3
    tau = c.step(10.0, q0, None, np.zeros(6))
    assert c.status == "ok"
    c.step(10.0 + 2 * c.dt_secs, q0, None, np.zeros(3))
    assert c.status == "rate_off"
    np.testing.assert_array_equal(c.torques, tau)
    c.step(10.0 + c.dt_secs, q0, [0.0, 0.0, 0.0], np.zeros(3))
    assert c.status == "ok"
    zero = crack_controller(on_fault="zero")
    assert zero.step(0.0, q0, None, [math.inf, 0, 0]).tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="on_fault"):
        crack_controller(on_fault="explode")
    with pytest.raises(ValueError, match="period_tolerance"):
        crack_controller(period_tolerance=2.0)


def test_out_lists_strided_views_and_state():
    c = crack_controller()
    q0 = c.start_q
    out = np.zeros(3)
    returned = c.step(0.0, q0, None, np.zeros(3), out)
    assert returned is out
    np.testing.assert_array_equal(out, c.torques)
    with pytest.raises(ValueError, match="3 elements"):
        c.step(0.001, q0, None, np.zeros(3), np.zeros(4))
    # A list and a strided view give what the array gives.
    a = crack_controller()
    b = crack_controller()
    wide = np.zeros((3, 2))
    wide[:, 0] = q0
    ta = a.step(0.0, list(q0), None, [0.0, 0.0, 25.0])
    tb = b.step(0.0, wide[:, 0], None, np.array([0.0, 0.0, 25.0]))
    np.testing.assert_array_equal(ta, tb)
    # A force on the tool: in contact once the (filtered) force passes the detector's threshold.
    for k in range(1, 50):
        a.step(k * a.dt_secs, q0, None, [25.0, 0.0, 0.0])
    assert a.in_contact and a.force_n > 1.0
    assert a.integral_n != 0.0
    assert a.w_hat.shape == (3,)
    a.reset()
    assert not a.in_contact and a.integral_n == 0.0
    a.set_force_desired(15.0)
    with pytest.raises(ValueError, match="set_force_desired"):
        a.set_force_desired(-1.0)
    with pytest.raises(ValueError, match="reset"):
        a.reset([0.0])
    assert repr(a).startswith("Controller(dof=3")


def test_a_controller_from_a_tuned_toml_with_the_robots_urdf(repo, tmp_path):
    text = (repo / "assets" / "scenarios" / "paper-crack-integral.toml").read_text()
    tuned = tmp_path / "tuned.toml"
    tuned.write_text(text.replace('urdf = "builtin:puma560"', 'urdf = "elsewhere/missing.urdf"'))
    with pytest.raises(forcelab.ForceLabError, match="missing.urdf"):
        forcelab.Controller(tuned)
    c = forcelab.Controller(tuned, urdf=repo / "assets" / "puma560.urdf")
    reference = crack_controller()
    np.testing.assert_array_equal(c.start_q, reference.start_q)
    np.testing.assert_array_equal(
        c.step(0.0, c.start_q, None, np.zeros(3)), reference.step(0.0, c.start_q, None, np.zeros(3))
    )
