"""The robot: Pinocchio model + coal collision geometry, legs, kinematics and reach.

Frames: world (x forward, y left, z up) [m]; ``chassis`` is the floating base (origin at the
centre of the hexagon, in the plane of the hips); leg ``i``'s *mount frame* is the chassis frame
rotated by ``i * 60 deg`` about z and moved to the hip (x radially outward). ``leg{i}_foot`` is
the wheel's ground-contact point when the fork points down, fixed to the fork (not to the
spinning wheel).

Leg kinematics (see ``robot_model/README.md``): hip_yaw (z), hip_pitch (y), knee_pitch (y) place
the ankle; the wrist knee_roll (x, along the shin), ankle_pitch (y), ankle_roll (z) meets at the
ankle point and orients the fork and the wheel. Inverse kinematics is therefore closed-form
(decoupled, after Pieper).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput, UnknownName, Unreachable
from athlete_opt.geometry import Pose2, convex_hull, se3_from_pose2

if TYPE_CHECKING:
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = [
    "AthleteModel",
    "CHASSIS_FALLBACK_HALF_HEIGHT",
    "ChassisShape",
    "LEG_JOINTS",
    "LegGeometry",
    "N_LEGS",
]

N_LEGS = 6
#: Angle [rad] of each leg's nominal place on the hexagon, from the chassis heading.
_LEG_ANGLES = np.arange(N_LEGS) * (math.pi / 3.0)
_LEG_ANGLES.flags.writeable = False
LEG_JOINTS = ("hip_yaw", "hip_pitch", "knee_pitch", "knee_roll", "ankle_pitch", "ankle_roll")
_Z = np.array([0.0, 0.0, 1.0])


class LegGeometry:
    """Link lengths [m] of one leg, read from the Pinocchio model (identical for all legs).

    Attributes:
        hip_radius: chassis centre -> hip yaw axis.
        hip_offset: hip yaw axis -> hip pitch axis (radial).
        thigh: hip pitch -> knee.
        shin: knee -> ankle.
        fork: ankle -> wheel axle.
        wheel_radius: wheel axle -> ground contact.
    """

    def __init__(self, model: pin.Model, leg: int = 0) -> None:
        jp = model.jointPlacements
        jid = {n: model.getJointId(f"leg{leg}_{n}") for n in (*LEG_JOINTS, "wheel")}
        self.hip_radius = float(np.linalg.norm(jp[jid["hip_yaw"]].translation[:2]))
        self.hip_offset = float(jp[jid["hip_pitch"]].translation[0])
        self.thigh = float(jp[jid["knee_pitch"]].translation[0])
        self.shin = float(jp[jid["ankle_pitch"]].translation[0])
        self.fork = float(jp[jid["wheel"]].translation[0])
        foot = model.frames[model.getFrameId(f"leg{leg}_foot", pin.FrameType.BODY)]
        self.wheel_radius = float(foot.placement.translation[0]) - self.fork

    @property
    def ankle_to_ground(self) -> float:
        """Ankle -> contact point along the fork [m]."""
        return self.fork + self.wheel_radius

    def __repr__(self) -> str:
        return (
            f"LegGeometry(hip_radius={self.hip_radius:.3f}, hip_offset={self.hip_offset:.3f}, "
            f"thigh={self.thigh:.3f}, shin={self.shin:.3f}, fork={self.fork:.3f}, "
            f"wheel_radius={self.wheel_radius:.3f})"
        )


CHASSIS_FALLBACK_HALF_HEIGHT = 0.175
"""Half height [m] of the chassis body when the URDF gives it no collision cylinder (the
shipped chassis: a 0.35 m tall cylinder centred in the hip plane); see
:meth:`AthleteModel.chassis_shape`."""


@dataclass(frozen=True)
class ChassisShape:
    """The chassis body as a vertical cylinder in the chassis frame (belly clearance checks).

    The chassis frame is the floating base (origin at the hexagon's centre, in the plane of
    the hips, z up the chassis' axis).

    Attributes:
        radius: cylinder radius [m].
        half_height: half its height [m] (``halfLength`` of the coal cylinder).
        center_z: height [m] of the cylinder's centre above the chassis frame's origin.
        from_urdf: True when read from the URDF's chassis collision cylinder, False for the
            fallback (see :meth:`AthleteModel.chassis_shape`).
    """

    radius: float
    half_height: float
    center_z: float = 0.0
    from_urdf: bool = True

    @property
    def depth(self) -> float:
        """How far [m] the bottom face (the belly) lies below the chassis frame's origin."""
        return self.half_height - self.center_z


def _chassis_cylinder(model: pin.Model, geom: pin.GeometryModel) -> ChassisShape | None:
    """The first vertical collision cylinder fixed to the floating base (None if none)."""
    base = 1  # the free flyer: the joint of the chassis body (joint 0 is the universe)
    for g in geom.geometryObjects:
        if g.parentJoint != base or not isinstance(g.geometry, coal.Cylinder):
            continue
        axis = np.asarray(g.placement.rotation, dtype=float)[:, 2]
        if abs(abs(float(axis[2])) - 1.0) > 1e-9:  # not along the chassis' z: not the belly
            continue
        t = np.asarray(g.placement.translation, dtype=float)
        if float(np.hypot(t[0], t[1])) > 1e-9:  # off the chassis' axis
            continue
        return ChassisShape(float(g.geometry.radius), float(g.geometry.halfLength), float(t[2]))
    return None


def _default_urdf() -> Path:
    return Path(__file__).resolve().parent / "data" / "athlete.urdf"


def _ry(a: np.ndarray) -> np.ndarray:
    """Batch of rotations about y, (n, 3, 3) (C order, filled in place: no stacking)."""
    c, s = np.cos(a), np.sin(a)
    out = np.zeros((a.shape[0], 3, 3))
    out[:, 0, 0] = c
    out[:, 0, 2] = s
    out[:, 1, 1] = 1.0
    out[:, 2, 0] = -s
    out[:, 2, 2] = c
    return out


def _rz(a: np.ndarray) -> np.ndarray:
    """Batch of rotations about z, (n, 3, 3) (C order, filled in place: no stacking)."""
    c, s = np.cos(a), np.sin(a)
    out = np.zeros((a.shape[0], 3, 3))
    out[:, 0, 0] = c
    out[:, 0, 1] = -s
    out[:, 1, 0] = s
    out[:, 1, 1] = c
    out[:, 2, 2] = 1.0
    return out


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` of ``(n, 3)`` arrays, without ``np.cross``'s axis handling.

    Bitwise ``np.cross``: the same products and differences, each rounded once.
    """
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty((a.shape[0], 3))
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def _check_normal(normal: np.ndarray | None, n: int | None = None) -> np.ndarray | None:
    """A finite non-zero normal ``(3,)`` (or ``(n, 3)`` when ``n`` is given), unit length."""
    if normal is None:
        return None
    v = np.asarray(normal, dtype=float)
    ok_shape = v.shape == (3,) or (n is not None and v.shape == (n, 3))
    if not ok_shape:
        want = "(3,)" if n is None else f"(3,) or ({n}, 3)"
        raise InvalidInput(f"normal must have shape {want}, got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InvalidInput(f"normal must be finite, got {np.round(v, 3).tolist()}")
    norm = np.sqrt(np.sum(v * v, axis=-1))
    if np.any(norm < 1e-9):
        raise InvalidInput("normal must be non-zero (a unit terrain normal, world frame)")
    return v / (norm[..., None] if v.ndim == 2 else norm)


def _check_heading(
    heading: float | np.ndarray | None, n: int | None = None
) -> float | np.ndarray | None:
    if heading is None:
        return None
    if n is not None and isinstance(heading, np.ndarray) and heading.ndim == 1:
        if heading.shape != (n,) or heading.dtype.kind not in "fi":
            raise InvalidInput(f"headings must be ({n},) numbers [rad], got {heading.shape}")
        if not np.all(np.isfinite(heading)):
            raise InvalidInput("headings must be finite [rad]")
        return heading.astype(float)
    if isinstance(heading, bool) or not isinstance(heading, (int, float, np.integer, np.floating)):
        raise InvalidInput(f"heading must be a number [rad] or None, got {heading!r}")
    if not math.isfinite(heading):
        raise InvalidInput(f"heading must be finite [rad], got {heading}")
    return float(heading)


#: Entries of :meth:`AthleteModel._ik_memo` before it is cleared.
_IK_MEMO_MAX = 8192
#: Largest batch (targets) :meth:`AthleteModel._ik_core` memoises (reach polygons, a thousand
#: targets each and never repeated, are not).
_IK_MEMO_ROWS = 32


def _bytes_key(a: np.ndarray) -> tuple:
    """Exact key of an array: shape, dtype, strides and bytes.

    The strides belong to the key: a BLAS product of a Fortran-ordered matrix (pinocchio's
    rotations) rounds differently from one of the same values in C order.
    """
    return (a.shape, a.dtype.str, a.strides, a.tobytes())


def _scalar_key(v: float | np.ndarray | None) -> tuple | None:
    """Exact key of None, a float (its bits: -0.0 is not 0.0) or an array."""
    if v is None:
        return None
    if isinstance(v, np.ndarray):
        return ("a", *_bytes_key(v))
    return ("f", struct.pack("<d", v))


def _longest_runs(ok: np.ndarray) -> list[tuple[int, int, int]]:
    """``(row, first, last)`` of each row's longest run of True in ``ok`` ``(m, n)`` bool.

    The first of equally long runs; rows with no True are left out. A plain scan of the
    row's list (no per-row ``flatnonzero`` / ``split``: fifteen rows of eighty a reach
    polygon).
    """
    out = []
    for k, row in enumerate(ok.tolist()):
        best, best_len, start = None, 0, -1
        for j, v in enumerate(row):
            if v:
                if start < 0:
                    start = j
                if j - start + 1 > best_len:
                    best, best_len = (start, j), j - start + 1
            else:
                start = -1
        if best is not None:
            out.append((k, best[0], best[1]))
    return out


def _as_se3(pose: pin.SE3 | Pose2) -> pin.SE3:
    if isinstance(pose, pin.SE3):
        return pose
    if isinstance(pose, Pose2):
        return se3_from_pose2(pose, 0.0)
    raise InvalidInput(
        f"chassis pose must be a pinocchio.SE3 or a Pose2, got {type(pose).__name__}"
    )


class AthleteModel:
    """The ATHLETE-class robot: a floating-base Pinocchio model with 6 legs x (6 joints + wheel).

    ``model.nq == 49`` (free flyer 7 + 42 revolute), ``model.nv == 48``. Use :meth:`load`.

    Attributes:
        model: the ``pinocchio.Model``.
        data: a ``pinocchio.Data`` for it (scratch space of the kinematics methods).
        collision_model: ``pinocchio.GeometryModel`` of the collision shapes; link cylinders
            are swapped for coal capsules (the URDF parser drops capsules), wheels stay
            cylinders.
        collision_data: its ``pinocchio.GeometryData``.
        urdf_path: the URDF the model was built from.
        leg: :class:`LegGeometry` link lengths.
    """

    #: Foot distance [m] from the chassis centre in the nominal hexagon.
    NOMINAL_FOOT_RADIUS = 2.5
    #: Hip plane height [m] above the mean foot height in the nominal stance.
    NOMINAL_HIP_HEIGHT = 1.3

    def __init__(self, model: pin.Model, collision_model: pin.GeometryModel, urdf_path: Path):
        self.model = model
        self.data = model.createData()
        self.collision_model = collision_model
        self.collision_data = pin.GeometryData(collision_model)
        self.urdf_path = Path(urdf_path)
        self.leg = LegGeometry(model)
        self._joint_names = tuple(model.names[1:])
        self._leg_q = [self._leg_indices(i, "q") for i in range(N_LEGS)]
        self._leg_v = [self._leg_indices(i, "v") for i in range(N_LEGS)]
        self._foot_fid = [model.getFrameId(f"leg{i}_foot", pin.FrameType.BODY) for i in range(6)]
        self._mount = []
        for i in range(N_LEGS):
            placement = model.jointPlacements[model.getJointId(f"leg{i}_hip_yaw")]
            self._mount.append((placement.rotation.copy(), placement.translation.copy()))
        self._lo = model.lowerPositionLimit.copy()
        self._hi = model.upperPositionLimit.copy()
        self.mass = float(sum(inertia.mass for inertia in model.inertias))
        self._chassis_shape: tuple[pin.GeometryModel, ChassisShape] | None = None
        #: Exact-key memo of the closed-form IK (see :meth:`_ik_memo`).
        self._ik_memo_store: dict[tuple, tuple] = {}

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(cls, path: str | Path | None = None) -> AthleteModel:
        """Load the robot from a URDF (default: the one shipped in the package).

        Raises:
            InvalidInput: the file does not exist or is not a valid robot URDF (six legs with
                the joint names of ``robot_model/README.md``).
        """
        urdf = Path(path) if path is not None else _default_urdf()
        if not urdf.is_file():
            raise InvalidInput(f"URDF not found: {urdf}; pass an existing file or None")
        try:
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
            geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise InvalidInput(f"cannot parse URDF {urdf}: {exc}") from exc
        missing = [
            f"leg{i}_{j}"
            for i in range(N_LEGS)
            for j in (*LEG_JOINTS, "wheel")
            if not model.existJointName(f"leg{i}_{j}")
        ]
        if missing:
            raise InvalidInput(f"URDF {urdf} lacks joints {missing[:6]}...: not an ATHLETE model")
        for go in geom.geometryObjects:
            g = go.geometry
            if isinstance(g, coal.Cylinder) and "wheel" not in go.name and go.name != "chassis_0":
                go.geometry = coal.Capsule(g.radius, 2.0 * g.halfLength)
        return cls(model, geom, urdf)

    # ------------------------------------------------------------------ names and indices
    @property
    def leg_names(self) -> tuple[str, ...]:
        """``("leg0", ..., "leg5")``, counter-clockwise from the front (+x) leg."""
        return tuple(f"leg{i}" for i in range(N_LEGS))

    def leg_index(self, leg: int | str) -> int:
        """Normalise a leg given as ``3`` or ``"leg3"`` to its index.

        Raises:
            UnknownName: not a leg of this robot (the message lists the valid ones).
        """
        if isinstance(leg, (int, np.integer)) and not isinstance(leg, bool) and 0 <= leg < N_LEGS:
            return int(leg)
        if isinstance(leg, str) and leg in self.leg_names:
            return int(leg[3:])
        raise UnknownName("leg", leg, [*map(str, range(N_LEGS)), *self.leg_names])

    def joint_names(self, leg: int | str | None = None) -> tuple[str, ...]:
        """Names of the 6 joints of ``leg`` (hip to ankle), or all joint names if None."""
        if leg is None:
            return self._joint_names
        i = self.leg_index(leg)
        return tuple(f"leg{i}_{j}" for j in LEG_JOINTS)

    def joint_id(self, name: str) -> int:
        """Pinocchio joint id of ``name``.

        Raises:
            UnknownName: no such joint.
        """
        if not self.model.existJointName(name) or name == "universe":
            raise UnknownName("joint", name, self._joint_names)
        return int(self.model.getJointId(name))

    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of the body/frame ``name`` (e.g. ``"leg2_foot"``).

        Raises:
            UnknownName: no such frame.
        """
        names = [f.name for f in self.model.frames]
        if name not in names:
            raise UnknownName("frame", name, names)
        for ftype in (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.JOINT):
            if self.model.existFrame(name, ftype):
                return int(self.model.getFrameId(name, ftype))
        return int(self.model.getFrameId(name, pin.FrameType.FIXED_JOINT))

    def _leg_indices(self, leg: int, space: str) -> np.ndarray:
        idx = []
        for j in LEG_JOINTS:
            jm = self.model.joints[self.model.getJointId(f"leg{leg}_{j}")]
            idx.append(jm.idx_q if space == "q" else jm.idx_v)
        return np.array(idx)

    def q_indices(self, leg: int | str) -> np.ndarray:
        """Indices in ``q`` of the 6 joints of ``leg``."""
        return self._leg_q[self.leg_index(leg)].copy()

    def v_indices(self, leg: int | str) -> np.ndarray:
        """Indices in ``v`` (and in torque vectors) of the 6 joints of ``leg``."""
        return self._leg_v[self.leg_index(leg)].copy()

    def wheel_q_index(self, leg: int | str) -> int:
        """Index in ``q`` of ``leg``'s wheel joint."""
        return int(self.model.joints[self.joint_id(f"leg{self.leg_index(leg)}_wheel")].idx_q)

    def wheel_v_index(self, leg: int | str) -> int:
        """Index in ``v`` of ``leg``'s wheel joint."""
        return int(self.model.joints[self.joint_id(f"leg{self.leg_index(leg)}_wheel")].idx_v)

    def leg_limits(self, leg: int | str) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper position limits [rad] of the 6 joints of ``leg``."""
        iq = self._leg_q[self.leg_index(leg)]
        return self._lo[iq].copy(), self._hi[iq].copy()

    def chassis_shape(self) -> ChassisShape:
        """The chassis body's cylinder, in the chassis frame [m] (for belly clearance).

        Read from the URDF's collision geometry: the first cylinder fixed to the floating
        base with its axis along the chassis' z and its centre on that axis (the shipped
        robot: radius 1.15 m, half height 0.175 m, centred in the hip plane). Fallback, for
        a URDF without one (``from_urdf`` False): radius :attr:`LegGeometry.hip_radius` (the
        hips sit on the chassis' rim, so the body reaches at least that far: a smaller disc
        would miss ground under the body) and half height
        :data:`CHASSIS_FALLBACK_HALF_HEIGHT`, centred in the hip plane. Looked up once per
        ``collision_model``.
        """
        hit = self._chassis_shape
        if hit is not None and hit[0] is self.collision_model:
            return hit[1]
        shape = _chassis_cylinder(self.model, self.collision_model)
        if shape is None:
            shape = ChassisShape(
                self.leg.hip_radius, CHASSIS_FALLBACK_HALF_HEIGHT, 0.0, from_urdf=False
            )
        self._chassis_shape = (self.collision_model, shape)
        return shape

    @property
    def effort_limit(self) -> np.ndarray:
        """Joint torque limits ``(nv,)`` [N m] (zeros on the 6 base rows)."""
        e = np.asarray(self.model.effortLimit, dtype=float).copy()
        e[:6] = 0.0
        return e

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint velocity limits ``(nv,)`` [rad/s] (zeros on the 6 base rows)."""
        v = np.asarray(self.model.velocityLimit, dtype=float).copy()
        v[:6] = 0.0
        return v

    # ------------------------------------------------------------------ kinematics
    def configuration(
        self, chassis: pin.SE3, leg_q: np.ndarray, wheels: np.ndarray | None = None
    ) -> np.ndarray:
        """Full configuration ``(nq,)`` from the chassis placement and ``(6, 6)`` leg angles."""
        lq = np.asarray(leg_q, dtype=float)
        if lq.shape != (N_LEGS, len(LEG_JOINTS)):
            raise InvalidInput(f"leg_q must have shape (6, 6), got {lq.shape}")
        q = pin.neutral(self.model)
        q[:7] = pin.SE3ToXYZQUAT(_as_se3(chassis))
        for i in range(N_LEGS):
            q[self._leg_q[i]] = lq[i]
        if wheels is not None:
            for i in range(N_LEGS):
                q[self.wheel_q_index(i)] = float(wheels[i])
        return q

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,) or not np.all(np.isfinite(q)):
            raise InvalidInput(f"q must be a finite ({self.model.nq},) array, got shape {q.shape}")
        return q

    def forward(self, q: np.ndarray) -> pin.Data:
        """Run forward kinematics (joints and frames) for ``q`` into :attr:`data`."""
        pin.framesForwardKinematics(self.model, self.data, self._check_q(q))
        return self.data

    def foot_position(self, q: np.ndarray, leg: int | str) -> np.ndarray:
        """World position ``(3,)`` [m] of ``leg``'s foot frame at configuration ``q``."""
        i = self.leg_index(leg)
        self.forward(q)
        return self.data.oMf[self._foot_fid[i]].translation.copy()

    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions ``(6, 3)`` [m] of the six foot frames."""
        self.forward(q)
        return np.array([self.data.oMf[f].translation for f in self._foot_fid])

    def com(self, q: np.ndarray) -> np.ndarray:
        """Whole-robot centre of mass ``(3,)`` [m], world frame."""
        return pin.centerOfMass(self.model, self.data, self._check_q(q)).copy()

    def com_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`com` without the input check, for a configuration built inside the library.

        ``q`` must be a finite ``(nq,)`` float array (as :class:`~athlete_opt.stance.Stance`
        builds them); anything else is undefined behaviour of Pinocchio.
        """
        return pin.centerOfMass(self.model, self.data, q).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity ``g(q)`` ``(nv,)`` [N, N m]: what holds ``q`` without contacts."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._check_q(q)).copy()

    def foot_jacobian(self, q: np.ndarray, leg: int | str) -> np.ndarray:
        """Translational Jacobian ``(3, nv)`` of ``leg``'s foot point, world-aligned axes."""
        i = self.leg_index(leg)
        q = self._check_q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        jac = pin.getFrameJacobian(
            self.model, self.data, self._foot_fid[i], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return jac[:3].copy()

    def hip_position(self, leg: int | str, chassis_pose: pin.SE3 | Pose2) -> np.ndarray:
        """World position ``(3,)`` of ``leg``'s hip yaw axis (a Pose2 means the chassis at z=0)."""
        i = self.leg_index(leg)
        m = _as_se3(chassis_pose)
        return m.rotation @ self._mount[i][1] + m.translation

    def mount_frame(self, leg: int | str, chassis_pose: pin.SE3 | Pose2) -> pin.SE3:
        """World placement of ``leg``'s mount frame (x radially outward at the hip)."""
        i = self.leg_index(leg)
        m = _as_se3(chassis_pose)
        return m * pin.SE3(self._mount[i][0], self._mount[i][1])

    # ------------------------------------------------------------------ inverse kinematics
    def leg_ik_batch(
        self,
        leg: int | str,
        chassis_pose: pin.SE3 | Pose2,
        targets: np.ndarray,
        normal: np.ndarray | None = None,
        heading: float | None = None,
        extension_margin: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form IK of one leg for many foot targets at once.

        The fork is aligned with ``-normal`` (default world up: wheel upright), the wheel's
        rolling direction is the leg's radial direction (or world ``heading`` [rad]) projected
        orthogonal to the fork, whichever sign needs the smaller wrist angles; knee up.

        Args:
            leg: leg index or name.
            chassis_pose: chassis placement (world frame).
            targets: ``(n, 3)`` foot contact points, world frame [m].
            normal: ``(3,)`` or ``(n, 3)`` unit terrain normals (fork along -normal), or None.
            heading: wheel rolling direction, world yaw [rad], or ``(n,)`` such yaws (one per
                target: the answers are those of one call per heading), or None (radial).
            extension_margin: required slack [m] between the hip-pitch-to-ankle distance and
                full extension (``thigh + shin``).

        Returns:
            ``q`` ``(n, 6)`` joint angles [rad], ``miss`` ``(n,)`` [m] (distance by which the
            ankle is out of the leg's workspace, 0 if inside), ``ok`` ``(n,)`` (within reach and
            within every joint limit).
        """
        i = self.leg_index(leg)
        p_t = np.asarray(targets, dtype=float)
        if p_t.size % 3 or p_t.ndim > 2 or (p_t.ndim == 2 and p_t.shape[1] != 3):
            raise InvalidInput(f"targets must have shape (n, 3), got {p_t.shape}")
        p_t = p_t.reshape(-1, 3)
        if not np.all(np.isfinite(p_t)):
            raise InvalidInput("foot targets must be finite")
        n = p_t.shape[0]
        nrm = _check_normal(normal, n)
        heading = _check_heading(heading, n)
        if not (math.isfinite(extension_margin)):
            raise InvalidInput(f"extension_margin must be finite [m], got {extension_margin}")
        up = np.broadcast_to(_Z if nrm is None else nrm, (n, 3))
        m = self.mount_frame(i, chassis_pose)
        lo, hi = self.leg_limits(i)
        return self._ik_core(m.rotation, m.translation, p_t, up, heading, extension_margin, lo, hi)

    def legs_ik_batch(
        self, chassis_pose: pin.SE3 | Pose2, targets: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`leg_ik_batch` of all six legs at once, wheels upright, radial heading.

        Args:
            chassis_pose: chassis placement (world frame).
            targets: ``(6, n, 3)`` foot contact points [m], world frame, ``n`` per leg.

        Returns:
            ``q`` ``(6, n, 6)``, ``miss`` ``(6, n)`` [m], ``ok`` ``(6, n)`` (as
            :meth:`leg_ik_batch`, leg by leg).

        Raises:
            InvalidInput: ``targets`` not ``(6, n, 3)`` or not finite.
        """
        p_t = np.asarray(targets, dtype=float)
        if p_t.ndim != 3 or p_t.shape[0] != N_LEGS or p_t.shape[2] != 3:
            raise InvalidInput(f"targets must have shape (6, n, 3), got {p_t.shape}")
        if not np.all(np.isfinite(p_t)):
            raise InvalidInput("foot targets must be finite")
        n = p_t.shape[1]
        frames = [self.mount_frame(i, chassis_pose) for i in range(N_LEGS)]
        r_m = np.repeat(np.array([f.rotation for f in frames]), n, axis=0)
        t_m = np.repeat(np.array([f.translation for f in frames]), n, axis=0)
        lims = [self.leg_limits(i) for i in range(N_LEGS)]
        lo = np.repeat(np.array([v[0] for v in lims]), n, axis=0)
        hi = np.repeat(np.array([v[1] for v in lims]), n, axis=0)
        pts = p_t.reshape(-1, 3)
        up = np.broadcast_to(_Z, pts.shape)
        q, miss, ok = self._ik_core(r_m, t_m, pts, up, None, 0.0, lo, hi)
        return q.reshape(N_LEGS, n, 6), miss.reshape(N_LEGS, n), ok.reshape(N_LEGS, n)

    def _ik_memo(self, key: tuple, compute: Callable[[], tuple]) -> tuple:
        """``compute()``, remembered under ``key`` (the exact bytes of every input).

        The move planner asks for the same IK many times while backtracking (the same stance
        re-derived, the same recentring target); a pure function of its inputs' bits, so a
        repeat gets the stored answer. Bounded: cleared when full.
        """
        memo = self._ik_memo_store
        hit = memo.get(key)
        if hit is None:
            hit = compute()
            if len(memo) >= _IK_MEMO_MAX:
                memo.clear()
            memo[key] = hit
        return hit

    def _ik_core(
        self,
        r_m: np.ndarray,
        t_m: np.ndarray,
        p_t: np.ndarray,
        up: np.ndarray,
        heading: float | np.ndarray | None,
        extension_margin: float,
        lo: np.ndarray,
        hi: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed-form IK of :meth:`leg_ik_batch` from mount frames ``(3, 3)`` or ``(n, 3, 3)``.

        Memoised (:meth:`_ik_memo`) for up to :data:`_IK_MEMO_ROWS` targets; the arrays
        returned are fresh copies either way.
        """
        if p_t.shape[0] > _IK_MEMO_ROWS:
            return self._ik_core_plain(r_m, t_m, p_t, up, heading, extension_margin, lo, hi)
        key = (
            "core",
            *(_bytes_key(a) for a in (r_m, t_m, p_t, up, lo, hi)),
            _scalar_key(heading),
            _scalar_key(extension_margin),
        )
        q, miss, ok = self._ik_memo(
            key,
            lambda: self._ik_core_plain(r_m, t_m, p_t, up, heading, extension_margin, lo, hi),
        )
        return q.copy(), miss.copy(), ok.copy()

    def _ik_core_plain(
        self,
        r_m: np.ndarray,
        t_m: np.ndarray,
        p_t: np.ndarray,
        up: np.ndarray,
        heading: float | np.ndarray | None,
        extension_margin: float,
        lo: np.ndarray,
        hi: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_ik_core` computed."""
        n = p_t.shape[0]
        g = self.leg
        multi = r_m.ndim == 3
        rm_b = r_m if multi else r_m[None]
        ankle = p_t + g.ankle_to_ground * up
        if multi:
            p = np.einsum("nj,njk->nk", ankle - t_m, r_m)  # mount frame
        else:
            p = (ankle - t_m) @ r_m  # mount frame
        q0 = np.arctan2(p[:, 1], p[:, 0])
        x = np.hypot(p[:, 0], p[:, 1]) - g.hip_offset
        y = -p[:, 2]
        d = np.hypot(x, y)
        l1, l2 = g.thigh, g.shin
        c2 = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        miss = np.maximum.reduce([np.zeros(n), d - (l1 + l2 - extension_margin), abs(l1 - l2) - d])
        q2 = np.arccos(np.clip(c2, -1.0, 1.0))
        q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        r_before = rm_b @ _rz(q0) @ _ry(q1 + q2)  # frame just before knee_roll
        # desired fork frame: x = -up, z = rolling direction, y = z cross x
        xl = -up
        if heading is None:
            w = rm_b @ np.stack([np.cos(q0), np.sin(q0), np.zeros(n)], -1)[..., None]
            w = w[..., 0]
        elif isinstance(heading, np.ndarray):  # one heading per target (math.cos: bitwise
            # the rows of one call per heading)
            w = np.array([[math.cos(h), math.sin(h), 0.0] for h in heading.tolist()])
        else:
            w = np.broadcast_to(np.array([math.cos(heading), math.sin(heading), 0.0]), (n, 3))
        zl = w - np.sum(w * xl, axis=1, keepdims=True) * xl
        zn = np.linalg.norm(zl, axis=1, keepdims=True)
        # heading along the fork (degenerate): fall back to the chassis x axis
        bad = zn[:, 0] < 1e-6
        if np.any(bad):
            alt = r_m[:, :, 0] if multi else np.broadcast_to(r_m[:, 0], (n, 3))
            zl[bad] = alt[bad] - np.sum(alt[bad] * xl[bad], 1, keepdims=True) * xl[bad]
            zn = np.linalg.norm(zl, axis=1, keepdims=True)
        zl = zl / zn
        yl = _cross_rows(zl, xl)
        r_des = np.stack([xl, yl, zl], axis=-1)
        r_w = np.swapaxes(r_before, 1, 2) @ r_des
        best_q = None
        for flip in (False, True):
            rw = r_w * np.array([1.0, -1.0, -1.0]) if flip else r_w  # R Rx(pi)
            b = np.arcsin(np.clip(rw[:, 0, 2], -1.0, 1.0))
            a = np.arctan2(-rw[:, 1, 2], rw[:, 2, 2])
            c = np.arctan2(-rw[:, 0, 1], rw[:, 0, 0])
            qq = np.stack([q0, q1, q2, a, b, c], axis=1)
            inside = np.all((qq >= lo - 1e-9) & (qq <= hi + 1e-9), axis=1)
            cost = np.abs(a) + np.abs(c) + np.where(inside, 0.0, 1e3)
            if best_q is None:
                best_q, best_cost = qq, cost
            else:
                take = cost < best_cost
                best_q = np.where(take[:, None], qq, best_q)
                best_cost = np.where(take, cost, best_cost)
        q_out = best_q
        within = np.all((q_out >= lo - 1e-9) & (q_out <= hi + 1e-9), axis=1)
        ok = (miss <= 0.0) & within
        return q_out, miss, ok

    def leg_ik_try(
        self, leg: int, chassis_pose: pin.SE3 | Pose2, target: np.ndarray
    ) -> tuple[np.ndarray, float, bool]:
        """Closed-form IK of leg ``leg`` (an index 0-5) for one foot target, without raising.

        The scalar path of :meth:`leg_ik_batch` (wheel upright, radial rolling direction):
        ``(q (6,) [rad], miss [m], ok)`` with ``ok`` False when the target is out of reach or
        past a joint limit (then :meth:`leg_ik` raises :class:`Unreachable` with the reason).
        """
        return self._ik_one(leg, chassis_pose, target, None, None)

    def _ik_one(
        self,
        i: int,
        chassis_pose: pin.SE3 | Pose2,
        t: np.ndarray,
        normal: np.ndarray | None,
        heading: float | None,
    ) -> tuple[np.ndarray, float, bool]:
        """Scalar fast path of :meth:`leg_ik_batch` for one target (same math), memoised.

        The key is the exact bytes of the chassis placement (as the SE3 the math reads), the
        target, the normal and the heading (:meth:`_ik_memo`); ``q`` is a fresh copy.
        """
        c = _as_se3(chassis_pose)
        key = (
            "one",
            i,
            c.homogeneous.tobytes(),
            _bytes_key(t),
            None if normal is None else _bytes_key(np.asarray(normal)),
            _scalar_key(heading),
        )
        q, miss, ok = self._ik_memo(key, lambda: self._ik_one_plain(i, c, t, normal, heading))
        return q.copy(), miss, ok

    def _ik_one_plain(
        self,
        i: int,
        chassis_pose: pin.SE3 | Pose2,
        t: np.ndarray,
        normal: np.ndarray | None,
        heading: float | None,
    ) -> tuple[np.ndarray, float, bool]:
        """:meth:`_ik_one` computed."""
        g = self.leg
        if normal is None:
            ux, uy, uz = 0.0, 0.0, 1.0
        else:
            up = np.asarray(normal, dtype=float)
            up = up / math.sqrt(float(up @ up))
            ux, uy, uz = float(up[0]), float(up[1]), float(up[2])
        # mount frame (chassis * mount) on plain floats: R = Rc Rm, t = Rc tm + tc
        c = _as_se3(chassis_pose)
        rc = c.rotation
        r_m = (rc @ self._mount[i][0]).tolist()
        mt = (rc @ self._mount[i][1] + c.translation).tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r_m
        a2g = g.ankle_to_ground
        tx, ty, tz = t.tolist()
        vx = tx + a2g * ux - mt[0]
        vy = ty + a2g * uy - mt[1]
        vz = tz + a2g * uz - mt[2]
        p = (  # r_m^T v: the ankle in the mount frame
            r00 * vx + r10 * vy + r20 * vz,
            r01 * vx + r11 * vy + r21 * vz,
            r02 * vx + r12 * vy + r22 * vz,
        )
        q0 = math.atan2(p[1], p[0])
        x = math.hypot(p[0], p[1]) - g.hip_offset
        y = -p[2]
        d = math.hypot(x, y)
        l1, l2 = g.thigh, g.shin
        miss = max(0.0, d - (l1 + l2), abs(l1 - l2) - d)
        c2 = min(1.0, max(-1.0, (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)))
        q2 = math.acos(c2)
        q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        c0, s0 = math.cos(q0), math.sin(q0)
        c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
        # r_before = r_m K, K = [[c0 c12, -s0, c0 s12], [s0 c12, c0, s0 s12], [-s12, 0, c12]]
        k0 = (c0 * c12, s0 * c12, -s12)  # columns of K
        k1 = (-s0, c0, 0.0)
        k2 = (c0 * s12, s0 * s12, c12)
        rb = [[row[0] * k[0] + row[1] * k[1] + row[2] * k[2] for k in (k0, k1, k2)] for row in r_m]
        xx, xy_, xz = -ux, -uy, -uz
        if heading is None:
            wx = r00 * c0 + r01 * s0
            wy = r10 * c0 + r11 * s0
            wz = r20 * c0 + r21 * s0
        else:
            wx, wy, wz = math.cos(heading), math.sin(heading), 0.0
        dot = wx * xx + wy * xy_ + wz * xz
        zx, zy, zz = wx - dot * xx, wy - dot * xy_, wz - dot * xz
        zn = math.sqrt(zx * zx + zy * zy + zz * zz)
        if zn < 1e-6:
            ax_, ay_, az_ = r00, r10, r20
            dot = ax_ * xx + ay_ * xy_ + az_ * xz
            zx, zy, zz = ax_ - dot * xx, ay_ - dot * xy_, az_ - dot * xz
            zn = math.sqrt(zx * zx + zy * zy + zz * zz)
        zx, zy, zz = zx / zn, zy / zn, zz / zn
        # y = z cross x
        yx, yy, yz = zy * xz - zz * xy_, zz * xx - zx * xz, zx * xy_ - zy * xx
        # r_w = r_before^T [x y z]: the entries the wrist angles need (columns of r_before
        # dotted with the desired fork axes)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = rb
        rw00 = b00 * xx + b10 * xy_ + b20 * xz
        rw01 = b00 * yx + b10 * yy + b20 * yz
        rw02 = b00 * zx + b10 * zy + b20 * zz
        rw12 = b01 * zx + b11 * zy + b21 * zz
        rw22 = b02 * zx + b12 * zy + b22 * zz
        lo, hi = self._lo[self._leg_q[i]], self._hi[self._leg_q[i]]
        lo_l, hi_l = lo.tolist(), hi.tolist()
        best, best_cost, best_in = None, math.inf, False
        for flip in (1.0, -1.0):  # wheel heading w or -w: R_w Rx(pi) flips columns 1 and 2
            b = math.asin(min(1.0, max(-1.0, rw02 * flip)))
            a = math.atan2(-rw12 * flip, rw22 * flip)
            c = math.atan2(-rw01 * flip, rw00)
            qq = (q0, q1, q2, a, b, c)
            inside = True
            for j in range(6):
                if not (lo_l[j] - 1e-9 <= qq[j] <= hi_l[j] + 1e-9):
                    inside = False
                    break
            cost = abs(a) + abs(c) + (0.0 if inside else 1e3)
            if cost < best_cost:
                best, best_cost, best_in = qq, cost, inside
        if best is None:  # NaN everywhere: the checks above make this unreachable
            raise InvalidInput(f"leg {i}: IK of target {t.tolist()} gave no finite angles")
        return np.array(best), miss, (miss <= 0.0) and best_in

    def leg_ik(
        self,
        leg: int | str,
        chassis_pose: pin.SE3 | Pose2,
        foot_target: np.ndarray,
        normal: np.ndarray | None = None,
        heading: float | None = None,
    ) -> np.ndarray:
        """Joint angles ``(6,)`` [rad] that put ``leg``'s foot at ``foot_target`` (world, m).

        The wheel is upright (fork along world -z), or flat on the terrain when ``normal``
        (unit, world frame) is given; see :meth:`leg_ik_batch`.

        Raises:
            Unreachable: the target is out of reach (``miss`` [m] says by how much) or needs a
                joint beyond its limit (``miss == 0``; the message names the joint).
            InvalidInput: non-finite target.
        """
        i = self.leg_index(leg)
        t = np.asarray(foot_target, dtype=float)
        if t.shape != (3,):
            raise InvalidInput(f"foot_target must have shape (3,), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InvalidInput("foot target must be finite")
        q1d, miss1, ok1 = self._ik_one(
            i, chassis_pose, t, _check_normal(normal), _check_heading(heading)
        )
        q, miss, ok = q1d[None], np.array([miss1]), np.array([ok1])
        if ok[0]:
            return q[0]
        if miss[0] > 0.0:
            raise Unreachable(
                f"leg {i}: target {np.round(t, 3).tolist()} m is {miss[0]:.3f} m out of reach "
                f"(hip at {np.round(self.hip_position(i, chassis_pose), 3).tolist()}); move the "
                "target closer to the hip or shift the chassis",
                miss=float(miss[0]),
            )
        lo, hi = self.leg_limits(i)
        j = int(np.argmax(np.maximum(lo - q[0], q[0] - hi)))
        raise Unreachable(
            f"leg {i}: target {np.round(t, 3).tolist()} m needs {LEG_JOINTS[j]} = {q[0, j]:.3f} "
            f"rad, outside its limits [{lo[j]:.3f}, {hi[j]:.3f}] rad",
            miss=0.0,
        )

    # ------------------------------------------------------------------ reach
    def reach_polygon(
        self,
        leg: int | str,
        chassis_pose: pin.SE3 | Pose2,
        foot_height: float,
        margin: float = 0.05,
        n_angles: int = 15,
        n_radii: int = 80,
    ) -> np.ndarray:
        """Convex inner approximation ``(m, 2)`` (world xy, CCW) of ``leg``'s foot reach.

        Where the foot can be placed at height ``foot_height`` [m], wheel upright, with the
        chassis fixed.

        Built from rays out of the hip over the hip-yaw range: along each ray the reachable
        interval of the closed-form IK (joint limits included, ``margin`` [m] short of full
        extension); the polygon is the hull of the outer ends, pulled in by ``margin``, with the
        inner ends moved out so that no chord crosses the unreachable core near the hip.
        Empty ``(0, 2)`` if nothing is reachable at that height.
        """
        i = self.leg_index(leg)
        m = self.mount_frame(i, chassis_pose)
        lo, hi = self.leg_limits(i)
        span = np.linspace(lo[0] + 0.02, hi[0] - 0.02, n_angles)
        hip = m.translation
        reach = self.leg.hip_offset + self.leg.thigh + self.leg.shin + 0.1
        radii = np.linspace(0.0, reach, n_radii)
        dirs = []
        for a in span:
            d = m.rotation @ np.array([math.cos(a), math.sin(a), 0.0])
            d = d[:2] / max(np.linalg.norm(d[:2]), 1e-9)
            dirs.append(d)
        dirs = np.array(dirs)
        pts = hip[None, None, :2] + radii[None, :, None] * dirs[:, None, :]
        tg = np.concatenate(
            [pts.reshape(-1, 2), np.full((pts.shape[0] * n_radii, 1), foot_height)], 1
        )
        _, _, ok = self.leg_ik_batch(i, chassis_pose, tg, extension_margin=margin)
        ok = ok.reshape(n_angles, n_radii)
        step = radii[1] - radii[0]
        inner, outer = [], []
        for k, first, last in _longest_runs(ok):
            r_in, r_out = radii[first] + margin, radii[last] - margin
            if r_out - r_in < step:
                continue
            inner.append((k, r_in))
            outer.append((k, r_out))
        if len(outer) < 2:
            return np.zeros((0, 2))
        ks = [k for k, _ in outer]
        half = 0.5 * (span[ks[-1]] - span[ks[0]])
        r_core = max(r for _, r in inner) / max(math.cos(half), 0.2)
        verts = [hip[:2] + r * dirs[k] for k, r in outer]
        for k in (ks[0], ks[-1]):
            r_out = dict(outer)[k]
            if r_core < r_out:
                verts.append(hip[:2] + r_core * dirs[k])
        hull = convex_hull(np.array(verts))
        return hull if hull.shape[0] >= 3 else np.zeros((0, 2))

    # ------------------------------------------------------------------ stances
    def nominal_foot_xy(self, pose: Pose2, radius: float | None = None) -> np.ndarray:
        """Nominal hexagon foot positions ``(6, 2)`` [m] (world) for chassis pose ``pose``."""
        r = self.NOMINAL_FOOT_RADIUS if radius is None else float(radius)
        ang = pose.yaw + _LEG_ANGLES
        # the same sums as stacking (x + r cos, y + r sin), written into one array
        out = np.empty((N_LEGS, 2))
        np.multiply(r, np.cos(ang), out=out[:, 0])
        np.multiply(r, np.sin(ang), out=out[:, 1])
        out[:, 0] += pose.x
        out[:, 1] += pose.y
        return out

    def nominal_stance(
        self,
        pose: Pose2,
        terrain: Terrain,
        hip_height: float | None = None,
        radius: float | None = None,
        flat_feet: bool = False,
    ) -> Stance:
        """The nominal stance at ``pose``: six feet on the terrain in the nominal hexagon.

        Feet on a circle of ``radius`` (default :attr:`NOMINAL_FOOT_RADIUS`), the chassis level
        at ``hip_height`` (default :attr:`NOMINAL_HIP_HEIGHT`) above the mean foot height.

        Args:
            flat_feet: orient each wheel along the terrain normal instead of upright.

        Raises:
            OffMap: a foot lies outside the terrain map.
            InvalidInput: a foot lies on unknown terrain.
            Unreachable: the terrain is too uneven for the legs to reach all six points.
        """
        from athlete_opt.stance import Stance

        for name, v in (("hip_height", hip_height), ("radius", radius)):
            if v is not None and (
                isinstance(v, bool)
                or not isinstance(v, (int, float, np.integer, np.floating))
                or not math.isfinite(v)
                or v <= 0.0
            ):
                raise InvalidInput(f"{name} must be a finite number > 0 [m] or None, got {v!r}")
        if not isinstance(pose, Pose2):
            raise InvalidInput(f"pose must be a Pose2, got {type(pose).__name__}")
        xy = self.nominal_foot_xy(pose, radius)
        z = terrain.height_at(xy)
        if not np.all(np.isfinite(z)):
            bad = np.flatnonzero(~np.isfinite(z)).tolist()
            raise InvalidInput(f"feet {bad} of the nominal stance at {pose} are on unknown terrain")
        feet = np.column_stack([xy, z])
        normals = terrain.normal_at(xy)
        h = self.NOMINAL_HIP_HEIGHT if hip_height is None else float(hip_height)
        chassis = se3_from_pose2(pose, float(np.mean(z)) + h)
        return Stance.from_feet(self, chassis, feet, normals=normals, flat_feet=flat_feet)

    def stance_from_q(self, q: np.ndarray, contacts: Sequence[bool] | None = None) -> Stance:
        """The stance of configuration ``q`` (feet by forward kinematics)."""
        from athlete_opt.stance import Stance

        q = self._check_q(q)
        quat_norm = float(np.linalg.norm(q[3:7]))
        if abs(quat_norm - 1.0) > 1e-3:
            raise InvalidInput(
                f"the chassis quaternion q[3:7] (x, y, z, w) must be a unit quaternion, got norm "
                f"{quat_norm:.4g}; normalize it (pinocchio.integrate keeps it unit)"
            )
        chassis = pin.XYZQUATToSE3(q[:7])
        c = np.ones(N_LEGS, bool) if contacts is None else np.asarray(contacts, bool)
        return Stance(
            chassis=chassis,
            feet=self.foot_positions(q),
            contacts=c,
            q=q,
            com=self.com(q),
            normals=np.tile(_Z, (N_LEGS, 1)),
            robot=self,
        )

    def __repr__(self) -> str:
        return (
            f"AthleteModel(nq={self.model.nq}, nv={self.model.nv}, mass={self.mass:.1f} kg, "
            f"urdf={self.urdf_path.name})"
        )
