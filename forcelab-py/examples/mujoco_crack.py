"""ForceLab's controller drives an arm that MuJoCo simulates, along the paper's crack wall.

The arm is the PUMA 560 of assets/puma560.urdf, loaded by MuJoCo's own URDF importer with the
wrist joints fixed (the paper's three-link arm), the 10 kg tool on link 3, the drives' rotor
inertia (MuJoCo's armature, G^2 Jm from the URDF's drive data) and the paper's joint friction
(5 N m Coulomb as MuJoCo's frictionloss, 8 N m s/rad viscous as its damping). MuJoCo integrates
the arm at 10 kHz; ForceLab's ``forcelab.Controller`` runs at 1 kHz on what a robot would give
it: the joint angles and the wrist sensor's force in the tool link's axes. Nothing of
ForceLab's plant is used.

The wall is the paper's environment, a pure stiffness in N/m (40 kN/m, 80 kN/m from 3 s) over
the wall plane x = 0.60 m with a triangular crack 0.02 m deep and 0.10 m wide centred at
z = 0.75 m: the force on the ball tip, k times its penetration along the surface normal, is
applied to the arm through MuJoCo (mj_applyFT). MuJoCo's own soft contact is specified in
acceleration units (solref), not N/m, so the wall's stiffness would depend on the arm's
effective mass; the paper's law is used instead.

Run it: ``python forcelab-py/examples/mujoco_crack.py`` (prints the force tracking of the runs
with and without the integral of force error); forcelab-py/tests/test_mujoco.py checks it.
"""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

import forcelab

REPO = pathlib.Path(__file__).resolve().parents[2]
URDF = REPO / "assets" / "puma560.urdf"
FORCELAB_NS = "urn:forcelab:urdf-extensions:1"

# The scenario's wall (assets/scenarios/paper-crack-integral.toml, [environment]).
WALL_X_M = 0.60
CRACK_CENTRE_Z_M = 0.75
CRACK_HALF_WIDTH_M = 0.05
CRACK_DEPTH_M = 0.02
TOOL_RADIUS_M = 0.005
# The scenario's plant: the tool on link 3 and the joint friction.
PAYLOAD_KG = 10.0
PAYLOAD_COM_M = (0.0203, 0.4318, 0.15005)
COULOMB_N_M = 5.0
VISCOUS_N_M_S = 8.0
PHYSICS_HZ = 10_000


def stiffness_n_per_m(t_s: float) -> float:
    """The paper's eq. 26: 40 kN/m, then 80 kN/m from 3 s."""
    return 40_000.0 if t_s < 3.0 else 80_000.0


def mujoco_urdf() -> str:
    """The PUMA's URDF as MuJoCo should read it: wrist joints fixed at 0 (the scenario locks
    them there), the payload as a welded body, MuJoCo's compiler options."""
    ET.register_namespace("forcelab", FORCELAB_NS)
    root = ET.parse(URDF).getroot()
    for joint in root.findall("joint"):
        if joint.get("name") in ("joint4", "joint5", "joint6"):
            joint.set("type", "fixed")
    payload = ET.SubElement(root, "link", name="payload")
    inertial = ET.SubElement(payload, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=str(PAYLOAD_KG))
    ET.SubElement(inertial, "inertia", ixx="1e-4", ixy="0", ixz="0", iyy="1e-4", iyz="0", izz="1e-4")
    weld = ET.SubElement(root, "joint", name="payload_weld", type="fixed")
    ET.SubElement(weld, "parent", link="link3")
    ET.SubElement(weld, "child", link="payload")
    ET.SubElement(weld, "origin", xyz=" ".join(map(str, PAYLOAD_COM_M)), rpy="0 0 0")
    # MuJoCo's URDF importer: keep every link a body (the tool flange is where the sensor is),
    # no visuals, and link 3's toolbox inertia (which breaks the triangle inequality) balanced.
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", discardvisual="true", fusestatic="false", balanceinertia="true")
    return ET.tostring(root, encoding="unicode")


def armature_kg_m2(joint: str) -> float:
    """The drive's rotor inertia seen at the joint, G^2 Jm, from the URDF's drive data."""
    root = ET.parse(URDF).getroot()
    for d in root.iter(f"{{{FORCELAB_NS}}}drive"):
        if d.get("joint") == joint:
            return float(d.get("gear_ratio")) ** 2 * float(d.get("motor_inertia"))
    raise ValueError(f"{URDF}: no drive data for {joint}")


def crack_surface():
    """The wall's outline in the (x, z) plane, top to bottom: material at larger x."""
    top, bottom = CRACK_CENTRE_Z_M + CRACK_HALF_WIDTH_M, CRACK_CENTRE_Z_M - CRACK_HALF_WIDTH_M
    return np.array(
        [
            [WALL_X_M, 10.0],
            [WALL_X_M, top],
            [WALL_X_M + CRACK_DEPTH_M, CRACK_CENTRE_Z_M],
            [WALL_X_M, bottom],
            [WALL_X_M, -10.0],
        ]
    )


def wall_force_world(centre: np.ndarray, k_n_per_m: float, outline: np.ndarray) -> np.ndarray:
    """The force of the wall on the ball tip (centre in world, m): k times the penetration
    along the normal of the nearest point of the outline (the wall is uniform along y)."""
    p = np.array([centre[0], centre[2]])
    best = None
    for a, b in zip(outline[:-1], outline[1:]):
        ab = b - a
        s = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
        closest = a + s * ab
        d = np.linalg.norm(p - closest)
        if best is None or d < best[0]:
            best = (d, closest, a, b)
    d, closest, a, b = best
    # Inside the material: to the right of the outline walked top to bottom (+x side).
    ab = b - a
    cross = ab[0] * (p - a)[1] - ab[1] * (p - a)[0]
    inside = cross > 0.0
    if d < 1e-12:
        normal = np.array([-ab[1], ab[0]]) / np.linalg.norm(ab)
        normal = -normal if normal[0] > 0 else normal
    else:
        normal = (p - closest) / d
        if inside:
            normal = -normal
    penetration = TOOL_RADIUS_M + d if inside else TOOL_RADIUS_M - d
    if penetration <= 0.0:
        return np.zeros(3)
    f = k_n_per_m * penetration * normal
    return np.array([f[0], 0.0, f[1]])


@dataclass
class Run:
    """One run's samples at the control rate."""

    time_s: np.ndarray
    force_n: np.ndarray
    tip_z_m: np.ndarray
    force_desired_n: float
    integral_n: np.ndarray


def run(scenario: str = "builtin:paper-crack-integral", gamma: float | None = None) -> Run:
    """ForceLab's controller for `scenario` driving the MuJoCo arm through the scenario's
    duration; `gamma` overrides the integral gain."""
    s = forcelab.Scenario.load(scenario)
    if gamma is not None:
        s.set("controller.gamma", gamma)
    controller = forcelab.Controller(s)
    model = mujoco.MjModel.from_xml_string(mujoco_urdf())
    model.opt.timestep = 1.0 / PHYSICS_HZ
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    if names != s.joint_names:
        raise RuntimeError(f"MuJoCo's joints {names} are not the controller's {s.joint_names}")
    for j, name in enumerate(names):
        model.dof_armature[j] = armature_kg_m2(name)
        model.dof_frictionloss[j] = COULOMB_N_M
        model.dof_damping[j] = VISCOUS_N_M_S
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tool_flange")
    data = mujoco.MjData(model)
    data.qpos[:] = controller.start_q
    mujoco.mj_forward(model, data)
    outline = crack_surface()
    dt = controller.dt_secs
    substeps = round(dt * PHYSICS_HZ)
    steps = round(s.duration_s / dt)
    out = {k: np.zeros(steps) for k in ("t", "f", "z", "i")}
    tau = np.zeros(controller.dof)
    wrench = np.zeros(3)
    qfrc = np.zeros(model.nv)
    for k in range(steps):
        t = k * dt
        mujoco.mj_kinematics(model, data)
        centre = data.xpos[tool].copy()
        f_world = wall_force_world(centre, stiffness_n_per_m(t), outline)
        world_from_tool = data.xmat[tool].reshape(3, 3)
        wrench[:] = world_from_tool.T @ f_world
        controller.step(t, data.qpos, None, wrench, tau)
        if controller.status != "ok":
            raise RuntimeError(f"t = {t:.3f} s: the controller says {controller.status_message}")
        out["t"][k], out["z"][k], out["i"][k] = t, centre[2], controller.integral_n
        out["f"][k] = -f_world[0]
        for _ in range(substeps):
            mujoco.mj_step1(model, data)
            centre = data.xpos[tool]
            f_world = wall_force_world(centre, stiffness_n_per_m(data.time), outline)
            qfrc[:] = 0.0
            mujoco.mj_applyFT(model, data, f_world, np.zeros(3), centre, tool, qfrc)
            data.qfrc_applied[:] = tau + qfrc
            mujoco.mj_step2(model, data)
        if not np.all(np.isfinite(data.qpos)):
            raise RuntimeError(f"t = {t:.3f} s: MuJoCo's state is not finite")
    f_d = forcelab.run(s).metrics["force_desired_n"]
    return Run(out["t"], out["f"], out["z"], f_d, out["i"])


def rms(x: np.ndarray) -> float:
    return float(math.sqrt(np.mean(np.square(x))))


# The windows the checks use, s: the flat wall after the crack with the 80 kN/m stiffness, and
# the whole run once the contact has settled (the crack from 1.6 to 4.4 s included).
FLAT_WINDOW_S = (5.0, 6.0)
TRACKING_WINDOW_S = (1.5, 6.0)


def window(r: Run, span) -> np.ndarray:
    return (r.time_s >= span[0]) & (r.time_s < span[1])


def summary(r: Run) -> dict:
    flat = window(r, FLAT_WINDOW_S)
    moving = window(r, TRACKING_WINDOW_S)
    return {
        "flat_mean_error_n": float(np.mean(r.force_n[flat] - r.force_desired_n)),
        "flat_max_abs_error_n": float(np.max(np.abs(r.force_n[flat] - r.force_desired_n))),
        "tracking_rms_error_n": rms(r.force_n[moving] - r.force_desired_n),
        "tracking_max_abs_error_n": float(np.max(np.abs(r.force_n[moving] - r.force_desired_n))),
    }


if __name__ == "__main__":
    with_integral = run("builtin:paper-crack-integral")
    without = run("builtin:paper-crack-no-integral")
    a, b = summary(with_integral), summary(without)
    for name, s in (("with the integral", a), ("without", b)):
        print(f"MuJoCo arm, {name}: " + ", ".join(f"{k} {v:.4f}" for k, v in s.items()))
    print(
        f"crack RMS with / without the integral: {a['tracking_rms_error_n'] / b['tracking_rms_error_n']:.3f}"
    )
