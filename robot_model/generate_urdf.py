#!/usr/bin/env python3
"""Generate the ATHLETE-class robot URDF from the named parameters below.

Run ``python robot_model/generate_urdf.py``: it writes ``robot_model/athlete.urdf`` and the copy
shipped inside the package, ``athlete_opt/data/athlete.urdf`` (a test checks they are equal).
Every number is documented, with its source, in ``robot_model/README.md``.

Kinematic convention (leg i, mount frame = chassis frame rotated by i*60 deg about z and moved
to the hip): x radially outward, z up. In the zero configuration the leg is straight and
horizontal along +x. Axes: hip_yaw z, hip_pitch y, knee_pitch y (positive = down), knee_roll x
(along the shin), ankle_pitch y, ankle_roll z, wheel y. The three wrist axes (knee_roll,
ankle_pitch, ankle_roll) meet at the ankle point, so inverse kinematics decouples.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent

# --- geometry [m] --------------------------------------------------------------------------
CHASSIS_HIP_RADIUS = 1.375  # hips on a hexagon 2.75 m across (DESIGN.md: ring ~2.75 m)
CHASSIS_THICKNESS = 0.35
CHASSIS_COLLISION_RADIUS = 1.15  # inside the hexagon's inscribed radius (1.19 m)
HIP_OFFSET = 0.20  # hip yaw axis -> hip pitch axis, radially
THIGH_LENGTH = 1.10  # hip pitch -> knee
SHIN_LENGTH = 1.10  # knee -> ankle (knee roll axis runs along the shin)
FORK_LENGTH = 0.30  # ankle -> wheel axle
WHEEL_RADIUS = 0.25
WHEEL_WIDTH = 0.20

# --- masses [kg] (total 850 kg: DESIGN.md) -------------------------------------------------
CHASSIS_MASS = 400.0
LINK_MASS = {
    "hip": 10.0,
    "thigh": 20.0,
    "knee": 3.0,
    "shin": 18.0,
    "ankle": 4.0,
    "fork": 8.0,
    "wheel": 12.0,
}  # 75 kg per leg

# link radii for inertia and collision [m]
LINK_RADIUS = {"hip": 0.12, "thigh": 0.09, "knee": 0.08, "shin": 0.08, "ankle": 0.07, "fork": 0.06}

# --- joint limits ---------------------------------------------------------------------------
# name: (lower [rad], upper [rad], velocity [rad/s], effort [N m])
JOINTS = {
    "hip_yaw": (-1.05, 1.05, 0.4, 900.0),
    "hip_pitch": (-1.40, 1.40, 0.4, 1700.0),
    "knee_pitch": (-0.30, 2.90, 0.4, 1500.0),
    "knee_roll": (-math.pi, math.pi, 0.8, 500.0),
    "ankle_pitch": (-2.20, 2.20, 0.8, 500.0),
    "ankle_roll": (-math.pi, math.pi, 0.8, 500.0),
}
WHEEL_JOINT = (-1.0e4, 1.0e4, 4.0, 300.0)  # wheels: +-1e4 rad (a revolute with nq = 1)
LEG_ANGLE_STEP = math.pi / 3.0  # legs at 60 deg, leg 0 at +x, counter-clockwise


def _f(x: float) -> str:
    return f"{x:.12g}"


def _cyl_inertia_x(m: float, r: float, length: float) -> tuple[float, float, float]:
    """Solid cylinder along x: (Ixx, Iyy, Izz) about its centre."""
    ixx = 0.5 * m * r * r
    iyy = m * (3.0 * r * r + length * length) / 12.0
    return ixx, iyy, iyy


def _inertial(
    m: float, com: tuple[float, float, float], inertia: tuple[float, float, float]
) -> str:
    ixx, iyy, izz = inertia
    return (
        f'    <inertial><origin xyz="{_f(com[0])} {_f(com[1])} {_f(com[2])}" rpy="0 0 0"/>'
        f'<mass value="{_f(m)}"/>'
        f'<inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>'
        "</inertial>\n"
    )


def _cyl_x_geom(tag: str, r: float, length: float, x0: float) -> str:
    """A cylinder along the link's x axis from x0 to x0 + length."""
    return (
        f'    <{tag}><origin xyz="{_f(x0 + length / 2)} 0 0" rpy="0 {_f(math.pi / 2)} 0"/>'
        f'<geometry><cylinder radius="{_f(r)}" length="{_f(length)}"/></geometry></{tag}>\n'
    )


def _link_along_x(name: str, m: float, r: float, length: float, coll: tuple[float, float] | None):
    ixx, iyy, izz = _cyl_inertia_x(m, r, max(length, 1e-3))
    s = f'  <link name="{name}">\n' + _inertial(m, (length / 2, 0.0, 0.0), (ixx, iyy, izz))
    if length > 0:
        s += _cyl_x_geom("visual", r, length, 0.0)
    if coll is not None:
        s += _cyl_x_geom("collision", r, coll[1], coll[0])
    return s + "  </link>\n"


def _joint(name, parent, child, xyz, rpy, axis, limits) -> str:
    lo, hi, vel, eff = limits
    return (
        f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{" ".join(_f(v) for v in xyz)}" rpy="{" ".join(_f(v) for v in rpy)}"/>'
        f'<axis xyz="{" ".join(_f(v) for v in axis)}"/>'
        f'<limit lower="{_f(lo)}" upper="{_f(hi)}" velocity="{_f(vel)}" effort="{_f(eff)}"/>'
        '<dynamics damping="0" friction="0"/></joint>\n'
    )


def build_urdf() -> str:
    """Return the URDF text."""
    out = ['<?xml version="1.0"?>\n<robot name="athlete">\n']
    r_c, t_c = CHASSIS_HIP_RADIUS, CHASSIS_THICKNESS
    i_xy = CHASSIS_MASS * (3 * r_c**2 + t_c**2) / 12.0
    i_z = 0.5 * CHASSIS_MASS * r_c**2
    out.append('  <link name="chassis">\n')
    out.append(
        f'    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{_f(CHASSIS_MASS)}"/>'
        f'<inertia ixx="{_f(i_xy)}" ixy="0" ixz="0" iyy="{_f(i_xy)}" iyz="0" izz="{_f(i_z)}"/>'
        "</inertial>\n"
    )
    for tag, rad in (("visual", r_c), ("collision", CHASSIS_COLLISION_RADIUS)):
        out.append(
            f'    <{tag}><origin xyz="0 0 0" rpy="0 0 0"/><geometry>'
            f'<cylinder radius="{_f(rad)}" length="{_f(t_c)}"/></geometry></{tag}>\n'
        )
    out.append("  </link>\n")

    lm, lr = LINK_MASS, LINK_RADIUS
    for i in range(6):
        a = i * LEG_ANGLE_STEP
        p = f"leg{i}_"
        hip_xyz = (r_c * math.cos(a), r_c * math.sin(a), 0.0)
        # links (all along their own x axis in the zero configuration)
        out.append(_link_along_x(p + "hip", lm["hip"], lr["hip"], HIP_OFFSET, (0.0, HIP_OFFSET)))
        out.append(
            _link_along_x(
                p + "thigh", lm["thigh"], lr["thigh"], THIGH_LENGTH, (0.1, THIGH_LENGTH - 0.2)
            )
        )
        out.append(_link_along_x(p + "knee", lm["knee"], lr["knee"], 0.0, None))
        out.append(
            _link_along_x(p + "shin", lm["shin"], lr["shin"], SHIN_LENGTH, (0.1, SHIN_LENGTH - 0.2))
        )
        out.append(_link_along_x(p + "ankle", lm["ankle"], lr["ankle"], 0.0, None))
        fork_coll = FORK_LENGTH - WHEEL_RADIUS * 0.6
        out.append(_link_along_x(p + "fork", lm["fork"], lr["fork"], FORK_LENGTH, (0.0, fork_coll)))
        # wheel: a disc whose axle is the fork frame's y axis
        mw, rw, ww = lm["wheel"], WHEEL_RADIUS, WHEEL_WIDTH
        iax = 0.5 * mw * rw * rw
        irad = mw * (3 * rw * rw + ww * ww) / 12.0
        out.append(f'  <link name="{p}wheel_link">\n')
        out.append(_inertial(mw, (0.0, 0.0, 0.0), (irad, iax, irad)))
        for tag in ("visual", "collision"):
            out.append(
                f'    <{tag}><origin xyz="0 0 0" rpy="{_f(math.pi / 2)} 0 0"/><geometry>'
                f'<cylinder radius="{_f(rw)}" length="{_f(ww)}"/></geometry></{tag}>\n'
            )
        out.append("  </link>\n")
        out.append(f'  <link name="{p}foot"/>\n')
        # joints
        j = JOINTS
        out.append(
            _joint(p + "hip_yaw", "chassis", p + "hip", hip_xyz, (0, 0, a), (0, 0, 1), j["hip_yaw"])
        )
        out.append(
            _joint(
                p + "hip_pitch",
                p + "hip",
                p + "thigh",
                (HIP_OFFSET, 0, 0),
                (0, 0, 0),
                (0, 1, 0),
                j["hip_pitch"],
            )
        )
        out.append(
            _joint(
                p + "knee_pitch",
                p + "thigh",
                p + "knee",
                (THIGH_LENGTH, 0, 0),
                (0, 0, 0),
                (0, 1, 0),
                j["knee_pitch"],
            )
        )
        out.append(
            _joint(
                p + "knee_roll",
                p + "knee",
                p + "shin",
                (0, 0, 0),
                (0, 0, 0),
                (1, 0, 0),
                j["knee_roll"],
            )
        )
        out.append(
            _joint(
                p + "ankle_pitch",
                p + "shin",
                p + "ankle",
                (SHIN_LENGTH, 0, 0),
                (0, 0, 0),
                (0, 1, 0),
                j["ankle_pitch"],
            )
        )
        out.append(
            _joint(
                p + "ankle_roll",
                p + "ankle",
                p + "fork",
                (0, 0, 0),
                (0, 0, 0),
                (0, 0, 1),
                j["ankle_roll"],
            )
        )
        out.append(
            _joint(
                p + "wheel",
                p + "fork",
                p + "wheel_link",
                (FORK_LENGTH, 0, 0),
                (0, 0, 0),
                (0, 1, 0),
                WHEEL_JOINT,
            )
        )
        # foot frame: the wheel's ground contact point when the fork points down, z up
        out.append(
            f'  <joint name="{p}foot_joint" type="fixed"><parent link="{p}fork"/>'
            f'<child link="{p}foot"/><origin xyz="{_f(FORK_LENGTH + WHEEL_RADIUS)} 0 0" '
            f'rpy="0 {_f(-math.pi / 2)} 0"/></joint>\n'
        )
    out.append("</robot>\n")
    return "".join(out)


def main() -> None:
    text = build_urdf()
    for path in (HERE / "athlete.urdf", HERE.parent / "athlete_opt" / "data" / "athlete.urdf"):
        path.write_text(text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
