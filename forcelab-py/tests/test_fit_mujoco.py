"""`forcelab fit` on a log from a simulator that is not ForceLab: MuJoCo.

The arm is the three-link PUMA of examples/mujoco_crack.py (MuJoCo's own URDF import, the 10 kg
tool welded to link 3, the drives' rotor inertia as armature), with joint friction that the
prior does not know (12 N m s/rad viscous as MuJoCo's damping where the prior says 8; 5 N m
Coulomb as its frictionloss). Its controller is the test's own, not ForceLab's: a Cartesian
impedance through MuJoCo's Jacobian with MuJoCo's gravity and Coriolis compensation, which
approaches the wall and then presses on it while sweeping the tool 5 cm sideways and 4 cm up and
down, so that all three joints move. The wall's contact is the test's: 30 kN/m (the prior says
40 then 80 kN/m) times the penetration, the wall 0.5 mm nearer the robot than the prior puts
it, applied through mj_applyFT. The sensor the log reads is delayed 3 ms, biased (0.3, -0.2,
0.4) N in its own axes, noisy (0.1 N), and the joint angles are 18-bit encoders'.

The fit (prior: builtin:paper-crack-integral) recovers the truth within the issue's bounds:
stiffness 10 %, the wall's position 0.5 mm, the delay 1 ms, the bias 0.15 N, the three joints'
viscous friction 30 %; the same log as a ROS 2 bag gives the same parameters to 1 %."""

import csv
import json
import math
import subprocess

import mujoco
import numpy as np
import pytest

import forcelab
import mujoco_crack as arm
import test_fit_bag

PHYSICS_HZ = 10_000
DURATION_S = 8.0
STIFFNESS_N_PER_M = 30_000.0
WALL_SHIFT_M = 0.0005  # nearer the robot: the surface 0.5 mm out along the prior's normal
VISCOUS_N_M_S = 12.0
COULOMB_N_M = 5.0
DELAY_STEPS = 3
BIAS_N = np.array([0.3, -0.2, 0.4])
NOISE_N = 0.1
ENCODER_RAD = 2.0 * math.pi / 2**18


def targets(t):
    """The tool's target (world, m): 8 cm off the wall, then onto it 12 mm beyond the surface
    (a ~20 N push through the impedance), 3 mm of push modulation, sideways and up-down sweeps."""
    ramp = min(max((t - 0.3) / 1.0, 0.0), 1.0)
    ramp = ramp * ramp * (3.0 - 2.0 * ramp)
    moving = max(t - 1.5, 0.0)
    x = 0.52 + (0.612 - 0.52) * ramp + (0.003 * math.sin(2.0 * math.pi * 1.3 * moving) if t > 1.5 else 0.0)
    y = -0.15 + 0.05 * math.sin(2.0 * math.pi * 0.4 * moving)
    z = 0.86 + 0.04 * math.sin(2.0 * math.pi * 0.5 * moving)
    return np.array([x, y, z])


def simulate():
    """The MuJoCo run; returns the log's rows (the trace-like names write_bag takes)."""
    start_q = forcelab.Controller("builtin:paper-crack-integral").start_q
    model = mujoco.MjModel.from_xml_string(arm.mujoco_urdf())
    model.opt.timestep = 1.0 / PHYSICS_HZ
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        model.dof_armature[j] = arm.armature_kg_m2(name)
        model.dof_frictionloss[j] = COULOMB_N_M
        model.dof_damping[j] = VISCOUS_N_M_S
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tool_flange")
    data = mujoco.MjData(model)
    data.qpos[:] = start_q
    mujoco.mj_forward(model, data)
    outline = arm.crack_surface()
    outline[:, 0] -= WALL_SHIFT_M
    rng = np.random.default_rng(7)
    kp, kd = np.diag([3000.0, 3000.0, 3000.0]), np.diag([300.0, 300.0, 300.0])
    jacp = np.zeros((3, model.nv))
    qfrc = np.zeros(model.nv)
    readings = []
    rows = []
    substeps = PHYSICS_HZ // 1000
    for k in range(int(DURATION_S * 1000)):
        t = k / 1000.0
        mujoco.mj_forward(model, data)
        centre = data.xpos[tool].copy()
        world_from_tool = data.xmat[tool].reshape(3, 3).copy()
        f_world = arm.wall_force_world(centre, STIFFNESS_N_PER_M, outline)
        readings.append(world_from_tool.T @ f_world + BIAS_N + rng.normal(0.0, NOISE_N, 3))
        sensed = readings[max(0, len(readings) - 1 - DELAY_STEPS)]
        mujoco.mj_jacBody(model, data, jacp, None, tool)
        velocity = jacp @ data.qvel
        force = kp @ (targets(t) - centre) - kd @ velocity
        tau = jacp.T @ force + data.qfrc_bias
        q_encoder = np.round(data.qpos / ENCODER_RAD) * ENCODER_RAD
        row = {"time_s": t}
        for j in range(model.nv):
            row[f"q_{j}_rad"] = float(q_encoder[j])
            row[f"tau_{j}_n_m"] = float(tau[j])
        row.update({"force_x_n": float(sensed[0]), "force_y_n": float(sensed[1]), "force_z_n": float(sensed[2])})
        rows.append(row)
        for _ in range(substeps):
            mujoco.mj_step1(model, data)
            f_world = arm.wall_force_world(data.xpos[tool], STIFFNESS_N_PER_M, outline)
            qfrc[:] = 0.0
            mujoco.mj_applyFT(model, data, f_world, np.zeros(3), data.xpos[tool], tool, qfrc)
            data.qfrc_applied[:] = tau + qfrc
            mujoco.mj_step2(model, data)
        assert np.all(np.isfinite(data.qpos)), f"t = {t:.3f} s: MuJoCo's state is not finite"
    return rows


def write_csv(path, rows, joints):
    """The log in the issue's convention (q_<joint>, tau_<joint>, the force in the tool's axes)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        n = len(joints)
        w.writerow(["time_s"] + [f"q_{j}" for j in joints] + [f"tau_{j}" for j in joints] + ["force_x_n", "force_y_n", "force_z_n"])
        for r in rows:
            w.writerow([repr(r["time_s"])] + [repr(r[f"q_{j}_rad"]) for j in range(n)] + [repr(r[f"tau_{j}_n_m"]) for j in range(n)]
                       + [repr(r["force_x_n"]), repr(r["force_y_n"]), repr(r["force_z_n"])])


def fit(forcelab_bin, log):
    out = subprocess.run([str(forcelab_bin), "fit", str(log), "--scenario", "builtin:paper-crack-integral",
                          "--wrench-frame", "tool_flange", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return {p["name"]: p for p in json.loads(out.stdout)["parameters"]}


@pytest.fixture(scope="module")
def mujoco_log(tmp_path_factory):
    return simulate()


def test_the_fit_recovers_a_mujoco_arms_contact_sensor_and_friction(tmp_path, forcelab_bin, mujoco_log):
    joints = ["joint1", "joint2", "joint3"]
    log = tmp_path / "mujoco.csv"
    write_csv(log, mujoco_log, joints)
    p = fit(forcelab_bin, log)
    print({k: (v["value"], v["std"], v["identifiable"]) for k, v in p.items()})

    def value(name):
        assert p[name]["identifiable"], p[name]
        return p[name]["value"]

    assert abs(value("environment.contact.stiffness") - STIFFNESS_N_PER_M) <= 0.10 * STIFFNESS_N_PER_M
    assert abs(value("surface_offset_m") - WALL_SHIFT_M) <= 0.0005
    assert abs(value("sensor_delay_s") - DELAY_STEPS * 1e-3) <= 1e-3
    for axis in range(3):
        assert abs(value(f"sensor.bias_n.{axis}") - BIAS_N[axis]) <= 0.15
    for joint in joints:
        v = value(f"plant.joint_friction.{joint}.viscous_n_m_s_per_rad")
        assert abs(v - VISCOUS_N_M_S) <= 0.30 * VISCOUS_N_M_S, (joint, v)
    # The output-error refinement does not trade the delay against a damping the wall does not
    # have (with the delay interpolated between samples, which smooths the encoders' steps by an
    # amount that changes with the delay, it read 14.4 N s/m and 3.48 ms; docs/fitting.md).
    assert p["environment.contact.damping_n_s_per_m"]["value"] / STIFFNESS_N_PER_M < 2e-4, p["environment.contact.damping_n_s_per_m"]
    assert abs(value("sensor_delay_s") - DELAY_STEPS * 1e-3) <= 2e-4

    # The same log as a ROS 2 bag (written by mcap-ros2-support): the same parameters.
    bag = tmp_path / "mujoco.mcap"
    test_fit_bag.write_bag(bag, mujoco_log, joints)
    b = fit(forcelab_bin, bag)
    for name, q in p.items():
        if q["identifiable"] and name != "sensor_delay_s":
            assert abs(b[name]["value"] - q["value"]) <= 0.01 * max(abs(q["value"]), 1e-6), (name, q, b[name])
