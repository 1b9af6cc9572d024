#!/usr/bin/env python3
"""Reference kinematics and dynamics of config/panda.urdf from Pinocchio, for the Rust tests.

Writes robot_model/tests/fixtures/panda_pinocchio.json: 200 random configurations inside the joint
limits (seeded), each with q, dq, ddq and, from Pinocchio: the TCP pose (4x4, row-major), the
geometric Jacobian of the TCP (LOCAL_WORLD_ALIGNED: base-frame axes at the TCP origin, linear
rows first), gravity torques, RNEA torques at (q, dq, ddq), the Coriolis/centrifugal vector
c(q, dq) and the mass matrix (CRBA). Fingers are held at zero; only the 7 arm joints are kept.
The fixture records the URDF's SHA-256, so a test can tell that it is stale.

Run with tools/make_panda_fixtures.sh, which installs Pinocchio (PyPI `pin`) into a venv.
"""
import hashlib
import json
import pathlib
import sys

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
URDF = ROOT / "config" / "panda.urdf"
OUT = ROOT / "robot_model" / "tests" / "fixtures" / "panda_pinocchio.json"
N_CONFIGS = 200
SEED = 20261212


def rows(matrix):
    return [float(v) for v in np.asarray(matrix).reshape(-1)]


def main():
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    arm = [model.getJointId(f"panda_joint{i}") for i in range(1, 8)]
    # Index of each arm joint in q / v (all arm joints are 1-DOF revolute).
    qi = [model.joints[j].idx_q for j in arm]
    vi = [model.joints[j].idx_v for j in arm]
    tcp = model.getFrameId("panda_hand_tcp")
    lower = model.lowerPositionLimit[qi]
    upper = model.upperPositionLimit[qi]
    rng = np.random.default_rng(SEED)
    cases = []
    for _ in range(N_CONFIGS):
        q7 = rng.uniform(lower, upper)
        dq7 = rng.uniform(-2.0, 2.0, 7)
        ddq7 = rng.uniform(-5.0, 5.0, 7)
        q = pin.neutral(model)
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        q[qi], v[vi], a[vi] = q7, dq7, ddq7
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pose = data.oMf[tcp].homogeneous
        jac = pin.computeFrameJacobian(model, data, q, tcp, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, vi]
        gravity = pin.computeGeneralizedGravity(model, data, q)[vi]
        tau = pin.rnea(model, data, q, v, a)[vi]
        coriolis = (pin.nonLinearEffects(model, data, q, v) - pin.computeGeneralizedGravity(model, data, q))[vi]
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        cases.append({
            "q": rows(q7), "dq": rows(dq7), "ddq": rows(ddq7),
            "tcp": rows(pose), "jacobian": rows(jac), "gravity": rows(gravity),
            "rnea": rows(tau), "coriolis": rows(coriolis), "mass_matrix": rows(mass[np.ix_(vi, vi)]),
        })
    out = {
        "generator": "tools/make_panda_fixtures.py",
        "pinocchio": pin.__version__,
        "urdf_sha256": hashlib.sha256(URDF.read_bytes()).hexdigest(),
        "gravity": [0.0, 0.0, -9.81],
        "cases": cases,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(out, separators=(",", ":")) + "\n")
    print(f"wrote {len(cases)} cases to {OUT.relative_to(ROOT)} (pinocchio {pin.__version__})", file=sys.stderr)


if __name__ == "__main__":
    main()
