"""The 3D replay of a run: `RUN_DIR/replay.html`, one self-contained page (three.js, the
viewer and the run's data inlined) that opens from the file alone, offline.

What the page shows comes from the run's time series (`RUN_DIR/timeseries.csv`, the columns
of cosim.COLUMNS): the base pose (`base_p[1..3]`, `base_R[1..9]` row-major, body -> world)
and the joint angles `q[1..7]` give, through Pinocchio's forward kinematics of
resources/aerial_manipulator.urdf on a free-flyer root, the pose of every link at every
display frame (`fps` of them per second); the page only places the bodies (no kinematics in
JavaScript). The links are drawn as cylinders sized from the URDF (the offset to the next
joint, the radius of the solid cylinder with the link's mass and axial inertia), the
helicopter as the box of its inertia with two rotor discs; the end-effector path (Pinocchio's
`ee` frame) against `ee_ref`, the CoM, the external wrenches (`base_force`, `ee_force`, and
`base_moment`, `ee_moment` when the series has them) as arrows, and the joints outside their
URDF limits in red. The plot of |ee_err| keeps every sample (min/max per pixel column).

The JavaScript: tools/replay/src/viewer.js and page.html (plain files, no build), and
tools/replay/vendor/three-bundle.min.js, three.js (MIT) and its OrbitControls bundled by
esbuild, committed so that writing a page needs neither Node.js nor a network; `npm ci && npm
run build` in tools/replay regenerates it from the versions pinned in package-lock.json, and
this module does that itself when the file is missing.

`amfmu view RUN_DIR ...` (or `python -m amfmu.replay RUN_DIR ...`) writes the page of any run;
`--screenshot PNG --at T` also renders it in headless Chromium (browser.py); the robot's shapes
from the URDF are replay_robot.py's."""

import base64
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from .fmu import HarnessError
from .interface import ROOT
from .replay_robot import URDF, ReplayError, urdf_geometry

JS_DIR = ROOT / "tools" / "replay"
BUNDLE = JS_DIR / "vendor" / "three-bundle.min.js"
PAGE = JS_DIR / "src" / "page.html"
VIEWER = JS_DIR / "src" / "viewer.js"
FORMAT = "amfmu-replay/1"
FPS = 100.0  # display frames per second of simulated time (poses); the plot keeps every sample


def vec(name, n):
    return [f"{name}[{k}]" for k in range(1, n + 1)]


# what the page needs of the time series, and what it shows when present
REQUIRED = ["t"] + vec("ee", 3) + vec("ee_ref", 3) + vec("ee_err", 3) + vec("com", 3) + vec("q", 7) \
    + vec("base_p", 3) + vec("base_R", 9)
OPTIONAL = vec("com_ref", 3) + vec("base_force", 3) + vec("base_moment", 3) + vec("ee_force", 3) + vec("ee_moment", 3)

# the external wrenches: (column prefix, label, where it acts, colour of the force, of the moment);
# the colours and labels of the figures' shaded windows (plots.SHADES)
WRENCHES = [("base", "push on the helicopter", "base", "#2ca02c", "#1a6b1a"),
            ("ee", "wrench on the end-effector", "ee", "#ff7f0e", "#b35300")]
FORCE_SCALE = 0.01  # m of arrow per N
CAMERA_OFFSET = (2.5, -3.2, 0.9)  # m, from the point the camera looks at (between base and end-effector)
MOMENT_SCALE = 0.02  # m of arrow per N m

COLOURS = {
    "roles": {
        "fuselage": {"color": "#1f5fa8", "roughness": 0.45, "metalness": 0.2, "opacity": 0.82, "depth_write": True},
        "nose": {"color": "#f5c400", "roughness": 0.5},
        "mast": {"color": "#3a3f45", "roughness": 0.5},
        "rotor": {"color": "#7d8a96", "opacity": 0.1, "roughness": 0.8},
        "rotor_rim": {"color": "#6c7680", "roughness": 0.6},
        "link": {"color": "#dde1e6", "roughness": 0.5, "metalness": 0.05},
        "joint": {"color": "#69737d", "roughness": 0.5},
        "flange": {"color": "#69737d", "roughness": 0.5},
        "tool": {"color": "#17a2b8", "roughness": 0.4},
    },
    "limit": "#d62728",
    "ee_path": "#17a2b8",
    "ee_ref": "#222222",
    "waypoint": "#d63384",
    "com": "#9467bd",
    "plot": "#1f77b4",
}


# ---- the time series ----

def read_timeseries(path: Path) -> tuple[list[str], np.ndarray]:
    """The columns and rows of a timeseries.csv (header line, then numbers)."""
    path = Path(path)
    if not path.is_file():
        raise ReplayError(f"{path}: no such file (a run directory holds timeseries.csv: amfmu run SCENARIO)")
    with path.open() as f:
        header = f.readline().strip()
    columns = [c.strip() for c in header.split(",")]
    missing = [c for c in REQUIRED if c not in columns]
    if missing:
        raise ReplayError(f"{path} has no column(s) {_ranges(missing)}: the replay needs the base pose (base_p[1..3], "
                          "base_R[1..9]) and the joint angles; the time series predates them, run the scenario again "
                          "(amfmu run SCENARIO)")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(columns):
        raise ReplayError(f"{path}: {data.shape[1]} values a row for {len(columns)} columns")
    if len(data) == 0:
        raise ReplayError(f"{path}: no rows")
    return columns, data


def _ranges(names: list[str]) -> str:
    """`base_p[1..3], base_R[1..9]` for the element lists of vectors, names as they are else."""
    out, groups = [], {}
    for n in names:
        base, sep, rest = n.partition("[")
        if sep:
            groups.setdefault(base, []).append(rest[:-1])
            if len(groups[base]) == 1:
                out.append(base)
        else:
            out.append(n)
    return ", ".join(f"{b}[{g[0]}..{g[-1]}]" if len(g) > 1 else f"{b}[{g[0]}]" if g else b
                     for b, g in ((n, groups.get(n)) for n in out))


def display_rows(t: np.ndarray, fps: float) -> np.ndarray:
    """The rows shown as frames: every `stride`-th row (stride = the sample step that is
    nearest to 1/fps, at least one row) and the last row."""
    if len(t) == 1:
        return np.array([0])
    dt = float(np.median(np.diff(t)))
    stride = max(1, int(round(1.0 / (fps * dt)))) if dt > 0 else 1
    rows = np.arange(0, len(t), stride)
    if rows[-1] != len(t) - 1:
        rows = np.append(rows, len(t) - 1)
    return rows


# ---- the page's data ----

def _b64(a, dtype) -> str:
    """The array as little-endian `dtype`, base64 (what the page decodes into a typed array)."""
    return base64.b64encode(np.asarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode("ascii")


def _windows(t: np.ndarray, active: np.ndarray) -> list[list[float]]:
    """[start, stop] of every run of active rows: from its first row to the first inactive
    row after it (a held input acts over [t_k, t_k+1]), or the last row."""
    out = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out.append([float(t[a]), float(t[min(b, len(t) - 1)])])
    return out


def replay_data(run_dir: Path, fps: float = FPS, urdf: Path = URDF, summary: dict | None = None) -> dict:
    """What the page shows of the run in `run_dir`: its timeseries.csv, and for the title its
    `summary` (default: its summary.json, if any)."""
    import pinocchio as pin

    run_dir = Path(run_dir)
    columns, data = read_timeseries(run_dir / "timeseries.csv")
    col = {c: i for i, c in enumerate(columns)}

    def cols(names):
        return data[:, [col[n] for n in names]]

    # a run that diverged may end in rows without a state: those are not shown
    pose_cols = vec("base_p", 3) + vec("base_R", 9) + vec("q", 7) + vec("ee", 3)
    finite = np.all(np.isfinite(cols(pose_cols)), axis=1)
    if not finite.any():
        raise ReplayError(f"{run_dir / 'timeseries.csv'}: no row with a finite base pose and joint angles")
    n_rows = int(np.flatnonzero(finite)[-1]) + 1
    data = data[:n_rows]
    t = data[:, col["t"]]
    rows = display_rows(t, fps)
    rows = rows[finite[rows]]

    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    pdata = model.createData()
    geometry = urdf_geometry(urdf)
    body_frames = [f for f in model.frames if f.type == pin.FrameType.BODY and f.name in geometry["shapes"]]
    names = [f.name for f in body_frames]
    fids = [model.getFrameId(n) for n in names]
    ee_name = "ee" if "ee" in names else names[-1]
    ee_fid = model.getFrameId(ee_name)
    arm = [j for j in model.joints[2:]]  # the joints after the free flyer (universe, root_joint, ...)
    nq_arm = model.nq - 7
    if nq_arm != 7 or any(j.nq != 1 for j in arm):
        raise ReplayError(f"{urdf}: {nq_arm} joint coordinates after the free flyer, the time series has q[1..7]")
    lower = model.lowerPositionLimit[7:]
    upper = model.upperPositionLimit[7:]
    # the link each joint moves (its child body), for the colour of an excursion
    joint_body = []
    for jid in range(2, model.njoints):
        child = next((f.name for f in body_frames if f.parentJoint == jid), None)
        if child is None:
            raise ReplayError(f"{urdf}: joint {model.names[jid]} moves no link")
        joint_body.append(names.index(child))

    bp, bR, q = cols(vec("base_p", 3)), cols(vec("base_R", 9)).reshape(-1, 3, 3), cols(vec("q", 7))
    origin = np.round(np.mean(bp[rows], axis=0), 3)
    nb = len(names)
    poses = np.zeros((len(rows), nb, 7))
    ee_shown = np.zeros((len(rows), 3))
    for i, r in enumerate(rows):
        quat = pin.Quaternion(bR[r])
        quat.normalize()
        config = np.concatenate([bp[r], quat.coeffs(), q[r]])
        pin.framesForwardKinematics(model, pdata, config)
        for b, fid in enumerate(fids):
            M = pdata.oMf[fid]
            qb = pin.Quaternion(M.rotation)
            qb.normalize()
            poses[i, b, :3] = M.translation - origin
            poses[i, b, 3:] = qb.coeffs()
        ee_shown[i] = pdata.oMf[ee_fid].translation - origin

    outside = (q[rows] < lower) | (q[rows] > upper)
    mask = (outside * (1 << np.arange(7))).sum(axis=1).astype(np.uint8)

    # the wrenches: the value at each frame's row, or, when that is zero, the largest in the
    # frame's bucket of rows (a pulse shorter than a frame still shows)
    wrenches = []
    stride = int(rows[1] - rows[0]) if len(rows) > 1 else 1
    for prefix, label, at, colour, mcolour in WRENCHES:
        fc, mc = vec(f"{prefix}_force", 3), vec(f"{prefix}_moment", 3)
        has_f, has_m = all(c in col for c in fc), all(c in col for c in mc)
        if not has_f and not has_m:
            continue
        f = cols(fc) if has_f else np.zeros((len(t), 3))
        m = cols(mc) if has_m else np.zeros((len(t), 3))
        has_m = has_m and bool(np.any(m != 0))  # moments that stay zero are not drawn
        active = (np.abs(f).sum(axis=1) + np.abs(m).sum(axis=1)) > 0
        if not active.any():
            continue
        pick = rows.copy()
        for i, r in enumerate(rows):
            if not active[r]:
                lo, hi = max(r - stride // 2, 0), min(r + stride - stride // 2, len(t))
                hits = np.flatnonzero(active[lo:hi])
                if len(hits):
                    pick[i] = lo + hits[np.argmax(np.abs(f[lo + hits]).sum(axis=1) + np.abs(m[lo + hits]).sum(axis=1))]
        # the arrow stops short of the body it pushes: the fuselage's half length, or 2 cm at the end-effector
        box = next((sh["size"] for sh in geometry["shapes"][geometry["base"]] if sh["role"] == "fuselage"), [0.4] * 3)
        gap, radius = (0.5 * max(box) + 0.03, 0.022) if at == "base" else (0.02, 0.016)
        wrenches.append({"label": label, "at": at, "body": geometry["base"], "color": colour, "moment_color": mcolour,
                         "gap": gap, "radius": radius,
                         "force": _b64(f[pick], np.float32),
                         "moment": _b64(m[pick], np.float32) if has_m else None,
                         "windows": _windows(t, active)})

    err = np.linalg.norm(cols(vec("ee_err", 3)), axis=1)
    uniform = len(t) > 1 and np.allclose(t, t[0] + np.arange(len(t)) * (t[-1] - t[0]) / (len(t) - 1), rtol=0, atol=1e-9)
    plot = {"err": _b64(err, np.float32), "t0": float(t[0]),
            "dt": float((t[-1] - t[0]) / (len(t) - 1)) if len(t) > 1 else 1.0}
    if not uniform and len(t) > 1:
        plot["t"] = _b64(t, np.float64)

    if summary is None and (run_dir / "summary.json").is_file():
        try:
            summary = json.loads((run_dir / "summary.json").read_text())
        except ValueError:
            summary = None
    summary = summary or {}
    name = summary.get("scenario") or run_dir.name
    description = _description(name)
    waypoints = _waypoints(name)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    sub = [description] if description else []
    shown = 1.0 / (stride * dt) if dt > 0 else 0.0
    sub.append(f"{t[-1] - t[0]:g} s at {1e3 * dt:g} ms, shown at {shown:.0f} frames/s")
    if summary.get("master"):
        sub.append(f"master {summary['master']}")
    if summary.get("diverged"):
        sub.append(f"stopped: {summary.get('divergence') or 'diverged'}")
    ref_missing = "com_ref[1]" not in col
    legend = [(COLOURS["roles"]["fuselage"]["color"], "helicopter (box of its inertia), nose +x"),
              (COLOURS["roles"]["link"]["color"], "arm links (URDF)"),
              (COLOURS["limit"], "joint outside its URDF limits"),
              (COLOURS["ee_path"], "end-effector path"), (COLOURS["ee_ref"], "reference (dashed)"),
              (COLOURS["com"], "CoM" + ("" if ref_missing else " (wire: its reference)"))]
    if waypoints:
        legend.append((COLOURS["waypoint"], "waypoints of the mission (Trajectory FMU)"))
    for w in wrenches:
        legend.append((w["color"], f"{w['label']}: force {FORCE_SCALE * 1e3:g} mm/N"
                       + (f", moment (two heads) {MOMENT_SCALE * 1e3:g} mm/(N m)" if w["moment"] else "")))
    return {
        "format": FORMAT,
        "title": name,
        "subtitle": " · ".join(sub),
        "origin": origin.tolist(),
        "base_body": geometry["base"],
        "ee_body": ee_name,
        "bodies": [{"name": n, "shapes": geometry["shapes"][n]} for n in names],
        "joints": [{"label": f"q{k + 1}", "name": model.names[k + 2], "body": joint_body[k],
                    "lower_deg": math.degrees(lower[k]), "upper_deg": math.degrees(upper[k])} for k in range(7)],
        "frames": {"n": len(rows), "t": _b64(t[rows], np.float64), "row": _b64(rows, np.int32),
                   "poses": _b64(poses, np.float32), "ee": _b64(ee_shown, np.float32),
                   "ee_ref": _b64(cols(vec("ee_ref", 3))[rows] - origin, np.float32),
                   "com": _b64(cols(vec("com", 3))[rows] - origin, np.float32),
                   "com_ref": None if ref_missing else _b64(cols(vec("com_ref", 3))[rows] - origin, np.float32),
                   "q": _b64(q[rows], np.float32), "limit_mask": _b64(mask, np.uint8)},
        "wrenches": wrenches,
        # the mission's waypoints (scenario [[waypoint]]): positions relative to the origin, times
        "waypoints": [{"t": float(w.time), "p": (np.asarray(w.position, dtype=float) - origin).tolist()} for w in waypoints],
        "force_scale": FORCE_SCALE,
        "camera_offset": list(CAMERA_OFFSET),
        "moment_scale": MOMENT_SCALE,
        "plot": plot,
        "colours": COLOURS,
        "legend": legend,
    }


def _waypoints(name: str) -> list:
    """The [[waypoint]] entries of the scenario `name` ([] for none, or a run of a scenario that is gone)."""
    try:
        from . import scenario

        return scenario.load(name).waypoints
    except Exception:
        return []


def _description(name: str) -> str:
    try:
        from . import scenario

        return scenario.load(name).description
    except Exception:  # a run of a scenario that is gone (or a file): no description
        return ""


# ---- the page ----

def three_bundle() -> str:
    """vendor/three-bundle.min.js, built first (npm ci && npm run build) when it is missing."""
    if not BUNDLE.is_file():
        build_bundle()
    return BUNDLE.read_text(encoding="utf-8")


def build_bundle() -> Path:
    """Regenerates tools/replay/vendor/three-bundle.min.js from the pinned package-lock.json."""
    npm = shutil.which("npm")
    if npm is None:
        raise ReplayError(f"{BUNDLE.relative_to(ROOT)} is missing and npm is not installed: install Node.js and npm "
                          f"(Debian: apt-get install nodejs npm), then: cd {JS_DIR.relative_to(ROOT)} && npm ci && npm run build")
    for step in (["ci", "--no-audit", "--no-fund"], ["run", "build"]):
        p = subprocess.run([npm, *step], cwd=JS_DIR, capture_output=True, text=True)
        if p.returncode != 0:
            raise ReplayError(f"npm {' '.join(step)} in {JS_DIR} failed ({p.returncode}):\n{p.stdout}{p.stderr}")
    if not BUNDLE.is_file():
        raise ReplayError(f"npm run build in {JS_DIR} wrote no {BUNDLE.name}")
    return BUNDLE


def page(data: dict) -> str:
    """The self-contained HTML page of `replay_data`."""
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    parts = {"DATA": blob, "THREE": three_bundle(), "VIEWER": VIEWER.read_text(encoding="utf-8"), "FORMAT": FORMAT}
    for k in ("THREE", "VIEWER"):
        if re.search(r"</script", parts[k], re.I):
            raise ReplayError(f"the {k.lower()} script contains '</script' and cannot be inlined")
    return re.sub(r"\{\{(DATA|THREE|VIEWER|FORMAT)\}\}", lambda m: parts[m.group(1)], PAGE.read_text(encoding="utf-8"))


def write(run_dir, out=None, fps: float = FPS, summary: dict | None = None) -> Path:
    """Writes the replay of the run in `run_dir` to `out` (default RUN_DIR/replay.html);
    `summary`: the run's summary when its summary.json is not written yet (results.run_one)."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else run_dir / "replay.html"
    html = page(replay_data(run_dir, fps=fps, summary=summary))
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(out)
    return out


# ---- command line: amfmu view RUN_DIR ... ----

def add_parser(sub):
    """The `view` subcommand on an argparse subparsers object."""
    v = sub.add_parser("view", help="write RUN_DIR/replay.html, the 3D replay of a run (opens offline in a browser)")
    v.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="folders with a timeseries.csv (results/<scenario>)")
    v.add_argument("--out", default=None, help="the page's path (one RUN_DIR only; default RUN_DIR/replay.html)")
    v.add_argument("--fps", type=float, default=FPS, help=f"display frames per simulated second (default {FPS:g})")
    v.add_argument("--screenshot", default=None, metavar="PNG",
                   help="also render the page in headless Chromium and save a PNG (one RUN_DIR only)")
    v.add_argument("--at", type=float, default=None, help="the time of the screenshot, s (default: the start)")
    v.add_argument("--size", default="1280x800", help="the screenshot's size, WIDTHxHEIGHT (default 1280x800)")
    return v


def cmd_view(args) -> int:
    if len(args.run_dirs) > 1 and (args.out or args.screenshot):
        raise ReplayError("--out and --screenshot take one RUN_DIR")
    for d in args.run_dirs:
        path = write(d, args.out, fps=args.fps)
        print(f"{path} ({path.stat().st_size / 1e6:.2f} MB)", flush=True)
        if args.screenshot:
            from . import browser

            w, _, h = args.size.partition("x")
            shot = browser.screenshot(path, args.screenshot, t=args.at, width=int(w), height=int(h))
            print(f"{shot['path']} at t = {shot['state']['t']:g} s", flush=True)
    return 0


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m amfmu.replay", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd")
    add_parser(sub)
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] != "view":
        argv = ["view", *argv]
    try:
        return cmd_view(ap.parse_args(argv))
    except HarnessError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
