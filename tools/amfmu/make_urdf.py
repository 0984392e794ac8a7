"""Write resources/aerial_manipulator.urdf from the numbers of docs/spec/scenario.md.

Helicopter (Table I) as the floating base link, the KUKA LWR 4+ with the public CAD inertials
(lwr4-inertials.csv) scaled to 17.2 kg, the mount (arm base rotated by pi about body x at
r_mount), and the `ee` frame (flange rotated by pi about x). Rerun after changing any number:

    python tools/make_urdf.py [--csv PATH] [--out PATH]    # or: python -m amfmu.make_urdf

A perturbed robot for model-mismatch studies (the plant loads it through its `robotDescription`
parameter while the controller keeps the nominal one; amfmu.sweep's `urdf.*` parameters):

    python tools/make_urdf.py --out /tmp/heavy.urdf --heli-mass-scale 1.1 --heli-inertia-scale 0.8 \\
        --heli-com-shift 0 0 0.01 --arm-com-shift 0.01 0 0 --payload-mass 2

- `--heli-mass-scale s`: helicopter mass s x 37.6 kg (its inertia unchanged);
- `--heli-inertia-scale s` or `sx sy sz`: helicopter inertia diag(sx 1.46, sy 0.36, sz 1.46) kg m^2
  (refused when the scaled moments break the triangle inequality, as the FMUs' loader does);
- `--heli-com-shift x y z`: the helicopter's CoM moved from the body origin (m, body frame);
- `--arm-com-shift x y z`: every arm link's CoM (links 0..7) moved by (x, y, z) in its own frame
  (m); at q = 0 every link frame is parallel to the arm base frame, so the arm's CoM moves by
  that vector there;
- `--payload-mass m`, `--payload-offset x y z`, `--payload-radius r`: a payload at the
  end-effector, the link `payload` on a fixed joint at `payload_offset` in the `ee` frame (m),
  a solid sphere of radius r (default 0.02 m: a point mass whose inertia is positive definite,
  which the URDF loader demands of a link with mass); none when m = 0.

With every perturbation at its nominal value the output is byte-identical to the nominal URDF.
"""
import argparse
import csv
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CSV = ROOT / "docs/spec/lwr4-inertials.csv"
HELI_MASS = 37.6
HELI_INERTIA = (1.46, 0.36, 1.46)
ARM_MASS = 17.2
R_MOUNT = (0.052, 0.0, 0.167)
PAYLOAD_RADIUS = 0.02  # m: the payload sphere (a point mass with a positive-definite inertia)
# (offset from previous frame, axis, limit in degrees, max torque N m, max speed rad/s)
JOINTS = [
    ((0, 0, 0.102), (0, 0, 1), 170, 165.0, 1.92),
    ((0, 0, 0.2085), (0, -1, 0), 120, 165.0, 1.92),
    ((0, 0, 0.1915), (0, 0, 1), 170, 70.0, 2.23),
    ((0, 0, 0.2085), (0, 1, 0), 120, 70.0, 2.23),
    ((0, 0, 0.1915), (0, 0, 1), 170, 70.0, 3.56),
    ((0, 0, 0.1985), (0, -1, 0), 120, 30.0, 3.21),
    ((0, 0, 0.078), (0, 0, 1), 170, 30.0, 3.21),
]


def fmt(x):
    return repr(float(x))


def vec(v):
    return " ".join(fmt(x) for x in v)


def read_rows(path=CSV):
    """The LWR 4+ inertials of lwr4-inertials.csv (before scaling), one dict per link."""
    with open(path) as f:
        return [r for r in csv.DictReader(line for line in f if not line.startswith("#"))]


def _three(v, what):
    v = (v,) * 3 if isinstance(v, int | float) else tuple(v)
    if len(v) != 3 or not all(isinstance(x, int | float) and math.isfinite(x) for x in v):
        raise ValueError(f"{what} must be one number or three finite numbers, not {v!r}")
    return tuple(float(x) for x in v)


def urdf(rows=None, heli_mass_scale=1.0, heli_inertia_scale=1.0, heli_com_shift=(0.0, 0.0, 0.0),
         arm_com_shift=(0.0, 0.0, 0.0), payload_mass=0.0, payload_offset=(0.0, 0.0, 0.0),
         payload_radius=PAYLOAD_RADIUS) -> str:
    """The URDF text: the nominal robot, or with the perturbations of the module's docstring
    (ValueError for values the FMUs would refuse: a mass scale <= 0, inertia scales <= 0 or
    breaking the triangle inequality, a negative payload or a radius <= 0)."""
    rows = read_rows() if rows is None else rows
    inertia_scale = _three(heli_inertia_scale, "heli_inertia_scale")
    heli_com, arm_com = _three(heli_com_shift, "heli_com_shift"), _three(arm_com_shift, "arm_com_shift")
    offset = _three(payload_offset, "payload_offset")
    if not (math.isfinite(heli_mass_scale) and heli_mass_scale > 0):
        raise ValueError(f"heli_mass_scale must be > 0, not {heli_mass_scale!r}")
    heli_inertia = [s * i for s, i in zip(inertia_scale, HELI_INERTIA, strict=True)]
    lo, mid, hi = sorted(heli_inertia)
    if not (lo > 0 and lo + mid >= hi):
        raise ValueError(f"helicopter inertia diag{tuple(heli_inertia)} (scales {inertia_scale}) is not a rigid body's: "
                         "moments must be > 0 and each at most the sum of the other two")
    if not (math.isfinite(payload_mass) and payload_mass >= 0):
        raise ValueError(f"payload_mass must be >= 0 kg, not {payload_mass!r}")
    if not (math.isfinite(payload_radius) and payload_radius > 0):
        raise ValueError(f"payload_radius must be > 0 m, not {payload_radius!r}")
    nominal_heli_com = heli_com == (0.0, 0.0, 0.0)
    heli_com_xyz = "0 0 0" if nominal_heli_com else vec(heli_com)
    scale = ARM_MASS / sum(float(r["mass_kg"]) for r in rows)
    out = ['<?xml version="1.0"?>',
           "<!-- Generated by tools/make_urdf.py from docs/spec/scenario.md; do not edit. -->"]
    perturbation = {"heli_mass_scale": heli_mass_scale, "heli_inertia_scale": inertia_scale, "heli_com_shift": heli_com,
                    "arm_com_shift": arm_com, "payload_mass": payload_mass, "payload_offset": offset}
    nominal = {"heli_mass_scale": 1.0, "heli_inertia_scale": (1.0, 1.0, 1.0), "heli_com_shift": (0.0, 0.0, 0.0),
               "arm_com_shift": (0.0, 0.0, 0.0), "payload_mass": 0.0, "payload_offset": (0.0, 0.0, 0.0)}
    changed = {k: v for k, v in perturbation.items() if v != nominal[k] and not (k == "payload_offset" and payload_mass == 0)}
    if changed:
        out.append("<!-- perturbed: " + ", ".join(f"{k} = {v}" for k, v in changed.items()) + " -->")
    out += ['<robot name="aerial_manipulator">',
            '  <link name="helicopter">',
            '    <inertial>',
            f'      <origin xyz="{heli_com_xyz}" rpy="0 0 0"/>',
            f'      <mass value="{fmt(HELI_MASS * heli_mass_scale)}"/>',
            '      <inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/>'.format(*map(fmt, heli_inertia)),
            '    </inertial>',
            '  </link>']
    for i, r in enumerate(rows):
        name = f"lwr_link_{i}"
        inertia = {k: float(r[k]) * scale for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        com = (r["com_x_m"], r["com_y_m"], r["com_z_m"])
        if arm_com != (0.0, 0.0, 0.0):
            com = tuple(float(c) + d for c, d in zip(com, arm_com, strict=True))
        out += [f'  <link name="{name}">',
                '    <inertial>',
                f'      <origin xyz="{vec(com)}" rpy="0 0 0"/>',
                f'      <mass value="{fmt(float(r["mass_kg"]) * scale)}"/>',
                '      <inertia ' + " ".join(f'{k}="{fmt(v)}"' for k, v in inertia.items()) + '/>',
                '    </inertial>',
                '  </link>']
        if i == 0:
            out += ['  <joint name="mount" type="fixed">',
                    '    <parent link="helicopter"/>', f'    <child link="{name}"/>',
                    f'    <origin xyz="{vec(R_MOUNT)}" rpy="{fmt(math.pi)} 0 0"/>',
                    '  </joint>']
        else:
            off, axis, lim, eff, vel = JOINTS[i - 1]
            out += [f'  <joint name="lwr_a{i}" type="revolute">',
                    f'    <parent link="lwr_link_{i - 1}"/>', f'    <child link="{name}"/>',
                    f'    <origin xyz="{vec(off)}" rpy="0 0 0"/>',
                    f'    <axis xyz="{vec(axis)}"/>',
                    f'    <limit lower="{fmt(-math.radians(lim))}" upper="{fmt(math.radians(lim))}" '
                    f'effort="{fmt(eff)}" velocity="{fmt(vel)}"/>',
                    '  </joint>']
    out += ['  <link name="ee"/>',
            '  <joint name="ee_joint" type="fixed">',
            '    <parent link="lwr_link_7"/>', '    <child link="ee"/>',
            f'    <origin xyz="0 0 0" rpy="{fmt(math.pi)} 0 0"/>',
            '  </joint>']
    if payload_mass > 0:
        i_sphere = 0.4 * payload_mass * payload_radius ** 2
        out += ['  <link name="payload">',
                '    <inertial>',
                '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                f'      <mass value="{fmt(payload_mass)}"/>',
                f'      <inertia ixx="{fmt(i_sphere)}" ixy="0" ixz="0" iyy="{fmt(i_sphere)}" iyz="0" izz="{fmt(i_sphere)}"/>',
                '    </inertial>',
                '  </link>',
                '  <joint name="payload_joint" type="fixed">',
                '    <parent link="ee"/>', '    <child link="payload"/>',
                f'    <origin xyz="{vec(offset)}" rpy="0 0 0"/>',
                '  </joint>']
    out += ['</robot>', '']
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", default=str(CSV))
    ap.add_argument("--out", default=str(ROOT / "resources/aerial_manipulator.urdf"))
    ap.add_argument("--heli-mass-scale", type=float, default=1.0, metavar="S")
    ap.add_argument("--heli-inertia-scale", type=float, nargs="+", default=[1.0], metavar="S",
                    help="one factor for all three moments, or three (x y z)")
    ap.add_argument("--heli-com-shift", type=float, nargs=3, default=[0.0] * 3, metavar=("X", "Y", "Z"))
    ap.add_argument("--arm-com-shift", type=float, nargs=3, default=[0.0] * 3, metavar=("X", "Y", "Z"))
    ap.add_argument("--payload-mass", type=float, default=0.0, metavar="KG")
    ap.add_argument("--payload-offset", type=float, nargs=3, default=[0.0] * 3, metavar=("X", "Y", "Z"))
    ap.add_argument("--payload-radius", type=float, default=PAYLOAD_RADIUS, metavar="M")
    args = ap.parse_args()
    if len(args.heli_inertia_scale) not in (1, 3):
        ap.error("--heli-inertia-scale takes one factor or three")
    rows = read_rows(args.csv)
    inertia = args.heli_inertia_scale[0] if len(args.heli_inertia_scale) == 1 else args.heli_inertia_scale
    try:
        text = urdf(rows, args.heli_mass_scale, inertia, args.heli_com_shift, args.arm_com_shift, args.payload_mass,
                    args.payload_offset, args.payload_radius)
    except ValueError as e:
        ap.error(str(e))
    Path(args.out).write_text(text)
    scale = ARM_MASS / sum(float(r["mass_kg"]) for r in rows)
    print(f"wrote {args.out} (arm inertials scaled by {scale:.12f})")


if __name__ == "__main__":
    main()
