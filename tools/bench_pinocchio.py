#!/usr/bin/env python3
"""Pinocchio timings of the quantities in dynamics/benches/dynamics.rs (same model and state).

Times each call from Python with timeit (median of repeats). The per-call overhead of the
Python binding is included in the raw numbers; it is estimated by timing a trivial binding
call (`data.com[0]` attribute access is not a call, so `pin.SE3.Identity()` is used) and
also reported subtracted.

    .venv/bin/python tools/bench_pinocchio.py
"""
import statistics
import sys
import timeit
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pinocchio_fixtures import load, pin_q  # noqa: E402  (a sibling script, importable once its folder is on the path)


def so3_exp(w):
    return pin.exp3(np.asarray(w, dtype=float))


def median_ns(fn, number=20000, repeat=15):
    return statistics.median(t / number * 1e9 for t in timeit.repeat(fn, number=number, repeat=repeat))


def main():
    model = load()
    data = model.createData()
    R = so3_exp([0.3, -0.2, 0.5])
    q = pin_q(np.array([0.3, -0.5, 2.0]), R, np.array([-0.53, 0.22, 0.1, 1.79, 0.3, 1.97, 0.07]))
    v = 0.1 * np.sin(np.arange(1, 14, dtype=float))
    tau = np.cos(np.arange(13, dtype=float))
    zero = np.zeros(13)
    fid = model.getFrameId("ee")
    LWA = pin.LOCAL_WORLD_ALIGNED

    def ee_jac():
        pin.computeJointJacobiansTimeVariation(model, data, q, v)  # also fills J (and kinematics)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, LWA)
        pin.getFrameJacobianTimeVariation(model, data, fid, LWA)

    cases = {
        "forward_kinematics": lambda: pin.forwardKinematics(model, data, q, v),
        "crba (M)": lambda: pin.crba(model, data, q),
        "computeCoriolisMatrix (C)": lambda: pin.computeCoriolisMatrix(model, data, q, v),
        "computeGeneralizedGravity (g)": lambda: pin.computeGeneralizedGravity(model, data, q),
        "ee J + dJ (LWA)": ee_jac,
        "jacobianCenterOfMass (J_g)": lambda: pin.jacobianCenterOfMass(model, data, q),
        "centerOfMass (x_g, v_g, dJ_g v)": lambda: pin.centerOfMass(model, data, q, v, zero),
        "aba (forward dynamics)": lambda: pin.aba(model, data, q, v, tau),
    }
    overhead = median_ns(lambda: pin.SE3.Identity())
    vec_call = median_ns(lambda: pin.integrate(model, q, zero))
    print(f"pinocchio {pin.__version__}; binding call overhead ~{overhead:.0f} ns (pin.SE3.Identity()); "
          f"a call with numpy vectors in and out ~{vec_call:.0f} ns (pin.integrate, for scale)")
    print(f"{'quantity':34s} {'median ns':>10s} {'minus overhead':>15s}")
    for name, fn in cases.items():
        t = median_ns(fn)
        print(f"{name:34s} {t:10.0f} {t - overhead:15.0f}")


if __name__ == "__main__":
    main()
