"""AerialManipulatorPlant through FMI: validation, free fall under fmpy.simulate_fmu,
trajectories against an independent integration with Pinocchio's aba (with a payload at the
end-effector, Pinocchio's appended body), and bad parameters and payloads."""
import math

import numpy as np
import pinocchio as pin
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from amfmu.interface import array
from conftest import ROOT, build_fmu
from fmi2raw import ERROR, OK, WARNING, Fmu

URDF = ROOT / "resources/aerial_manipulator.urdf"


@pytest.fixture(scope="module")
def plant_fmu():
    return build_fmu("AerialManipulatorPlant")


@pytest.fixture
def fmu(plant_fmu):
    return Fmu(plant_fmu)


def test_plant_fmu_validates(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_free_fall_under_fmpy_simulate(plant_fmu):
    out = ["base.position[3]", "com.position[3]", "com.position[1]", "q[4]", "energy", "base.R[1,1]"]
    r = simulate_fmu(str(plant_fmu), stop_time=1.0, output_interval=0.01, output=out)
    t = r["time"]
    z0 = 2.0225
    assert np.max(np.abs(r["base.position[3]"] - (z0 - 0.5 * 9.81 * t**2))) < 1e-9
    assert np.max(np.abs(r["com.position[3]"] - (r["com.position[3]"][0] - 0.5 * 9.81 * t**2))) < 1e-9
    assert np.ptp(r["com.position[1]"]) < 1e-12
    assert np.max(np.abs(r["q[4]"] - math.radians(102.49))) < 1e-12  # the arm falls with the base
    assert np.ptp(r["energy"]) < 1e-9 * abs(r["energy"][0])
    assert np.all(r["base.R[1,1]"] == 1.0)


# --- an independent integration: Pinocchio's aba in the same Lie-group RK4 ---------------

def ad(a, b):
    """se(3) bracket [a, b] of twists [v; w] (Pinocchio's motion cross product)."""
    return np.concatenate([np.cross(a[3:], b[:3]) + np.cross(a[:3], b[3:]), np.cross(a[3:], b[3:])])


def dexp_inv(theta, xi):
    out = xi.copy()
    t = theta[:6]
    a1 = ad(t, xi[:6])
    out[:6] = xi[:6] + 0.5 * a1 + ad(t, a1) / 12.0
    return out


class PinPlant:
    """The plant in Pinocchio; a payload (kg, m in the `ee` frame) is a body appended to the
    end-effector's joint at the `ee` frame's placement (Pinocchio's own composition)."""

    def __init__(self, payload_mass=0.0, payload_com=(0.0, 0.0, 0.0)):
        self.model = pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())
        self.model.armature[6:] = 0.1
        self.ee = self.model.getFrameId("ee")
        self.je = self.model.frames[self.ee].parentJoint
        if payload_mass > 0:
            point = pin.Inertia(payload_mass, np.asarray(payload_com, float), np.zeros((3, 3)))
            self.model.appendBodyToJoint(self.je, point, self.model.frames[self.ee].placement)
        self.data = self.model.createData()

    def accel(self, q, v, u):
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q)
        pin.updateFramePlacements(m, d)
        fext = [pin.Force.Zero() for _ in range(m.njoints)]
        p = q[:3]
        fext[1] = d.oMi[1].actInv(pin.Force(u["base.force"], u["base.moment"] + np.cross(p, u["base.force"])))
        pe = d.oMf[self.ee].translation
        fext[self.je] = d.oMi[self.je].actInv(pin.Force(u["ee.force"], u["ee.moment"] + np.cross(pe, u["ee.force"])))
        tau = np.concatenate([[0, 0, u["thrust"]], u["torque"], u["tau"]])
        return pin.aba(m, d, q, v, tau, fext)

    def rk4(self, q, v, u, h):
        m = self.model

        def stage(th):
            return pin.integrate(m, q, th)

        a1 = self.accel(q, v, u)
        k1 = v
        th2, v2 = k1 * h / 2, v + a1 * h / 2
        a2 = self.accel(stage(th2), v2, u)
        k2 = dexp_inv(th2, v2)
        th3, v3 = k2 * h / 2, v + a2 * h / 2
        a3 = self.accel(stage(th3), v3, u)
        k3 = dexp_inv(th3, v3)
        th4, v4 = k3 * h, v + a3 * h
        a4 = self.accel(stage(th4), v4, u)
        k4 = dexp_inv(th4, v4)
        return stage((k1 + 2 * k2 + 2 * k3 + k4) * h / 6), v + (a1 + 2 * a2 + 2 * a3 + a4) * h / 6


def random_case(rng, model):
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    R = pin.Quaternion(quat).matrix()
    q = rng.uniform(model.lowerPositionLimit[7:] * 0.8, model.upperPositionLimit[7:] * 0.8)
    v = np.concatenate([rng.normal(0, 0.5, 6), rng.normal(0, 0.8, 7)])
    u = {"thrust": rng.uniform(300, 800), "torque": rng.normal(0, 20, 3), "tau": rng.normal(0, 5, 7),
         "base.force": rng.normal(0, 30, 3), "base.moment": rng.normal(0, 5, 3),
         "ee.force": rng.normal(0, 20, 3), "ee.moment": rng.normal(0, 5, 3),
         "payload.mass": rng.uniform(0, 10), "payload.com": rng.uniform(-0.25, 0.25, 3)}
    return rng.uniform(-2, 2, 3), R, q, v, u


def elements(fmu, values):
    """{element name: value} for {vector variable of the FMU: values} (the element names from
    its modelDescription, by index; matrices row-major)."""
    return {n: float(x) for base, vals in values.items() for n, x in zip(array(fmu.vars, base), np.ravel(vals), strict=True)}


def set_case(fmu, c, p, R, q, v, u):
    fmu.init(c, params=elements(fmu, {"base0.position": p, "base0.R": R, "base0.velocity": v[:3], "base0.omega": v[3:6],
                                      "q0": q, "qd0": v[6:]}))
    scalars = ("thrust", "payload.mass")
    inputs = {k: u[k] for k in scalars}
    inputs.update(elements(fmu, {k: x for k, x in u.items() if k not in scalars}))
    assert set(inputs) == {n for n, v in fmu.vars.items() if v.get("causality") == "input"}  # every input of the plant
    assert fmu.set_real(c, list(inputs), list(inputs.values())) == OK


def read_state(fmu, c):
    def get(base):
        st, x = fmu.get_real(c, array(fmu.vars, base))
        assert st == OK, base
        return np.array(x)

    vb = np.concatenate([get("base.velocity"), get("base.omega"), get("qd")])
    return get("base.position"), get("base.R").reshape(3, 3), get("q"), vb


@pytest.mark.parametrize("horizon,steps", [(1e-3, 1), (1.0, 1000), (1.0, 1)])
def test_trajectories_match_pinocchio_aba_with_the_same_rk4(fmu, horizon, steps):
    """(1.0, 1): one 1 s communication step, substepped inside the FMU at 1 ms."""
    rng = np.random.default_rng(int(horizon * 1000) + steps)
    worst = 0.0
    for case in range(5):
        p, R, q, v, u = random_case(rng, PinPlant().model)
        ref = PinPlant(u["payload.mass"], u["payload.com"])
        c = fmu.instantiate(f"traj{case}")
        set_case(fmu, c, p, R, q, v, u)
        h = horizon / steps
        for k in range(steps):
            assert fmu.lib.fmi2DoStep(c, k * h, h, 1) in (OK, WARNING)  # warning: a joint left its limits
        fp, fR, fq, fv = read_state(fmu, c)
        fmu.lib.fmi2FreeInstance(c)
        qq = np.concatenate([p, pin.Quaternion(R).coeffs(), q])
        vv = v.copy()
        n = int(round(horizon / 1e-3))
        for _ in range(n):
            qq, vv = ref.rk4(qq, vv, u, 1e-3)
        Rr = pin.Quaternion(qq[3:7]).matrix()
        x_ref = np.concatenate([qq[:3], Rr.ravel(), qq[7:], vv])
        x_fmu = np.concatenate([fp, fR.ravel(), fq, fv])
        worst = max(worst, np.linalg.norm(x_fmu - x_ref) / np.linalg.norm(x_ref))
    print(f"horizon {horizon} s in {steps} steps: worst relative deviation from Pinocchio {worst:.2e}")
    assert worst <= 1e-9


def write_urdf(tmp_path, old, new):
    text = URDF.read_text()
    assert old in text
    p = tmp_path / "robot.urdf"
    p.write_text(text.replace(old, new, 1))
    return str(p)


@pytest.mark.parametrize("edit,expect", [
    (('<mass value="37.6"/>', '<mass value="-2.0"/>'), "link 'helicopter' has an invalid mass -2"),
    (('ixx="1.46" ixy="0" ixz="0" iyy="0.36"', 'ixx="1.46" ixy="2.0" ixz="0" iyy="0.36"'), "not positive definite"),
    (None, "cannot read robot description"),
])
def test_bad_robot_descriptions_fail_initialization_with_a_clear_error(fmu, tmp_path, edit, expect):
    path = write_urdf(tmp_path, *edit) if edit else str(tmp_path / "missing.urdf")
    c = fmu.instantiate("badurdf")
    fmu.enter_init(c, strings={"robotDescription": path})
    assert fmu.lib.fmi2ExitInitializationMode(c) == ERROR
    msg = fmu.messages(ERROR)[-1]
    assert "robotDescription" in msg and expect in msg, msg
    fmu.lib.fmi2FreeInstance(c)


def test_a_non_orthonormal_initial_rotation_is_refused(fmu):
    c = fmu.instantiate("badR")
    fmu.enter_init(c, params={"base0.R[1,2]": 0.1})
    assert fmu.lib.fmi2ExitInitializationMode(c) == ERROR
    assert "base0.R is not a rotation matrix" in fmu.messages(ERROR)[-1]
    fmu.lib.fmi2FreeInstance(c)


def test_a_user_urdf_path_is_loaded(fmu, tmp_path):
    # the same robot with a heavier helicopter: the total mass shows in the free-fall energy
    path = write_urdf(tmp_path, '<mass value="37.6"/>', '<mass value="40.6"/>')
    c = fmu.instantiate("userurdf")
    fmu.enter_init(c, strings={"robotDescription": path})
    assert fmu.lib.fmi2ExitInitializationMode(c) == OK
    st, (e, zg) = fmu.get_real(c, ["energy", "com.position[3]"])
    assert st == OK and abs(e - 57.8 * 9.81 * zg) < 1e-9 * e
    fmu.lib.fmi2FreeInstance(c)


def test_joint_limit_violation_is_flagged_and_logged_once(fmu):
    c = fmu.instantiate("limits")
    fmu.enter_init(c, params={"q0[7]": math.radians(169.0), "qd0[7]": 3.0, "g": 0.0})
    assert fmu.lib.fmi2ExitInitializationMode(c) == OK
    flag = fmu.vr("jointLimit[7]")
    import ctypes as C
    out = (C.c_int * 1)()
    for k in range(100):
        assert fmu.lib.fmi2DoStep(c, k * 1e-3, 1e-3, 1) in (OK, WARNING)
    assert fmu.lib.fmi2GetBoolean(c, (C.c_uint * 1)(flag), 1, out) == OK and out[0] == 1
    warnings = [m for m in fmu.messages(WARNING) if "lwr_a7" in m]
    assert len(warnings) == 1 and "reported, not enforced" in warnings[0]
    fmu.lib.fmi2FreeInstance(c)


def test_bad_payloads_are_refused_naming_the_input(fmu):
    """payload.mass in [0, 10] kg and each payload.com component in [-0.5, 0.5] m are refused
    when set; a payload farther than 0.5 m from the end-effector point fails the step."""
    for names, values, message in [
        (["payload.mass"], [10.5], "value 10.5 for 'payload.mass' is outside [0, 10]"),
        (["payload.mass"], [-1.0], "value -1 for 'payload.mass' is outside [0, 10]"),
        (["payload.com[2]"], [-0.6], "value -0.6 for 'payload.com[2]' is outside [-0.5, 0.5]"),
        (["payload.mass", "payload.com[1]", "payload.com[2]"], [2.0, 0.4, 0.4],
         "input payload.com is 0.5657 m from the end-effector point, more than 0.5 m"),
    ]:
        c = fmu.instantiate("payload")
        fmu.init(c)
        st = fmu.set_real(c, names, values)
        if st == OK:
            st = fmu.lib.fmi2DoStep(c, 0.0, 1e-3, 1)
        assert st == ERROR and message in fmu.messages(ERROR)[-1], fmu.messages(ERROR)[-1:]
        fmu.lib.fmi2FreeInstance(c)


def test_a_payload_picked_and_released_between_steps_matches_pinocchio(fmu):
    """The payload is taken at each communication point: 300 steps without, 300 with 4 kg,
    300 without again, against Pinocchio with the model switched at the same points."""
    rng = np.random.default_rng(11)
    p, R, q, v, u = random_case(rng, PinPlant().model)
    u["payload.mass"], u["payload.com"] = 0.0, np.zeros(3)
    c = fmu.instantiate("pick")
    set_case(fmu, c, p, R, q, v, u)
    qq, vv = np.concatenate([p, pin.Quaternion(R).coeffs(), q]), v.copy()
    com = np.array([0.05, 0.0, 0.02])
    k = 0
    for mass in (0.0, 4.0, 0.0):
        assert fmu.set_real(c, ["payload.mass", *array(fmu.vars, "payload.com")], [mass, *com]) == OK
        ref = PinPlant(mass, com)
        for _ in range(300):
            assert fmu.lib.fmi2DoStep(c, k * 1e-3, 1e-3, 1) in (OK, WARNING)
            qq, vv = ref.rk4(qq, vv, u, 1e-3)
            k += 1
    fp, fR, fq, fv = read_state(fmu, c)
    fmu.lib.fmi2FreeInstance(c)
    x_ref = np.concatenate([qq[:3], pin.Quaternion(qq[3:7]).matrix().ravel(), qq[7:], vv])
    x_fmu = np.concatenate([fp, fR.ravel(), fq, fv])
    dev = np.linalg.norm(x_fmu - x_ref) / np.linalg.norm(x_ref)
    print(f"picked and released: relative deviation from Pinocchio {dev:.2e}")
    assert dev <= 1e-9
