#!/usr/bin/env python3
"""Reference values from Pinocchio for the Rust dynamics tests.

Loads resources/aerial_manipulator.urdf with a free-flyer root, sets the armature, draws
random states spanning the joint ranges, random generalized forces and external wrenches,
and writes everything Pinocchio computes for them to dynamics/tests/fixtures/pinocchio.json:
M (crba), C (computeCoriolisMatrix), g (computeGeneralizedGravity), the CoM, its velocity,
its Jacobian and J̇_g v, the end-effector placement, LOCAL_WORLD_ALIGNED Jacobian and its
time variation, and forward dynamics (aba with external forces). Rerun after changing the
URDF (the Rust test checks the URDF's hash):

    .venv/bin/python tools/pinocchio_fixtures.py [--cases 128] [--seed 1]
"""
import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "resources/aerial_manipulator.urdf"
OUT = ROOT / "dynamics/tests/fixtures/pinocchio.json"
ARMATURE = 0.1


def load(urdf=URDF, armature=ARMATURE):
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    model.armature[6:] = armature
    return model


def pin_q(p, R, q):
    quat = pin.Quaternion(R)
    quat.normalize()
    return np.concatenate([p, quat.coeffs(), q])  # coeffs = (x, y, z, w)


def world_force_at_origin(point, force, moment):
    """A force at `point` and a moment (world) as a spatial force about the world origin."""
    return pin.Force(force, moment + np.cross(point, force))


def compute(model, data, p, R, q, v, tau, f_base, m_base, f_ee, m_ee):
    qq = pin_q(p, R, q)
    R = pin.Quaternion(qq[3:7]).matrix()  # exactly the rotation Pinocchio uses
    fid = model.getFrameId("ee")
    out = {"p": p.tolist(), "R": R.tolist(), "q": q.tolist(), "v": v.tolist(), "tau": tau.tolist(),
           "f_base": f_base.tolist(), "m_base": m_base.tolist(), "f_ee": f_ee.tolist(), "m_ee": m_ee.tolist()}
    M = pin.crba(model, data, qq)
    M = np.triu(M) + np.triu(M, 1).T
    out["M"] = M.tolist()
    out["C"] = pin.computeCoriolisMatrix(model, data, qq, v).tolist()
    out["g"] = pin.computeGeneralizedGravity(model, data, qq).tolist()
    pin.centerOfMass(model, data, qq, v, np.zeros(model.nv))
    out["com"] = data.com[0].tolist()
    out["vcom"] = data.vcom[0].tolist()
    out["acom_drift"] = data.acom[0].tolist()  # J̇_g v
    out["Jcom"] = pin.jacobianCenterOfMass(model, data, qq).tolist()
    pin.forwardKinematics(model, data, qq, v)
    pin.updateFramePlacements(model, data)
    out["ee_R"] = data.oMf[fid].rotation.tolist()
    out["ee_p"] = data.oMf[fid].translation.tolist()
    pin.computeJointJacobians(model, data, qq)
    out["Jee"] = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).tolist()
    pin.computeJointJacobiansTimeVariation(model, data, qq, v)
    out["dJee"] = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED).tolist()
    # forward dynamics with external forces, given to aba in each joint's local frame
    pin.forwardKinematics(model, data, qq)
    pin.updateFramePlacements(model, data)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    jb = model.getJointId("root_joint")
    fext[jb] = data.oMi[jb].actInv(world_force_at_origin(p, f_base, m_base))
    je = model.frames[fid].parentJoint
    fext[je] = fext[je] + data.oMi[je].actInv(world_force_at_origin(data.oMf[fid].translation, f_ee, m_ee))
    out["ddq"] = pin.aba(model, data, qq, v, tau, fext).tolist()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=128)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    model = load()
    data = model.createData()
    rng = np.random.default_rng(args.seed)
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    cases = []
    for _ in range(args.cases):
        p = rng.uniform(-5, 5, 3)
        quat = rng.normal(size=4)
        R = pin.Quaternion(quat / np.linalg.norm(quat)).matrix()
        q = rng.uniform(lo, hi)
        v = np.concatenate([rng.normal(0, 1, 6), rng.normal(0, 1.5, 7)])
        tau = np.concatenate([rng.normal(0, 300, 3), rng.normal(0, 50, 3), rng.normal(0, 40, 7)])
        cases.append(compute(model, data, p, R, q, v, tau, rng.normal(0, 50, 3), rng.normal(0, 20, 3),
                             rng.normal(0, 40, 3), rng.normal(0, 20, 3)))
    meta = {"urdf_sha256": hashlib.sha256(URDF.read_bytes()).hexdigest(), "armature": ARMATURE,
            "pinocchio": pin.__version__, "seed": args.seed, "total_mass": float(sum(i.mass for i in model.inertias))}
    Path(args.out).write_text(json.dumps({"meta": meta, "cases": cases}, indent=None, separators=(",", ":")))
    print(f"wrote {len(cases)} cases to {args.out}")


if __name__ == "__main__":
    main()
