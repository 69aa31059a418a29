"""ForceLab's Python Controller drives an arm that MuJoCo simulates (examples/mujoco_crack.py)
through the paper's crack wall at 1 kHz, and tracks the force as ForceLab's own runs do."""

import mujoco_crack as mc

F_D_N = 20.0


def test_the_controller_tracks_the_force_on_the_mujoco_arm():
    with_integral = mc.summary(mc.run("builtin:paper-crack-integral"))
    without = mc.summary(mc.run("builtin:paper-crack-no-integral"))
    print("MuJoCo, with the integral:", with_integral)
    print("MuJoCo, without:", without)
    # The flat wall after the crack (5-6 s, 80 kN/m): the steady error within 2 % of f_d.
    # (Its ripple, +-0.45 N, is MuJoCo's joint Coulomb friction as a stick-slip constraint;
    # it vanishes with frictionloss 0.)
    assert abs(with_integral["flat_mean_error_n"]) <= 0.02 * F_D_N
    assert with_integral["flat_max_abs_error_n"] <= 0.05 * F_D_N
    # The crack: with the integral of force error the RMS is at most a quarter of the run
    # without it (ForceLab's own runs: 0.587 N against 4.959 N over 1.5-6 s, 0.118).
    ratio = with_integral["tracking_rms_error_n"] / without["tracking_rms_error_n"]
    print(f"RMS ratio {ratio:.3f}")
    assert ratio <= 0.25
    # And the run without the integral does show the crack (the paper's Fig. 2).
    assert without["tracking_rms_error_n"] > 2.0
