"""The controller FMU against an independent implementation of the paper's law (oracle_law.py,
Pinocchio, written from the paper and docs/spec only).

How the FMU is queried: one instance; for every state, fmi2Reset, fmi2SetupExperiment with start
time t, parameters saturate = false and sampling.predict = false in initialization mode, then the
state is set as inputs at t and the raw (unsaturated) commands and diagnostics are read at t. The
FMU's own sampling.lawTime must equal t and its prediction horizon 0: the outputs are the law at
the inputs' time. A second test reaches the states by fmi2DoStep on one instance instead.

Tolerance: the commands [f, mu, tau] are compared as one vector, max_i |fmu_i - oracle_i| <=
1e-9 ||oracle||_2. That is the sound criterion: every component is a row of T^T u' (22) and of
J3^T (...) (19), so the rounding errors of the shared intermediates (inverses with cond(J3) up to
1e3, terms of 1e3-1e4 N that cancel) scale with the whole vector, not with the component, and a
component that happens to be near zero would fail a purely per-component test for no fault. Per
component with a floor of 1 N (N m), |d_i| <= 1e-9 max(|oracle_i|, 1), is asserted as well (it holds
here with a margin of about 10). The errors (err.*, ref.*) are compared to max(||oracle||_2, 1): they
are O(1) and some vanish on the trajectory.

AMFMU_ORACLE_FMU=path runs the comparison against a given FMU instead of building one (e.g. an
older build, to see the test fail)."""
import ctypes as C
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from conftest import build_fmu
from fmi2raw import OK, Fmu
from oracle_law import (
    Oracle,
    attitude_error,
    orientation_error,
    pin_configuration,
    rot_x,
    rot_y,
    rot_z,
    unit_with_derivatives,
)

RTOL = 1e-9
N_STATES = 1000  # compared states required (skipped candidates do not count)

INPUTS = ([f"base.position[{k}]" for k in (1, 2, 3)] + [f"base.R[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]
          + [f"base.velocity[{k}]" for k in (1, 2, 3)] + [f"base.omega[{k}]" for k in (1, 2, 3)]
          + [f"q[{k}]" for k in range(1, 8)] + [f"qd[{k}]" for k in range(1, 8)])
# (name, number of entries, oracle key); err.* as named in the modelDescription
COMMANDS = ["raw.thrust"] + [f"raw.torque[{k}]" for k in (1, 2, 3)] + [f"raw.tau[{k}]" for k in range(1, 8)]
ERRORS = [("err.R", 3, "e_R"), ("err.omega", 3, "omega_t"), ("err.com", 3, "x_t"), ("err.y", 7, "y_t"),
          ("err.z", 7, "z_t"), ("err.ee.position", 3, "ee_pos"), ("ref.ee.position", 3, "ped"),
          ("ref.com.position", 3, "xd")]
ERROR_NAMES = [f"{name}[{k}]" for name, n, _ in ERRORS for k in range(1, n + 1)]
SCALARS = ["err.ee.angle", "J3.cond", "ref.yaw", "sampling.lawTime", "sampling.predictionHorizon"]
REF_R = [f"ref.ee.R[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]
OUTPUTS = COMMANDS + ERROR_NAMES + SCALARS + REF_R
FLAGS = ["flag.singular", "flag.zeroThrust", "flag.heading", "flag.startupHold", "flag.predicting"]


@pytest.fixture(scope="module")
def controller_path():
    override = os.environ.get("AMFMU_ORACLE_FMU")
    return Path(override) if override else build_fmu("AerialManipulatorController")


@pytest.fixture(scope="module")
def fmu(controller_path):
    return Fmu(controller_path)


@pytest.fixture(scope="module")
def oracle():
    return Oracle()


def get_booleans(fmu, c, names):
    n = len(names)
    vrs = (C.c_uint * n)(*[fmu.vr(x) for x in names])
    out = (C.c_int * n)()
    assert fmu.lib.fmi2GetBoolean(c, vrs, n, out) == OK
    return dict(zip(names, map(bool, out), strict=True))


def state_inputs(p, R, vb, wb, q, qd):
    return [*p, *np.asarray(R).ravel(), *vb, *wb, *q, *qd]


def in_ball(rng, radius):
    d = rng.normal(size=3)
    return d / np.linalg.norm(d) * radius * rng.uniform() ** (1 / 3)


def random_state(rng, oracle):
    """A state away from the trajectory: base attitude up to 0.5 rad from the reference heading,
    rates up to 1 rad/s, joints over their URDF ranges, joint rates up to 1 rad/s per joint, base
    velocity up to 1 m/s, base position within 1 m per axis of the CoM reference, t in [0, 20] s."""
    model = oracle.model
    t = rng.uniform(0.0, 20.0)
    axis = rng.normal(size=3)
    tilt = pin.exp3(axis / np.linalg.norm(axis) * rng.uniform(0.0, 0.5))
    R = pin.Quaternion(rot_z(0.5 * t) @ tilt).normalized().matrix()  # exactly Pinocchio's rotation
    p = oracle.ref.x_d(t, 0) + rng.uniform(-1.0, 1.0, 3)
    q = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    return t, p, R, in_ball(rng, 1.0), in_ball(rng, 1.0), q, rng.uniform(-1.0, 1.0, 7)


def start(fmu, c, t):
    lib = fmu.lib
    assert lib.fmi2SetupExperiment(c, 0, 0.0, t, 0, 0.0) == OK
    assert lib.fmi2EnterInitializationMode(c) == OK
    assert fmu.set_boolean(c, ["saturate", "sampling.predict"], [False, False]) == OK
    assert lib.fmi2ExitInitializationMode(c) == OK


def read(fmu, c):
    st, out = fmu.get_real(c, OUTPUTS)
    return st, dict(zip(OUTPUTS, out, strict=True)), get_booleans(fmu, c, FLAGS)


def compare(out, r, t):
    """Relative differences of one FMU reading against the oracle's law r."""
    cmd = np.array([out[k] for k in COMMANDS])
    cmd_ref = r["gen"][2:]  # [f, mu, tau]; gen[0:2] (body x, y force) is zero
    scale = np.linalg.norm(cmd_ref)
    diffs = {"commands": np.abs(cmd - cmd_ref).max() / scale, "raw.thrust": abs(cmd[0] - cmd_ref[0]) / scale,
             "raw.torque": np.abs(cmd[1:4] - cmd_ref[1:4]).max() / scale, "raw.tau": np.abs(cmd[4:] - cmd_ref[4:]).max() / scale,
             "per component": (np.abs(cmd - cmd_ref) / np.maximum(np.abs(cmd_ref), 1.0)).max()}
    r = dict(r, ee_pos=r["pe"] - r["ped"])
    for name, n, key in ERRORS:
        got = np.array([out[f"{name}[{k}]"] for k in range(1, n + 1)])
        diffs[name] = np.abs(got - r[key]).max() / max(np.linalg.norm(r[key]), 1.0)
    diffs["err.ee.angle"] = abs(out["err.ee.angle"] - r["ee_angle"])
    diffs["ref.ee.R"] = np.abs(np.array([out[k] for k in REF_R]).reshape(3, 3) - r["Red"]).max()
    diffs["ref.yaw"] = abs(out["ref.yaw"] - 0.5 * t)
    cond1 = np.linalg.cond(r["J3"], 1)
    diffs["J3.cond"] = abs(out["J3.cond"] - cond1) / cond1
    return diffs


# --- the oracle itself, against hand-worked values ---------------------------------------------

def test_oracle_attitude_error_is_eq_14():
    # R_d^T R_b - R_b^T R_d = 2 sin(0.3) hat(e3): e_R = (0, 0, sin 0.3), not twice that
    np.testing.assert_allclose(attitude_error(np.eye(3), rot_z(0.3)), [0, 0, np.sin(0.3)], atol=1e-16)
    np.testing.assert_allclose(attitude_error(rot_x(0.2), np.eye(3)), [-np.sin(0.2), 0, 0], atol=1e-16)
    np.testing.assert_allclose(attitude_error(np.eye(3), rot_y(-0.4)), [0, np.sin(-0.4), 0], atol=1e-16)


def test_oracle_end_effector_error_is_the_documented_quaternion():
    e_o, w, _, _ = orientation_error(rot_z(0.3) @ rot_x(0.7), rot_x(0.7))  # R_err = R_z(0.3)
    np.testing.assert_allclose(e_o, [0, 0, 2 * np.sin(0.15)], atol=1e-15)
    assert w == pytest.approx(np.cos(0.15))
    e_o, w, _, _ = orientation_error(rot_y(4.0), np.eye(3))  # 4 rad = -2.28 rad: hemisphere w >= 0
    np.testing.assert_allclose(e_o, [0, 2 * np.sin((4.0 - 2 * np.pi) / 2), 0], atol=1e-15)
    assert w >= 0


def test_oracle_reference_hand_values(oracle):
    ref = oracle.ref
    np.testing.assert_allclose(ref.x_d(0.0, 0), [0.3, -0.5, 1.9], atol=1e-15)  # x_c(0) + r_o
    np.testing.assert_allclose(ref.p_ed(0.0, 0), [0.6, -0.4, 1.4], atol=1e-15)  # x_c(0) + x_a(0)
    np.testing.assert_allclose(ref.p_ed(0.0, 1), [-0.25 + 0.3, 0.0, 0.25 + 0.0225], atol=1e-15)
    np.testing.assert_allclose(ref.x_d(0.0, 1), [-0.25, -0.15, 0.25 + 0.0225], atol=1e-15)
    R, w, _ = ref.R_ed(0.0)  # phi = (0, 0.5, 0.5), phi' = (1.5, 0, 0)
    np.testing.assert_allclose(R, rot_y(0.5) @ rot_z(0.5), atol=1e-15)
    np.testing.assert_allclose(w, [1.5, 0, 0], atol=1e-15)
    # every derivative against a central difference of the one below it
    h, t = 1e-5, 7.3
    for k in range(4):
        np.testing.assert_allclose((ref.x_d(t + h, k) - ref.x_d(t - h, k)) / (2 * h), ref.x_d(t, k + 1), atol=1e-8)
    for k in range(2):
        np.testing.assert_allclose((ref.p_ed(t + h, k) - ref.p_ed(t - h, k)) / (2 * h), ref.p_ed(t, k + 1), atol=1e-8)
        np.testing.assert_allclose((ref.b1d(t + h, k) - ref.b1d(t - h, k)) / (2 * h), ref.b1d(t, k + 1), atol=1e-8)
    (Rp, wp, _), (Rm, wm, _), (_, w, w_dot) = ref.R_ed(t + h), ref.R_ed(t - h), ref.R_ed(t)
    np.testing.assert_allclose(pin.log3(Rp @ Rm.T) / (2 * h), w, atol=1e-8)
    np.testing.assert_allclose((wp - wm) / (2 * h), w_dot, atol=1e-7)


def test_oracle_unit_vector_derivatives():
    def a(s, k):
        return [np.array([np.sin(s), s**2 + 1, np.cos(2 * s) + 3]), np.array([np.cos(s), 2 * s, -2 * np.sin(2 * s)]),
                np.array([-np.sin(s), 2.0, -4 * np.cos(2 * s)])][k]
    h, s = 1e-5, 0.4
    u = unit_with_derivatives(a(s, 0), a(s, 1), a(s, 2))
    up, um = (unit_with_derivatives(a(x, 0), a(x, 1), a(x, 2)) for x in (s + h, s - h))
    np.testing.assert_allclose((up[0] - um[0]) / (2 * h), u[1], atol=1e-9)
    np.testing.assert_allclose((up[1] - um[1]) / (2 * h), u[2], atol=1e-9)


def test_oracle_hover_matches_the_scenario(oracle):
    """scenario.md's start state: CoM about (3, -2, 2) cm from x_d(0), end-effector (-2, 3, 2) cm and
    3 deg from its reference, cond(J3) about 10; and the generalized force's body x, y rows vanish."""
    q = np.deg2rad([-30.22, 12.43, 0, 102.49, 17.11, 112.68, 3.92])
    r = oracle.law(0.0, [0.3020, -0.5262, 2.0225], np.eye(3), np.zeros(3), np.zeros(3), q, np.zeros(7))
    np.testing.assert_allclose(r["x_t"], [0.03, -0.02, 0.02], atol=2e-3)
    np.testing.assert_allclose(r["y_t"][:3], [-0.02, 0.03, 0.02], atol=2e-3)
    assert np.degrees(r["ee_angle"]) == pytest.approx(3, abs=0.5)
    assert np.linalg.cond(r["J3"]) == pytest.approx(10, abs=1)
    assert 500 < r["thrust"] < 700
    np.testing.assert_allclose(r["gen"][:2], 0, atol=1e-9)


def moved(oracle, t, qq, vb, wb, qd, s):
    """The law at time t + s, the configuration moved along v = [vb; wb; qd] (body frame) for s."""
    qs = pin.integrate(oracle.model, qq, np.concatenate([vb, wb, qd]) * s)
    return oracle.law(t + s, qs[:3], pin.Quaternion(qs[3:7]).matrix(), vb, wb, qs[7:], qd)


def test_oracle_structure(oracle):
    """Identities of Section II and the Appendix at random states, and derivatives by central
    differences along the motion: T_dot, M_dot = C + C^T, J_g_dot, Lambda_dot = Gamma + Gamma^T (6),
    Lambda_z_dot = Gamma_z + Gamma_z^T, d/dt y~ (the e_o rate) and d/dt x~."""
    rng = np.random.default_rng(7)
    model, m = oracle.model, oracle.m
    assert m == pytest.approx(37.6 + 17.2)
    for _ in range(5):
        t, p, R, vb, wb, q, qd = random_state(rng, oracle)
        r = oracle.law(t, p, R, vb, wb, q, qd)
        d = r["dyn"]
        L, G, S = d["Lam"], d["Gam"], d["S"]
        np.testing.assert_allclose(L[:3, :3], m * np.eye(3), atol=1e-12)  # (38)
        assert np.abs(L[:3, 3:]).max() < 1e-12 and np.abs(L[3:6, 6:]).max() < 1e-12  # block diagonal (34)
        np.testing.assert_allclose(G[6:, 3:6], -G[3:6, 6:].T, atol=1e-12)  # Gamma_32 = -Gamma_23^T
        gravity = pin.computeGeneralizedGravity(model, oracle.data, d["qq"])
        np.testing.assert_allclose(S.T @ gravity, np.r_[0, 0, m * oracle.g, np.zeros(10)], atol=1e-10)  # (5a)
        np.testing.assert_allclose(S.T[:3, :3], R, atol=1e-12)  # [R_b O O] below (7)
        assert np.abs(S.T[:3, 3:]).max() < 1e-12
        assert np.abs(r["gen"][:2]).max() < 1e-9 * np.linalg.norm(r["gen"])
        # another nullspace base Z' = A Z gives the same law
        A = rng.normal(size=(7, 7)) + 3 * np.eye(7)
        r2 = oracle.law(t, p, R, vb, wb, q, qd, Z_left=A)
        assert np.abs(r2["gen"] - r["gen"]).max() < 1e-11 * np.linalg.norm(r["gen"])
        # central differences along the motion (v constant in the body frame)
        h = 1e-6
        rp, rm = (moved(oracle, t, d["qq"], vb, wb, qd, s) for s in (h, -h))
        for key, deriv in [("T", d["T_dot"]), ("Lam", G + G.T), ("M", d["Mdot"]), ("Jg", d["Jg_dot"])]:
            fd = (rp["dyn"][key] - rm["dyn"][key]) / (2 * h)
            assert np.abs(fd - deriv).max() < 1e-6 * max(1.0, np.abs(deriv).max()), key
        Lz_dot = (rp["Lz"] - rm["Lz"]) / (2 * h)  # passivity of (19), used in (26)
        assert np.abs(Lz_dot - r["Gz"] - r["Gz"].T).max() < 1e-5 * max(1.0, np.abs(Lz_dot).max())
        np.testing.assert_allclose((rp["y_t"] - rm["y_t"]) / (2 * h), r["y_t_dot"], atol=1e-6)
        np.testing.assert_allclose((rp["x_t"] - rm["x_t"]) / (2 * h), r["x_t_dot"], atol=1e-6)


# --- the FMU against the oracle --------------------------------------------------------------------

def test_fmu_law_matches_the_oracle_away_from_the_trajectory(fmu, oracle):
    rng = np.random.default_rng(20240611)
    c = fmu.instantiate("oracle")
    assert c
    worst, compared, skipped = {}, 0, 0
    failures = []
    while compared < N_STATES:
        assert skipped < N_STATES, "too many states skipped"
        t, p, R, vb, wb, q, qd = random_state(rng, oracle)
        assert fmu.lib.fmi2Reset(c) == OK
        start(fmu, c, t)
        assert fmu.set_real(c, INPUTS, state_inputs(p, R, vb, wb, q, qd)) == OK
        st, out, flags = read(fmu, c)
        r = oracle.law(t, p, R, vb, wb, q, qd)
        if flags["flag.singular"] or flags["flag.zeroThrust"] or flags["flag.heading"] or np.linalg.cond(r["J3"]) >= 1e3:
            skipped += 1
            continue
        assert st == OK, fmu.messages()[-3:]
        assert out["sampling.lawTime"] == t and out["sampling.predictionHorizon"] == 0.0
        assert not flags["flag.startupHold"] and not flags["flag.predicting"]
        compared += 1
        diffs = compare(out, r, t)
        for k, x in diffs.items():
            worst[k] = max(worst.get(k, 0.0), x)
        if diffs["commands"] > RTOL and len(failures) < 3:
            failures.append((t, diffs["commands"], diffs["raw.torque"], diffs["err.R"]))
    fmu.lib.fmi2FreeInstance(c)
    print(f"\n{compared} states compared, {skipped} skipped; worst relative differences:")
    for k, x in worst.items():
        print(f"  {k:18s} {x:.2e}")
    assert not failures, f"commands differ (t, commands, torque, err.R): {failures}"
    for k, x in worst.items():
        assert x < RTOL, f"{k}: {x:.2e}"


def test_fmu_law_matches_the_oracle_when_stepped(fmu, oracle):
    """The same law reached the ordinary way: one instance, fmi2DoStep between the states (time
    increasing), inputs set at each communication point; the default sampling.correctPrediction
    and detectOrder stay on, and with predict off the outputs are still the law at t."""
    rng = np.random.default_rng(5)
    c = fmu.instantiate("stepped")
    t = 1.0
    start(fmu, c, t)
    compared = 0
    for _ in range(40):
        h = rng.uniform(1e-3, 0.5)
        assert fmu.lib.fmi2DoStep(c, t, h, 1) == OK
        t += h
        _, p, R, vb, wb, q, qd = random_state(rng, oracle)
        assert fmu.set_real(c, INPUTS, state_inputs(p, R, vb, wb, q, qd)) == OK
        st, out, flags = read(fmu, c)
        r = oracle.law(t, p, R, vb, wb, q, qd)
        if flags["flag.singular"] or flags["flag.zeroThrust"] or np.linalg.cond(r["J3"]) >= 1e3:
            continue
        assert st == OK
        assert out["sampling.lawTime"] == pytest.approx(t, abs=1e-12) and out["sampling.predictionHorizon"] == 0.0
        diffs = compare(out, r, t)
        assert diffs["commands"] < RTOL and diffs["err.R"] < RTOL, diffs
        compared += 1
    assert compared > 20
    fmu.lib.fmi2FreeInstance(c)


def test_pin_configuration_round_trip():
    R = rot_z(0.4) @ rot_x(-0.3)
    qq = pin_configuration(np.zeros(3), R, np.zeros(7))
    np.testing.assert_allclose(pin.Quaternion(qq[3:7]).matrix(), R, atol=1e-15)


# --- beyond the paper: the robust.* terms, from fmu-controller/src/robust.rs's module doc only -------

LAG_CHANNELS = ["raw.thrust"] + [f"raw.torque[{k}]" for k in (1, 2, 3)]
JOINTS = [f"raw.tau[{k}]" for k in range(1, 8)]
ESTIMATE = [f"robust.torqueEstimate[{k}]" for k in (1, 2, 3)]


def start_robust(fmu, c, t, params, state=None):
    lib = fmu.lib
    assert lib.fmi2SetupExperiment(c, 0, 0.0, t, 0, 0.0) == OK
    assert lib.fmi2EnterInitializationMode(c) == OK
    assert fmu.set_boolean(c, ["saturate", "sampling.predict"], [False, False]) == OK
    assert fmu.set_real(c, list(params), list(params.values())) == OK
    if state is not None:
        assert fmu.set_real(c, INPUTS, state_inputs(*state)) == OK
    assert lib.fmi2ExitInitializationMode(c) == OK


def test_lag_inversion_over_a_sequence(fmu, oracle):
    """The controller's copy of the lag T_a a' = c - a, exact over each held sample h:
    a_(k+1) = a_k + alpha (c_k - a_k), alpha = 1 - exp(-h/T_a), and the command c_k = a_k + (u_k - a_k)/alpha
    on thrust and body torques, u_k the nominal law (the oracle). The doc does not say where the copy
    starts; the FMU's first command is the law itself (c_0 = u_0, i.e. a_0 = u_0), taken as observed.
    Joint torques are not lagged. A fresh random state at every step, so that u changes a lot."""
    Ta, h = 0.045, 1e-3
    alpha = 1.0 - np.exp(-h / Ta)
    rng = np.random.default_rng(11)
    c = fmu.instantiate("lag")
    t = 2.0
    start_robust(fmu, c, t, {"robust.lagTimeConstant": Ta, "robust.sampleTime": h})
    a = None
    for k in range(12):
        state = random_state(rng, oracle)[1:]
        assert fmu.set_real(c, INPUTS, state_inputs(*state)) == OK
        st, out = fmu.get_real(c, LAG_CHANNELS + JOINTS)
        assert st == OK
        r = oracle.law(t, *state)
        u, cmd = r["gen"][2:6], np.array(out[:4])
        if a is None:
            a = u.copy()  # a_0 = u_0, as observed: then c_0 = u_0
        expected = a + (u - a) / alpha
        assert np.abs(cmd - expected).max() < RTOL * np.linalg.norm(expected), (k, cmd, expected)
        assert np.abs(np.array(out[4:]) - r["tau"]).max() < RTOL * np.linalg.norm(r["gen"][2:])
        a = a + alpha * (cmd - a)  # the applied value after this held sample
        assert fmu.lib.fmi2DoStep(c, t, h, 1) == OK
        t += h
    fmu.lib.fmi2FreeInstance(c)


def test_momentum_observer_on_a_held_state(fmu, oracle):
    """r = K_o (p - p(0) - integral(Gamma22^T w_b - Gamma23 rho + u'2_applied + r)), p = Lambda22 w_b, and u2
    subtracts r. Checked where the doc fixes the answer without the quadrature: the state set at
    initialization (so p(0) = p and r_0 = 0) and held. The applied u'2 is held over each sample j at
    Gamma23 rho + u2_j - r_j (8), so over that sample the integrand is Gamma22^T w_b + u2_j (u2_j the nominal (16) at
    t_j: only the reference moves) and r_k = -K_o h sum_(j<k) (Gamma22^T w_b + u2_j), whatever the quadrature;
    the body torque is the nominal one minus r_k (T^T [0; -r; 0] = -J_bw^T r), thrust and joint torques
    are unchanged. (A moving state would test the FMU's quadrature, which the doc does not give: not
    checked.)"""
    Ko, h = 10.0, 1e-3
    rng = np.random.default_rng(12)
    c = fmu.instantiate("observer")
    t = 3.0
    state = random_state(rng, oracle)[1:]
    start_robust(fmu, c, t, {"robust.observerGain": Ko}, state)
    wb = state[3]
    estimate = np.zeros(3)
    for k in range(8):
        r = oracle.law(t, *state)
        assert fmu.set_real(c, INPUTS, state_inputs(*state)) == OK
        st, out = fmu.get_real(c, LAG_CHANNELS + JOINTS + ESTIMATE)
        assert st == OK
        integrand = r["dyn"]["Gam"][3:6, 3:6].T @ wb + r["u2"]
        np.testing.assert_allclose(out[11:14], estimate, rtol=0, atol=RTOL * max(np.linalg.norm(integrand), 1.0))
        expected = np.r_[r["thrust"], r["torque"] - estimate, r["tau"]]
        assert np.abs(np.array(out[:11]) - expected).max() < RTOL * np.linalg.norm(r["gen"][2:]), k
        assert fmu.lib.fmi2DoStep(c, t, h, 1) == OK
        t += h
        estimate = estimate - Ko * h * integrand
    fmu.lib.fmi2FreeInstance(c)
