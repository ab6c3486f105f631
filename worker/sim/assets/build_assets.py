"""Generate the robot URDF (6-DoF arm + Inspire-style hand) and the soft-ball mesh.

Run ``python -m worker.sim.assets.build_assets`` after editing; the outputs are committed and a test
checks they match this generator. Collision geometry is primitive shapes only (fast, stable contacts).

Hand frame convention (the palm link, ``PALM_LINK``): origin at the palm centre on the palm surface,
+x toward the fingertips, +z the palm normal n_hand (eq. 7), +y toward the little finger (right hand).
"""

from __future__ import annotations

import numpy as np

from worker.sim.assets import BALL_MESH, ROBOT_URDF

# Hand geometry (metres): palm half-length along x and finger layout along y.
PALM_HALF = 0.045
FINGER_R = 0.008
FINGERS = {"index": -0.027, "middle": -0.009, "ring": 0.009, "pinky": 0.027}
FINGER_LEN = (0.045, 0.035)
THUMB_BASE = (-0.047, -0.035)
THUMB_LEN = (0.035, 0.03, 0.022)

ARM = [  # name, parent offset z, axis, lower, upper, effort, link length, radius, mass
    ("joint1", 0.12, "0 0 1", -2.9, 2.9, 150.0, 0.08, 0.055, 2.0),
    ("joint2", 0.08, "0 1 0", -2.2, 2.2, 150.0, 0.30, 0.045, 1.6),
    ("joint3", 0.30, "0 1 0", -2.8, 2.8, 100.0, 0.12, 0.04, 1.0),
    ("joint4", 0.12, "0 0 1", -3.1, 3.1, 50.0, 0.16, 0.035, 0.8),
    ("joint5", 0.16, "0 1 0", -2.2, 2.2, 50.0, 0.06, 0.035, 0.5),
    ("joint6", 0.06, "0 0 1", -3.1, 3.1, 30.0, 0.03, 0.03, 0.3),
]


def _inertial(mass: float, size: tuple[float, float, float], xyz: str = "0 0 0") -> str:
    x, y, z = size
    ixx, iyy, izz = (mass / 12 * (y * y + z * z), mass / 12 * (x * x + z * z), mass / 12 * (x * x + y * y))
    return (
        f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx:.3e}" ixy="0" ixz="0" iyy="{iyy:.3e}" iyz="0" izz="{izz:.3e}"/></inertial>'
    )


def _shape(geom: str, xyz: str = "0 0 0", rpy: str = "0 0 0", color: str = "grey") -> str:
    origin = f'<origin xyz="{xyz}" rpy="{rpy}"/>'
    return (
        f'<visual>{origin}<geometry>{geom}</geometry><material name="{color}"/></visual>'
        f"<collision>{origin}<geometry>{geom}</geometry></collision>"
    )


def _link(name: str, body: str = "", mass: float = 0.01, size=(0.01, 0.01, 0.01), com: str = "0 0 0") -> str:
    return f'<link name="{name}">{_inertial(mass, size, com)}{body}</link>'


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: str,
    axis: str = "0 0 1",
    rpy: str = "0 0 0",
    limits: tuple[float, float, float, float] | None = None,
) -> str:
    out = f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    out += f'<origin xyz="{xyz}" rpy="{rpy}"/>'
    if kind == "revolute":
        lo, hi, effort, vel = limits
        out += f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="{vel}"/>'
    return out + "</joint>"


def _segment(name: str, length: float, along: str, color: str) -> str:
    """Box finger segment of ``length`` along +x (``along='x'``) or -y (thumb), starting at the joint."""
    if along == "x":
        geom, xyz, size = (
            f'<box size="{length} {2 * FINGER_R} {2 * FINGER_R}"/>',
            f"{length / 2} 0 0",
            (length, 2 * FINGER_R, 2 * FINGER_R),
        )
    else:
        geom, xyz, size = (
            f'<box size="{2 * FINGER_R} {length} {2 * FINGER_R}"/>',
            f"0 {-length / 2} 0",
            (2 * FINGER_R, length, 2 * FINGER_R),
        )
    return _link(name, _shape(geom, xyz, color=color), 0.02, size, xyz)


def robot_urdf() -> str:
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="dexarm">',
        '<material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>',
        '<material name="dark"><color rgba="0.2 0.2 0.25 1"/></material>',
        '<material name="skin"><color rgba="0.85 0.75 0.65 1"/></material>',
        '<material name="tip"><color rgba="0.8 0.3 0.2 1"/></material>',
    ]
    parts.append(
        _link(
            "base_link",
            _shape('<cylinder radius="0.07" length="0.1"/>', "0 0 0.05", color="dark"),
            3.0,
            (0.14, 0.14, 0.1),
            "0 0 0.05",
        )
    )
    parent = "base_link"
    for i, (name, off, axis, lo, hi, effort, length, radius, mass) in enumerate(ARM, start=1):
        child = f"link{i}"
        parts.append(_joint(name, "revolute", parent, child, f"0 0 {off}", axis, limits=(lo, hi, effort, 3.0)))
        parts.append(
            _link(
                child,
                _shape(f'<cylinder radius="{radius}" length="{length}"/>', f"0 0 {length / 2}"),
                mass,
                (2 * radius, 2 * radius, length),
                f"0 0 {length / 2}",
            )
        )
        parent = child
    # Palm frame P in the flange frame F (pitch -90 deg): x_P = z_F (fingers), y_P = y_F, z_P = -x_F (normal).
    wrist = 0.03 + 0.055  # flange face to palm centre along x_P
    back = 0.035  # flange axis this far behind the palm surface, so the wrist never pokes past the palm
    parts.append(_joint("palm_joint", "fixed", "link6", "palm", f"{-back} 0 {wrist}", rpy="0 -1.5707963 0"))
    palm_body = _shape(f'<box size="{2 * PALM_HALF} 0.08 0.025"/>', "0 0 -0.0125", color="skin") + _shape(
        '<box size="0.045 0.05 0.04"/>', f"-0.0675 0 {-back + 0.005}", color="skin"
    )
    parts.append(_link("palm", palm_body, 0.35, (0.09, 0.09, 0.025), "-0.01 0 -0.0125"))
    for finger, y in FINGERS.items():
        prox, inter = f"{finger}_proximal", f"{finger}_intermediate"
        lim = (0.0, 1.6, 2.0, 4.0)
        parts.append(
            _joint(
                f"{finger}_proximal_joint",
                "revolute",
                "palm",
                prox,
                f"{PALM_HALF} {y} {-FINGER_R}",
                "0 -1 0",
                limits=lim,
            )
        )
        parts.append(_segment(prox, FINGER_LEN[0], "x", "skin"))
        parts.append(
            _joint(
                f"{finger}_intermediate_joint", "revolute", prox, inter, f"{FINGER_LEN[0]} 0 0", "0 -1 0", limits=lim
            )
        )
        parts.append(_segment(inter, FINGER_LEN[1], "x", "skin"))
        parts.append(_joint(f"{finger}_tip_joint", "fixed", inter, f"{finger}_tip", f"{FINGER_LEN[1]} 0 0"))
        parts.append(_link(f"{finger}_tip", _shape(f'<sphere radius="{FINGER_R}"/>', color="tip"), 0.005))
    tx, ty = THUMB_BASE
    parts.append(
        _joint(
            "thumb_proximal_yaw_joint",
            "revolute",
            "palm",
            "thumb_proximal_base",
            f"{tx} {ty} {-FINGER_R}",
            "-1 0 0",
            limits=(0.0, 1.6, 2.0, 4.0),
        )
    )
    parts.append(
        _link(
            "thumb_proximal_base",
            _shape(f'<box size="{2 * FINGER_R} 0.012 {2 * FINGER_R}"/>', "0 -0.006 0", color="skin"),
            0.02,
        )
    )
    names = ("thumb_proximal", "thumb_intermediate", "thumb_distal")
    joints = ("thumb_proximal_pitch_joint", "thumb_intermediate_joint", "thumb_distal_joint")
    parent, off = "thumb_proximal_base", 0.012
    for link, joint, length in zip(names, joints, THUMB_LEN, strict=True):
        parts.append(_joint(joint, "revolute", parent, link, f"0 {-off} 0", "0 0 1", limits=(0.0, 1.0, 2.0, 4.0)))
        parts.append(_segment(link, length, "y", "skin"))
        parent, off = link, length
    parts.append(_joint("thumb_tip_joint", "fixed", "thumb_distal", "thumb_tip", f"0 {-off} 0"))
    parts.append(_link("thumb_tip", _shape(f'<sphere radius="{FINGER_R}"/>', color="tip"), 0.005))
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def _midpoint(verts: list, cache: dict[tuple[int, int], int], a: int, b: int) -> int:
    """Index of the (new or cached) unit-sphere vertex between vertices a and b."""
    key = (min(a, b), max(a, b))
    if key not in cache:
        v = (np.array(verts[a]) + np.array(verts[b])) / 2
        verts.append(tuple(v / np.linalg.norm(v)))
        cache[key] = len(verts) - 1
    return cache[key]


def ball_mesh(subdivisions: int = 1) -> str:
    """Unit ball as a legacy-VTK tetrahedral mesh: an icosphere surface with every face joined to the centre."""
    t = (1 + 5**0.5) / 2
    verts = [
        (-1, t, 0),
        (1, t, 0),
        (-1, -t, 0),
        (1, -t, 0),
        (0, -1, t),
        (0, 1, t),
        (0, -1, -t),
        (0, 1, -t),
        (t, 0, -1),
        (t, 0, 1),
        (-t, 0, -1),
        (-t, 0, 1),
    ]
    verts = [tuple(np.array(v) / np.linalg.norm(v)) for v in verts]
    faces = [
        (0, 11, 5),
        (0, 5, 1),
        (0, 1, 7),
        (0, 7, 10),
        (0, 10, 11),
        (1, 5, 9),
        (5, 11, 4),
        (11, 10, 2),
        (10, 7, 6),
        (7, 1, 8),
        (3, 9, 4),
        (3, 4, 2),
        (3, 2, 6),
        (3, 6, 8),
        (3, 8, 9),
        (4, 9, 5),
        (2, 4, 11),
        (6, 2, 10),
        (8, 6, 7),
        (9, 8, 1),
    ]
    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}
        new = []
        for a, b, c in faces:
            ab, bc, ca = (_midpoint(verts, cache, i, j) for i, j in ((a, b), (b, c), (c, a)))
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    centre = len(verts)
    lines = [
        "# vtk DataFile Version 2.0",
        "dexlab soft ball",
        "ASCII",
        "DATASET UNSTRUCTURED_GRID",
        f"POINTS {centre + 1} double",
    ]
    lines += [f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts] + ["0.0 0.0 0.0"]
    lines.append(f"CELLS {len(faces)} {5 * len(faces)}")
    lines += [f"4 {centre} {a} {b} {c}" for a, b, c in faces]
    lines.append(f"CELL_TYPES {len(faces)}")
    lines += ["10"] * len(faces)
    return "\n".join(lines) + "\n"


def main() -> None:
    ROBOT_URDF.write_text(robot_urdf())
    BALL_MESH.write_text(ball_mesh())


if __name__ == "__main__":
    main()
