"""Figures 3–6 of the paper from one run: end-effector and CoM per axis against their
references, orientation errors, inputs with their limits; disturbance windows shaded."""
import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only, no display: before pyplot is imported
import matplotlib.pyplot as plt  # noqa: E402  (must follow matplotlib.use)

SHADES = {"base": ("tab:green", "push on the helicopter"), "ee": ("tab:orange", "wrench on the end-effector")}


def _shade(ax, res):
    for w in res.scenario.wrenches:
        c, label = SHADES[w.target]
        ax.axvspan(w.t_start, w.t_stop, color=c, alpha=0.15, lw=0)


def _finish(fig, path, title):
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figures(res, out_dir):
    t = res.col("t")
    name = res.scenario.name
    paths = []
    # Fig. 3: end-effector position per axis and its error
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    wps = res.scenario.waypoints
    for k, ax in enumerate(axes[:3]):
        ax.plot(t, res.col(f"ee_ref[{k+1}]"), "k--", lw=1, label="reference")
        ax.plot(t, res.col(f"ee[{k+1}]"), lw=1.2, label="end-effector")
        if wps:  # a mission's commanded poses (the Trajectory FMU joins them)
            ax.plot([w.time for w in wps], [w.position[k] for w in wps], "D", color="tab:pink", ms=4, label="waypoints")
        ax.set_ylabel(f"{'xyz'[k]} [m]")
        _shade(ax, res)
    axes[0].legend(loc="upper right", fontsize=8)
    err = np.linalg.norm(np.column_stack([res.col(f"ee_err[{k}]") for k in (1, 2, 3)]), axis=1)
    axes[3].semilogy(t, np.maximum(err, 1e-9), lw=1)
    axes[3].set_ylabel("|error| [m]")
    axes[3].set_xlabel("t [s]")
    _shade(axes[3], res)
    p = out_dir / "fig3_end_effector.png"
    _finish(fig, p, f"{name}: end-effector position (Fig. 3)")
    paths.append(p)
    # Fig. 4: CoM per axis
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, res.col(f"com_ref[{k+1}]"), "k--", lw=1, label="reference x_d")
        ax.plot(t, res.col(f"com[{k+1}]"), lw=1.2, label="CoM x_g")
        ax.set_ylabel(f"{'xyz'[k]} [m]")
        _shade(ax, res)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    p = out_dir / "fig4_com.png"
    _finish(fig, p, f"{name}: centre of mass (Fig. 4)")
    paths.append(p)
    # Fig. 5: orientation errors
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k in (1, 2, 3):
        axes[0].plot(t, res.col(f"eR[{k}]"), lw=1, label=f"e_R,{'xyz'[k-1]}")
    axes[0].set_ylabel("UAV e_R")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].semilogy(t, np.maximum(res.col("ee_angle_err"), 1e-9), lw=1)
    axes[1].set_ylabel("EE angle error [rad]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        _shade(ax, res)
    p = out_dir / "fig5_orientation_errors.png"
    _finish(fig, p, f"{name}: UAV and end-effector orientation errors (Fig. 5)")
    paths.append(p)
    # Fig. 6: inputs and limits
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    axes[0].plot(t, res.col("thrust_cmd"), lw=1, label="command")
    if res.scenario.lag:
        axes[0].plot(t, res.col("thrust_applied"), lw=1, label="applied (lag)")
    for lim in res.limits["thrust"]:
        axes[0].axhline(lim, color="r", ls=":", lw=1)
    axes[0].set_ylabel("thrust [N]")
    axes[0].legend(loc="upper right", fontsize=8)
    for k in (1, 2, 3):
        axes[1].plot(t, res.col(f"torque_cmd[{k}]"), lw=1, label=f"mu_{'xyz'[k-1]}")
    for lim in sorted(set(res.limits["torque"])):
        for s in (1, -1):
            axes[1].axhline(s * lim, color="r", ls=":", lw=1)
    axes[1].set_ylabel("body torque [N m]")
    axes[1].legend(loc="upper right", fontsize=8, ncol=3)
    for k in range(1, 8):
        axes[2].plot(t, res.col(f"tau_cmd[{k}]"), lw=1, label=f"tau_{k}")
    for lim in sorted(set(res.limits["tau"])):
        for s in (1, -1):
            axes[2].axhline(s * lim, color="r", ls=":", lw=0.8)
    axes[2].set_ylabel("joint torque [N m]")
    axes[2].legend(loc="upper right", fontsize=7, ncol=4)
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        _shade(ax, res)
    p = out_dir / "fig6_inputs.png"
    _finish(fig, p, f"{name}: inputs and their limits (Fig. 6)")
    paths.append(p)
    return paths
