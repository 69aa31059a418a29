"""Text helpers shared by the URDF generators (gen_puma560_urdf.py, gen_ur5e_urdf.py,
gen_panda_urdf.py): number formatting, the rotation about x, and the <visual> elements."""
import math


def fmt(x):
    if abs(x) < 1e-15:
        return "0"
    # Shortest form for decimal data (0.4318 - 0.3638 prints as 0.068), full precision for angles.
    r = round(x, 12)
    return repr(r) if abs(r - x) < 1e-16 else repr(x)


def rx_apply(alpha, v):
    c, s = math.cos(alpha), math.sin(alpha)
    return (v[0], c * v[1] - s * v[2], s * v[1] + c * v[2])


def visual_xml(items):
    """<visual> elements for (name, shape XML, xyz, rpy, rgba) tuples."""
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
