#!/usr/bin/env python3
"""Inverse dynamics and mass matrix of a URDF by Pinocchio, in ForceLab's coordinates.

Usage: pinocchio_reference.py URDF INSPECT_JSON STATES_JSON

INSPECT_JSON is `forcelab model inspect URDF --json` (its joints, in ForceLab's order of q, with
their mimic followers); STATES_JSON the list of {"q", "qd", "qdd"} given to
`forcelab model dynamics --states`. Pinocchio loads the URDF itself (its own parser and
algorithms: an independent implementation), every joint an independent coordinate; a
continuous joint's q is (cos, sin) there. ForceLab's coupled coordinates are mapped through
G (q_pin = G q + offset): tau = G^T tau_pin, M = G^T M_pin G. Prints a JSON list of
{"tau": [...], "mass_matrix": [[...]]}, one per state.
"""
import json
import sys

import numpy as np
import pinocchio as pin


def main():
    urdf, inspect_path, states_path = sys.argv[1:4]
    joints = json.load(open(inspect_path))["joints"]
    states = json.load(open(states_path))
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    n = len(joints)
    # Per ForceLab coordinate: the Pinocchio joints it drives, with multiplier and offset.
    drives = []
    for j in joints:
        parts = [(j["name"], 1.0, 0.0)]
        parts += [(f["name"], f["multiplier"], f["offset"]) for f in j["followers"]]
        drives.append(parts)
    covered = {name for parts in drives for name, _, _ in parts}
    extra = [name for name in model.names[1:] if name not in covered]
    if extra:
        sys.exit(f"Pinocchio has joints ForceLab does not: {extra}")
    g = np.zeros((model.nv, n))
    for i, parts in enumerate(drives):
        for name, mult, _ in parts:
            g[model.joints[model.getJointId(name)].idx_v, i] = mult
    out = []
    for s in states:
        q = np.zeros(model.nq)
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        for i, parts in enumerate(drives):
            for name, mult, offset in parts:
                jm = model.joints[model.getJointId(name)]
                angle = mult * s["q"][i] + offset
                if jm.nq == 2:  # continuous: (cos, sin)
                    q[jm.idx_q] = np.cos(angle)
                    q[jm.idx_q + 1] = np.sin(angle)
                else:
                    q[jm.idx_q] = angle
                v[jm.idx_v] = mult * s["qd"][i]
                a[jm.idx_v] = mult * s["qdd"][i]
        tau = pin.rnea(model, data, q, v, a)
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        out.append({"tau": (g.T @ tau).tolist(), "mass_matrix": (g.T @ m @ g).tolist()})
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
