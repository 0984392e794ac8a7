"""The robot as the 3D replay draws it (replay.py): per link of the URDF the shapes in its own
frame (urdf_geometry: cylinders sized from the offsets to the next joints and the link's mass
and axial inertia, the joints' discs, the tool point), the helicopter as the box of its inertia
with a nose, a mast and two rotor discs (display-only geometry the URDF does not carry)."""
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .fmu import HarnessError
from .interface import ROOT

URDF = ROOT / "resources" / "aerial_manipulator.urdf"


class ReplayError(HarnessError):
    """The replay cannot be written (a missing column, file or tool), with what to do."""


# Display-only geometry the URDF does not carry: the rotors (Table I: two, 2.54 m in
# diameter; spin axes tilted +-12 deg about body x from body z, the plant's rotor*.axis
# defaults), their hubs on a mast above the fuselage (an assumption: the spec gives no hub
# position).
ROTOR_DIAMETER = 2.54
ROTOR_TILT_DEG = 12.0
ROTOR_HUB = (0.0, 0.0, 0.55)  # m, body frame, between the two hubs
ROTOR_HUB_SPACING = 0.16  # m along body y


def _floats(text, n=3):
    v = [float(x) for x in (text or "").split()]
    return v if len(v) == n else [0.0] * n


def _rpy_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quat(R):
    """(x, y, z, w) of a rotation matrix."""
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(R, dtype=float))
    q.normalize()
    return [float(c) for c in q.coeffs()]


def urdf_geometry(urdf: Path = URDF) -> dict:
    """Per link of the URDF, the shapes that draw it in its own frame, and the URDF's root link.

    A link's <visual> boxes, cylinders and spheres when it has some; else a cylinder from the
    link frame to each child joint further than 5 mm away, of the radius of a solid cylinder
    with the link's mass and its inertia about that axis (r = sqrt(2 I / m)), a drum along
    each revolute joint's axis, and for a link without such a child a flange disc out to
    twice its CoM offset. The root link (the helicopter): the box of its inertia (the solid
    box with its mass and principal moments), a nose on +x, a mast and the two rotor discs."""
    root = ET.parse(urdf).getroot()
    links, joints = {}, []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        info = {"mass": 0.0, "com": [0.0, 0.0, 0.0], "inertia": np.zeros((3, 3)), "visuals": []}
        if inertial is not None:
            m = inertial.find("mass")
            info["mass"] = float(m.get("value")) if m is not None else 0.0
            o = inertial.find("origin")
            info["com"] = _floats(o.get("xyz")) if o is not None else [0.0, 0.0, 0.0]
            Rin = _rpy_matrix(_floats(o.get("rpy"))) if o is not None else np.eye(3)
            i = inertial.find("inertia")
            if i is not None:
                g = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
                inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                                    [g["ixz"], g["iyz"], g["izz"]]])
                info["inertia"] = Rin @ inertia @ Rin.T
        for vis in link.findall("visual"):
            o = vis.find("origin")
            xyz = np.array(_floats(o.get("xyz")) if o is not None else [0.0] * 3)
            R = _rpy_matrix(_floats(o.get("rpy"))) if o is not None else np.eye(3)
            geom = vis.find("geometry")
            if geom is None:
                continue
            if (b := geom.find("box")) is not None:
                info["visuals"].append({"kind": "box", "size": _floats(b.get("size")), "center": xyz.tolist(),
                                        "rotation": _quat(R)})
            elif (c := geom.find("cylinder")) is not None:
                r, length = float(c.get("radius")), float(c.get("length"))
                half = R @ np.array([0.0, 0.0, length / 2])
                info["visuals"].append({"kind": "cylinder", "radius": r, "from": (xyz - half).tolist(),
                                        "to": (xyz + half).tolist()})
            elif (s := geom.find("sphere")) is not None:
                info["visuals"].append({"kind": "sphere", "radius": float(s.get("radius")), "center": xyz.tolist()})
        links[link.get("name")] = info
    for j in root.findall("joint"):
        o = j.find("origin")
        axis = j.find("axis")
        joints.append({"name": j.get("name"), "type": j.get("type"), "parent": j.find("parent").get("link"),
                       "child": j.find("child").get("link"),
                       "xyz": np.array(_floats(o.get("xyz")) if o is not None else [0.0] * 3),
                       "axis": np.array(_floats(axis.get("xyz")) if axis is not None else [1.0, 0.0, 0.0])})
    children = {j["child"] for j in joints}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise ReplayError(f"{urdf}: {len(roots)} root links ({', '.join(roots)}), the replay needs one (the helicopter)")
    base = roots[0]

    def radius(info, direction):
        m = info["mass"]
        if m <= 0:
            return 0.03
        d = np.asarray(direction, dtype=float)
        d = d / np.linalg.norm(d)
        return float(np.clip(math.sqrt(max(2.0 * float(d @ info["inertia"] @ d) / m, 0.0)), 0.02, 0.15))

    shapes = {}
    for name, info in links.items():
        out = []
        if name == base:
            out += _helicopter(info)
        elif info["visuals"]:
            out += [dict(v, role="link") for v in info["visuals"]]
        else:
            segments = [j["xyz"] for j in joints if j["parent"] == name and np.linalg.norm(j["xyz"]) > 0.005]
            for d in segments:
                out.append({"kind": "cylinder", "role": "link", "radius": radius(info, d), "from": [0.0, 0.0, 0.0],
                            "to": d.tolist()})
            if not segments and info["mass"] > 0:
                com = np.array(info["com"], dtype=float)
                d = com if np.linalg.norm(com) > 0.005 else np.array([0.0, 0.0, 0.01])
                out.append({"kind": "cylinder", "role": "flange", "radius": radius(info, d), "from": [0.0, 0.0, 0.0],
                            "to": (2 * d).tolist()})
        if not out and info["mass"] <= 0 and not any(j["parent"] == name for j in joints):
            out.append({"kind": "sphere", "role": "tool", "radius": 0.022, "center": [0.0, 0.0, 0.0]})  # a frame: the tool point
        parent_joint = next((j for j in joints if j["child"] == name), None)
        if parent_joint is not None and parent_joint["type"] in ("revolute", "continuous") and out:
            a = parent_joint["axis"] / np.linalg.norm(parent_joint["axis"])
            r = 1.12 * max(s.get("radius", 0.03) for s in out)
            out.append({"kind": "cylinder", "role": "joint", "radius": r, "from": (-1.05 * r * a).tolist(),
                        "to": (1.05 * r * a).tolist()})
        shapes[name] = out
    return {"base": base, "shapes": shapes}


def _helicopter(info) -> list[dict]:
    m = info["mass"]
    ev = np.linalg.eigvalsh(info["inertia"]) if m > 0 else np.zeros(3)
    diag = np.diag(info["inertia"])
    if m > 0 and np.allclose(info["inertia"], np.diag(diag)):
        ixx, iyy, izz = diag
    else:
        ixx, iyy, izz = ev
    # the solid box with the same mass and principal moments: I_x = m (b^2 + c^2) / 12 ...
    size = [math.sqrt(max(6.0 * (a + b - c) / m, 0.01)) if m > 0 else 0.4
            for a, b, c in ((iyy, izz, ixx), (ixx, izz, iyy), (ixx, iyy, izz))]
    sx, sy, sz = size
    out = [{"kind": "box", "role": "fuselage", "size": size, "center": [0.0, 0.0, 0.0]},
           {"kind": "cone", "role": "nose", "radius": 0.25 * min(sy, sz), "from": [sx / 2, 0.0, 0.0],
            "to": [sx / 2 + 0.14, 0.0, 0.0]},  # the heading, body +x
           {"kind": "cylinder", "role": "mast", "radius": 0.025, "from": [0.0, 0.0, sz / 2], "to": list(ROTOR_HUB)}]
    for sign in (1, -1):
        tilt = math.radians(ROTOR_TILT_DEG) * sign
        axis = [0.0, -math.sin(tilt), math.cos(tilt)]  # R_x(tilt) e_z
        hub = [ROTOR_HUB[0], ROTOR_HUB[1] - sign * ROTOR_HUB_SPACING / 2, ROTOR_HUB[2]]
        out.append({"kind": "disc", "role": "rotor", "radius": ROTOR_DIAMETER / 2, "center": hub, "axis": axis})
    return out
