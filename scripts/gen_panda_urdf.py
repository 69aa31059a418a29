#!/usr/bin/env python3
"""Writes assets/panda.urdf: the Franka Emika Panda arm (no hand) from published parameters.

Sources (every number below comes from one of them, or is marked [choice]):
  [Franka] Franka Emika, "Robot and interface specifications" / "Control parameters"
       (https://frankaemika.github.io/docs/control_parameters.html): the kinematics in Craig's
       (modified) DH convention, a = (0, 0, 0, 0.0825, -0.0825, 0, 0.088) m,
       d = (0.333, 0, 0.316, 0, 0.384, 0, 0) m, alpha = (0, -pi/2, pi/2, pi/2, -pi/2, pi/2, pi/2),
       the flange 0.107 m along link 7's z, and the joint limits.
  [Gaz] C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification
       of the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based
       Optimization", IEEE RA-L 4(4), 2019, supplementary material tables VIII and IX (as the
       authors' repository marcocognetti/FrankaEmikaPandaDynModel lists them): link masses,
       centres of mass and barycentric inertia tensors in the link (Craig) frames.
  [choice] The Panda's drive data are not published. Each joint gets the reflected rotor inertia
       Franka gives for its FR3 successor (0.6057, 0.6057, 0.4625, 0.4625, 0.2055, 0.2055,
       0.2055 kg m^2, as quoted in Drake's franka_description README) as a forcelab:drive with
       gear ratio 1 and no friction: the size of the real drives, not the Panda's own values.

Craig's convention: link i's frame is reached from link i-1's by Rx(alpha_i) Tx(a_i) Tz(d_i),
then Rz(q_i). A URDF joint origin is (translation, rpy) applied before the joint's rotation, so
joint i's origin is xyz = Rx(alpha_i) (a_i, 0, d_i) = (a_i, -d_i sin alpha_i, d_i cos alpha_i)
with rpy = (alpha_i, 0, 0), and URDF link i is Craig frame i: the [Gaz] centres of mass and
tensors go in unchanged.
"""
import math
import pathlib

# i: a, d, alpha [Franka]
DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
]
FLANGE_D = 0.107  # [Franka]
LIMITS = [  # [Franka] rad
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
]
MASS = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]  # [Gaz] kg
COM = [  # [Gaz] m, link frame
    (3.875e-03, 2.081e-03, 0.0),
    (-3.141e-03, -2.872e-02, 3.495e-03),
    (2.7518e-02, 3.9252e-02, -6.6502e-02),
    (-5.317e-02, 1.04419e-01, 2.7454e-02),
    (-1.1953e-02, 4.1065e-02, -3.8437e-02),
    (6.0149e-02, -1.4117e-02, -1.0517e-02),
    (1.0517e-02, -4.252e-03, 6.1597e-02),
]
INERTIA = [  # [Gaz] kg m^2 about the COM, link axes: ixx, ixy, ixz, iyy, iyz, izz
    (7.0337e-01, -1.3900e-04, 6.7720e-03, 7.0661e-01, 1.9169e-02, 9.1170e-03),
    (7.9620e-03, -3.9250e-03, 1.0254e-02, 2.8110e-02, 7.0400e-04, 2.5995e-02),
    (3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02),
    (2.5853e-02, 7.7960e-03, -1.3320e-03, 1.9552e-02, 8.6410e-03, 2.8323e-02),
    (3.5549e-02, -2.1170e-03, -4.0370e-03, 2.9474e-02, 2.2900e-04, 8.6270e-03),
    (1.9640e-03, 1.0900e-04, -1.1580e-03, 4.3540e-03, 3.4100e-04, 5.4330e-03),
    (1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03),
]
ROTOR = [0.605721456, 0.605721456, 0.462474144, 0.462474144, 0.205544064, 0.205544064, 0.205544064]  # [choice]

WHITE = "0.92 0.92 0.92 1"
DARK = "0.20 0.21 0.23 1"


def fmt(x):
    if abs(x) < 1e-15:
        return "0"
    r = round(x, 12)
    return repr(r) if abs(r - x) < 1e-16 else repr(x)


def joint_origin(i):
    a, d, alpha = DH[i]
    return (a, -d * math.sin(alpha), d * math.cos(alpha)), (alpha, 0.0, 0.0)


def visual_xml(items):
    lines = []
    for name, shape, xyz, rpy, color in items:
        lines.append(
            f'    <visual name="{name}">\n'
            f'      <origin xyz="{" ".join(fmt(v) for v in xyz)}" rpy="{" ".join(fmt(v) for v in rpy)}"/>\n'
            f"      <geometry>{shape}</geometry>\n"
            f'      <material name="{name}_color"><color rgba="{color}"/></material>\n'
            f"    </visual>\n"
        )
    return "".join(lines)


def link_visuals(i):
    """Link i+1: a dark housing on its joint axis, a white tube to the next joint's origin."""
    items = [(f"joint{i + 1}_housing", '<cylinder radius="0.055" length="0.11"/>', (0, 0, 0), (0, 0, 0), DARK)]
    if i + 1 < len(DH):
        (x, y, z), _rpy = joint_origin(i + 1)
    else:
        x, y, z = 0.0, 0.0, FLANGE_D
    length = math.sqrt(x * x + y * y + z * z)
    if length > 1e-9:
        # A cylinder along the offset: rotate z onto (x, y, z).
        pitch = math.acos(max(-1.0, min(1.0, z / length)))
        yaw = math.atan2(y, x)
        items.append(
            (f"link{i + 1}_tube", f'<cylinder radius="0.045" length="{fmt(length)}"/>', (x / 2, y / 2, z / 2), (0, pitch, yaw), WHITE)
        )
    return items


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    out = ['<?xml version="1.0"?>\n']
    out.append("<!-- Generated by scripts/gen_panda_urdf.py: the Franka Emika Panda arm from Franka's published\n")
    out.append("     kinematics and the dynamics identified by Gaz et al. (RA-L 2019); the script cites each\n")
    out.append("     number. Do not edit by hand. The drive data are [choice] (see the script). -->\n")
    out.append('<robot name="panda" xmlns:forcelab="urn:forcelab:urdf-extensions:1">\n')
    base = [
        ("base_plate", '<cylinder radius="0.09" length="0.04"/>', (0, 0, 0.02), (0, 0, 0), WHITE),
        ("base_column", '<cylinder radius="0.06" length="0.333"/>', (0, 0, 0.1665), (0, 0, 0), WHITE),
    ]
    out.append('  <link name="panda_link0">\n' + visual_xml(base) + "  </link>\n")
    for i in range(7):
        ixx, ixy, ixz, iyy, iyz, izz = INERTIA[i]
        out.append(f'  <link name="panda_link{i + 1}">\n')
        out.append("    <inertial>\n")
        out.append(f'      <origin xyz="{" ".join(fmt(v) for v in COM[i])}" rpy="0 0 0"/>\n')
        out.append(f'      <mass value="{fmt(MASS[i])}"/>\n')
        out.append(
            f'      <inertia ixx="{fmt(ixx)}" ixy="{fmt(ixy)}" ixz="{fmt(ixz)}" iyy="{fmt(iyy)}" iyz="{fmt(iyz)}" izz="{fmt(izz)}"/>\n'
        )
        out.append("    </inertial>\n")
        out.append(visual_xml(link_visuals(i)))
        out.append("  </link>\n")
    flange = [("flange_disc", '<cylinder radius="0.04" length="0.01"/>', (0, 0, -0.005), (0, 0, 0), DARK)]
    out.append('  <link name="panda_flange">\n' + visual_xml(flange) + "  </link>\n")
    for i in range(7):
        xyz, rpy = joint_origin(i)
        lo, hi = LIMITS[i]
        parent = f"panda_link{i}"
        out.append(f'  <joint name="panda_joint{i + 1}" type="revolute">\n')
        out.append(f'    <parent link="{parent}"/>\n    <child link="panda_link{i + 1}"/>\n')
        out.append(f'    <origin xyz="{" ".join(fmt(v) for v in xyz)}" rpy="{" ".join(fmt(v) for v in rpy)}"/>\n')
        out.append('    <axis xyz="0 0 1"/>\n')
        out.append(f'    <limit lower="{fmt(lo)}" upper="{fmt(hi)}" effort="0" velocity="0"/>\n')
        out.append("  </joint>\n")
    out.append('  <joint name="panda_flange_joint" type="fixed">\n')
    out.append('    <parent link="panda_link7"/>\n    <child link="panda_flange"/>\n')
    out.append(f'    <origin xyz="0 0 {fmt(FLANGE_D)}" rpy="0 0 0"/>\n')
    out.append("  </joint>\n")
    out.append("  <!-- [choice] reflected rotor inertia per joint as a drive of gear ratio 1 without friction. -->\n")
    for i, j in enumerate(ROTOR):
        out.append(
            f'  <forcelab:drive joint="panda_joint{i + 1}" motor_inertia="{fmt(j)}" gear_ratio="1" '
            'motor_viscous="0" motor_coulomb_pos="0" motor_coulomb_neg="0"/>\n'
        )
    out.append("</robot>\n")
    (root / "assets" / "panda.urdf").write_text("".join(out))


if __name__ == "__main__":
    main()
