"""summary.json: the numbers the checks and the closing table read."""
import numpy as np

from .cosim import Result


def window_mask(t, t_end):
    """t in [2, T] outside [4, 6] and [9, 12]."""
    return (t >= 2.0) & (t <= t_end) & ~((t >= 4.0) & (t <= 6.0)) & ~((t >= 9.0) & (t <= 12.0))


def _max(x):
    return float(np.max(x)) if x.size else None


def summary(res: Result) -> dict:
    t = res.col("t")
    ee_err = np.linalg.norm(res.data[:, _cols(res, "ee_err")], axis=1)
    ang = res.col("ee_angle_err")
    com_err = np.linalg.norm(res.data[:, _cols(res, "com_err")], axis=1)
    e_r = np.linalg.norm(res.data[:, _cols(res, "eR")], axis=1)
    m = window_mask(t, t[-1])
    after2 = t >= 2.0
    cmd = res.data[:, _cols(res, "thrust_cmd") + _cols(res, "torque_cmd") + _cols(res, "tau_cmd")]
    raw = res.data[:, _cols(res, "thrust_raw") + _cols(res, "torque_raw") + _cols(res, "tau_raw")]
    saturated = np.any(np.abs(raw - cmd) > 1e-9, axis=1)
    late = t >= 1.0
    quiet = ~((t >= 4.0) & (t <= 6.0)) & ~((t >= 9.0) & (t <= 12.0))
    names = ["thrust", "torque[1]", "torque[2]", "torque[3]"] + [f"tau[{k}]" for k in range(1, 8)]
    inputs = {n: {"min": float(np.min(cmd[:, i])), "max": float(np.max(cmd[:, i]))} for i, n in enumerate(names)}
    s = {
        "scenario": res.scenario.name,
        "master": getattr(res, "master", "feedthrough"),
        # the controller's outputs of each row belong to that row's time (sampling.lawTime)
        "controller_law_time_offset_max_s": float(getattr(res, "law_time_offset", 0.0)),
        # whether the controller predicted (it tells Jacobi from Gauss-Seidel: sampling.detectOrder)
        "controller_sampling": getattr(res, "controller_order", None),
        "diverged": bool(res.diverged),
        "divergence": res.reason or None,
        "t_end": float(t[-1]),
        "ee_position_error_max_m": _max(ee_err[m]),
        "ee_position_error_rms_m": float(np.sqrt(np.mean(ee_err[m] ** 2))) if m.any() else None,
        "ee_position_peak_heli_push_m": _max(ee_err[(t >= 4.0) & (t <= 6.0)]),
        "ee_position_peak_ee_wrench_m": _max(ee_err[(t >= 9.0) & (t <= 12.0)]),
        "ee_position_error_after_13s_max_m": _max(ee_err[t >= 13.0]),
        "ee_orientation_error_max_rad": _max(ang[m]),
        "com_error_max_m": _max(com_err[after2]),
        "uav_attitude_error_max_rad": _max(e_r[after2]),
        "inputs": inputs,
        "limits": res.limits,
        "saturated_fraction_after_1s": float(np.mean(saturated[late])) if late.any() else None,
        "saturated_fraction_after_1s_outside_windows": float(np.mean(saturated[late & quiet])) if (late & quiet).any() else None,
        "j3_condition_max": float(np.max(res.col("j3_cond"))),
        "joint_limit_violations": res.joint_limit_violations(),
        "wall_time_s": res.wall_time,
        "time_in_fmus_s": res.time_in_fmus,
        "real_time_factor": float(t[-1] / res.wall_time) if res.wall_time > 0 else None,
    }
    return s


def _cols(res, prefix):
    from .cosim import COL

    return [i for c, i in COL.items() if c == prefix or c.startswith(prefix + "[")]


def checks(s: dict, criteria: dict) -> list:
    """(name, limit, value, passed) for every criterion of the scenario; a diverged run fails all."""
    out = []
    for key, limit in criteria.items():
        v = s.get(key)
        ok = (not s["diverged"]) and v is not None and v <= limit
        out.append((key, limit, v, ok))
    return out
