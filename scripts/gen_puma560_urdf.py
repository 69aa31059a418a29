#!/usr/bin/env python3
"""Writes assets/puma560.urdf from the PUMA 560 standard-DH table (Corke's Robotics Toolbox,
after Armstrong, Khatib and Burdick 1986; docs/paper-notes.md section 4).

Standard DH: world_from_frame(i) = world_from_frame(i-1) * Rz(q_i) * C_i, with the constant
C_i = Tz(d_i) Tx(a_i) Rx(alpha_i). A URDF link frame rotates with its joint, so URDF link i is
DH frame i-1 turned by Rz(q_i): link_i = frame_{i-1} * Rz(q_i), and frame_i = link_i * C_i.
Hence, exactly:
  * joint i's origin (in link i-1) is C_{i-1}: xyz = (a_{i-1}, 0, d_{i-1}), rpy = (alpha_{i-1}, 0, 0),
    and for joint 1 the pedestal height above the floor;
  * link i's centre of mass (given in DH frame i as r_i) sits at C_i * r_i in link i, and its
    principal inertia axes are those of DH frame i: inertial rpy = (alpha_i, 0, 0);
  * the flange is DH frame 6: a fixed joint from link6 with origin C_6 (the identity here).
Run it again after changing the table; a test re-derives the DH kinematics independently and
checks the URDF against them.
"""
import math
import pathlib

from urdf_text import fmt, rx_apply, visual_xml as visuals_xml

PEDESTAL_M = 0.6718
# j: d, a, alpha, mass, r (DH frame), principal inertia about the COM (DH frame axes)
DH = [
    (0.0, 0.0, math.pi / 2, 0.0, (0, 0, 0), (0.0, 0.35, 0.0)),
    (0.0, 0.4318, 0.0, 17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539)),
    (0.15005, 0.0203, -math.pi / 2, 4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.0125)),
    (0.4318, 0.0, math.pi / 2, 0.82, (0, 0.019, 0), (1.8e-3, 1.3e-3, 1.8e-3)),
    (0.0, 0.0, -math.pi / 2, 0.34, (0, 0, 0), (0.3e-3, 0.4e-3, 0.3e-3)),
    (0.0, 0.0, 0.0, 0.09, (0, 0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3)),
]
# Link 1: the toolbox gives m = 0 and only Iyy = 0.35 (the inertia about joint 1's axis, which is
# DH frame 1's y axis). Its COM lies on joint 1's vertical axis, so its mass and its Ixx, Izz have
# no effect on any joint torque of the fixed-base arm. A physical body needs m > 0 and the triangle
# inequality, so the URDF carries m = 1 kg and Ixx = Izz = 0.175 (the smallest values that satisfy
# Ixx + Izz >= Iyy). These are placeholders, not identified values; they change no joint torque.
LINK1_MASS = 1.0
LINK1_INERTIA = (0.175, 0.35, 0.175)
# Link 3: the toolbox's principal moments (0.066, 0.086, 0.0125) break the triangle inequality
# (0.066 + 0.0125 < 0.086). The published reference values depend on them, so they are kept and
# the URDF says so with a forcelab:inertia_exemption element; any other link breaking it is an error.
LIMITS_DEG = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]
# Motor side: Jm (kg m^2), G, viscous B (N m s/rad), Coulomb Tc+ and Tc- (N m).
DRIVES = [
    (200e-6, -62.6111, 1.48e-3, 0.395, -0.435),
    (200e-6, 107.815, 0.817e-3, 0.126, -0.071),
    (200e-6, -53.7063, 1.38e-3, 0.132, -0.105),
    (33e-6, 76.0364, 71.2e-6, 11.2e-3, -16.9e-3),
    (33e-6, 71.923, 82.6e-6, 9.26e-3, -14.5e-3),
    (33e-6, 76.686, 36.7e-6, 3.96e-3, -10.5e-3),
]


def c_of(i):
    d, a, alpha = DH[i][0], DH[i][1], DH[i][2]
    return (a, 0.0, d), alpha


# Visual geometry per link frame (URDF link i = DH frame i-1 turned by q_i; z is joint i's axis).
# (name, shape, xyz, rpy, color)
GREY = "0.55 0.57 0.60 1"
DARK = "0.20 0.21 0.23 1"
CREAM = "0.86 0.83 0.74 1"
ORANGE = "0.90 0.45 0.12 1"
VISUALS = {
    "base_link": [
        ("floor_plate", '<box size="0.40 0.40 0.03"/>', (0, 0, 0.015), (0, 0, 0), DARK),
        ("pedestal", '<cylinder radius="0.10" length="0.54"/>', (0, 0, 0.30), (0, 0, 0), GREY),
    ],
    "link1": [
        ("shoulder_column", '<cylinder radius="0.11" length="0.14"/>', (0, 0, -0.08), (0, 0, 0), CREAM),
        ("shoulder_hub", '<cylinder radius="0.10" length="0.24"/>', (0, 0.02, 0), (math.pi / 2, 0, 0), CREAM),
    ],
    "link2": [
        ("upper_arm", '<box size="0.56 0.13 0.09"/>', (0.17, 0, 0.10), (0, 0, 0), CREAM),
        ("shoulder_motor", '<cylinder radius="0.09" length="0.10"/>', (0, 0, 0.13), (0, 0, 0), DARK),
        ("elbow_hub", '<cylinder radius="0.07" length="0.12"/>', (0.4318, 0, 0.10), (0, 0, 0), CREAM),
    ],
    "link3": [
        ("elbow_housing", '<cylinder radius="0.065" length="0.10"/>', (0, 0, 0.15005), (0, 0, 0), CREAM),
        ("forearm", '<box size="0.09 0.40 0.09"/>', (0.0203, 0.23, 0.15005), (0, 0, 0), CREAM),
        ("counterweight", '<box size="0.10 0.12 0.10"/>', (0.0203, -0.04, 0.15005), (0, 0, 0), GREY),
    ],
    "link4": [
        ("wrist_roll", '<cylinder radius="0.04" length="0.06"/>', (0, 0, 0.37), (0, 0, 0), GREY),
    ],
    "link5": [
        ("wrist", '<sphere radius="0.045"/>', (0, 0, 0), (0, 0, 0), GREY),
    ],
    "link6": [
        ("flange_disc", '<cylinder radius="0.03" length="0.02"/>', (0, 0, 0.03), (0, 0, 0), DARK),
    ],
    "tool_flange": [
        ("flange_marker", '<sphere radius="0.012"/>', (0, 0, 0), (0, 0, 0), ORANGE),
    ],
}


def visual_xml(link):
    return visuals_xml(VISUALS.get(link, []))


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    lines = []
    lines.append('<?xml version="1.0"?>\n')
    lines.append("<!-- Generated by scripts/gen_puma560_urdf.py from the standard-DH table of the PUMA 560\n")
    lines.append("     (Corke's Robotics Toolbox; docs/paper-notes.md section 4). Do not edit by hand.\n")
    lines.append("     Link frames: URDF link i is DH frame i-1 turned by q_i; see the script for the regrouping. -->\n")
    lines.append('<robot name="puma560" xmlns:forcelab="urn:forcelab:urdf-extensions:1">\n')
    lines.append('  <link name="base_link">\n' + visual_xml("base_link") + "  </link>\n")
    for i in range(6):
        d, a, alpha, mass, r, inertia = DH[i]
        if i == 0:
            mass, inertia = LINK1_MASS, LINK1_INERTIA
        (cx, cy, cz), calpha = c_of(i)
        rr = rx_apply(calpha, r)
        com = (cx + rr[0], cy + rr[1], cz + rr[2])
        name = f"link{i + 1}"
        lines.append(f'  <link name="{name}">\n')
        lines.append("    <inertial>\n")
        lines.append(f'      <origin xyz="{" ".join(fmt(v) for v in com)}" rpy="{fmt(calpha)} 0 0"/>\n')
        lines.append(f'      <mass value="{fmt(mass)}"/>\n')
        lines.append(
            f'      <inertia ixx="{fmt(inertia[0])}" ixy="0" ixz="0" iyy="{fmt(inertia[1])}" iyz="0" izz="{fmt(inertia[2])}"/>\n'
        )
        lines.append("    </inertial>\n")
        lines.append(visual_xml(name))
        lines.append("  </link>\n")
    lines.append('  <link name="tool_flange">\n' + visual_xml("tool_flange") + "  </link>\n")
    for i in range(6):
        if i == 0:
            xyz, rpy = (0.0, 0.0, PEDESTAL_M), (0.0, 0.0, 0.0)
        else:
            (cx, cy, cz), calpha = c_of(i - 1)
            xyz, rpy = (cx, cy, cz), (calpha, 0.0, 0.0)
        lo, hi = LIMITS_DEG[i]
        parent = "base_link" if i == 0 else f"link{i}"
        lines.append(f'  <joint name="joint{i + 1}" type="revolute">\n')
        lines.append(f'    <parent link="{parent}"/>\n    <child link="link{i + 1}"/>\n')
        lines.append(f'    <origin xyz="{" ".join(fmt(v) for v in xyz)}" rpy="{" ".join(fmt(v) for v in rpy)}"/>\n')
        lines.append('    <axis xyz="0 0 1"/>\n')
        # effort and velocity are required by URDF; the toolbox gives neither, so 0 marks "not
        # enforced" and ForceLab does not read them.
        lines.append(
            f'    <limit lower="{fmt(math.radians(lo))}" upper="{fmt(math.radians(hi))}" effort="0" velocity="0"/>\n'
        )
        lines.append("  </joint>\n")
    (cx, cy, cz), calpha = c_of(5)
    lines.append('  <joint name="flange" type="fixed">\n')
    lines.append('    <parent link="link6"/>\n    <child link="tool_flange"/>\n')
    lines.append(f'    <origin xyz="{fmt(cx)} {fmt(cy)} {fmt(cz)}" rpy="{fmt(calpha)} 0 0"/>\n')
    lines.append("  </joint>\n")
    lines.append("  <!-- ForceLab extensions (ignored by other URDF readers). Drive data on the motor side:\n")
    lines.append("       link-side rotor inertia = G^2 Jm, link-side viscous = G^2 B, link-side Coulomb = |G| Tc. -->\n")
    for i, (jm, g, b, tcp, tcn) in enumerate(DRIVES):
        lines.append(
            f'  <forcelab:drive joint="joint{i + 1}" motor_inertia="{fmt(jm)}" gear_ratio="{fmt(g)}" '
            f'motor_viscous="{fmt(b)}" motor_coulomb_pos="{fmt(tcp)}" motor_coulomb_neg="{fmt(tcn)}"/>\n'
        )
    lines.append(
        '  <forcelab:inertia_exemption link="link3" check="triangle_inequality" '
        'reason="toolbox principal moments 0.066, 0.086, 0.0125 kg m^2 are kept so the published reference values hold"/>\n'
    )
    lines.append("</robot>\n")
    (root / "assets" / "puma560.urdf").write_text("".join(lines))


if __name__ == "__main__":
    main()
