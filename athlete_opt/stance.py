"""The 7-point model: chassis placement + six feet + contact flags (+ the full configuration).

A :class:`Stance` is immutable; ``with_*`` methods return new stances with the joint angles
recomputed by closed-form IK, so ``stance.q`` always matches ``stance.feet`` and
``stance.chassis``. World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2, se3_from_pose2, yaw_of

__all__ = ["Stance", "StanceKinematics"]


@runtime_checkable
class StanceKinematics(Protocol):
    """What a :class:`Stance` needs of its robot (:class:`athlete_opt.robot.AthleteModel`).

    A stance is the robot model's value type: the model builds stances
    (``AthleteModel.nominal_stance``, ``stance_from_q``) and a stance recomputes its joint
    angles and centre of mass through these methods, so this module names the interface
    instead of importing the model (imports run one way: robot -> stance).
    """

    model: pin.Model

    def leg_index(self, leg: int | str) -> int:
        """Index 0-5 of a leg given as ``3`` or ``"leg3"``."""
        ...

    def q_indices(self, leg: int | str) -> np.ndarray:
        """Indices in ``q`` of the leg's six joints."""
        ...

    def wheel_q_index(self, leg: int | str) -> int:
        """Index in ``q`` of the leg's wheel joint."""
        ...

    def leg_ik(
        self,
        leg: int | str,
        chassis_pose: pin.SE3 | Pose2,
        foot_target: np.ndarray,
        normal: np.ndarray | None = None,
        heading: float | None = None,
    ) -> np.ndarray:
        """Joint angles ``(6,)`` [rad] putting the foot at ``foot_target`` (or Unreachable)."""
        ...

    def leg_ik_try(
        self, leg: int, chassis_pose: pin.SE3 | Pose2, target: np.ndarray
    ) -> tuple[np.ndarray, float, bool]:
        """``(q, miss, ok)`` of the same IK without raising."""
        ...

    def configuration(
        self, chassis: pin.SE3, leg_q: np.ndarray, wheels: np.ndarray | None = None
    ) -> np.ndarray:
        """Full configuration ``(nq,)`` from the chassis placement and ``(6, 6)`` leg angles."""
        ...

    def com(self, q: np.ndarray) -> np.ndarray:
        """Whole-robot centre of mass ``(3,)`` [m], world frame."""
        ...

    def com_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`com` without the input check (a configuration the library built)."""
        ...


_UP = np.array([0.0, 0.0, 1.0])


def _frozen(a: np.ndarray, shape: tuple[int, ...], name: str, dtype: type = float) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    if arr.shape != shape:
        raise InvalidInput(f"Stance.{name} must have shape {shape}, got {arr.shape}")
    if dtype is float and not np.all(np.isfinite(arr)):
        raise InvalidInput(f"Stance.{name} must be finite")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Stance:
    """Robot stance.

    Attributes:
        chassis: chassis (base) placement, world frame (``pinocchio.SE3``; a private copy).
        feet: ``(6, 3)`` foot contact points [m], world frame (a lifted foot is in the air).
        contacts: ``(6,)`` bool, True where the foot bears load.
        q: ``(nq,)`` full configuration in Pinocchio order (free flyer x y z qx qy qz qw, then
            the joints).
        com: ``(3,)`` whole-robot centre of mass [m], world frame.
        normals: ``(6, 3)`` unit terrain normals under the feet (world up if unknown).
        robot: the :class:`~athlete_opt.robot.AthleteModel` that computed it.
    """

    chassis: pin.SE3
    feet: np.ndarray
    contacts: np.ndarray
    q: np.ndarray
    com: np.ndarray
    normals: np.ndarray
    robot: StanceKinematics = field(repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.chassis, pin.SE3):
            raise InvalidInput("Stance.chassis must be a pinocchio.SE3")
        object.__setattr__(self, "chassis", pin.SE3(self.chassis))
        object.__setattr__(self, "feet", _frozen(self.feet, (6, 3), "feet"))
        object.__setattr__(self, "contacts", _frozen(self.contacts, (6,), "contacts", bool))
        nq = self.robot.model.nq
        object.__setattr__(self, "q", _frozen(self.q, (nq,), "q"))
        object.__setattr__(self, "com", _frozen(self.com, (3,), "com"))
        n = np.array(self.normals, dtype=float)
        if n.shape != (6, 3):
            raise InvalidInput(f"Stance.normals must have shape (6, 3), got {n.shape}")
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
        object.__setattr__(self, "normals", _frozen(n, (6, 3), "normals"))

    @classmethod
    def _derived(
        cls,
        base: Stance,
        feet: np.ndarray,
        contacts: np.ndarray,
        q: np.ndarray,
        com: np.ndarray,
        normals: np.ndarray,
        chassis: pin.SE3 | None = None,
    ) -> Stance:
        """A stance from arrays already checked (fresh, finite, right shapes): no re-validation.

        Used by the ``with_*`` edits, whose inputs are checked where they enter; the arrays are
        taken over (made read-only), so callers pass new ones.
        """
        out = object.__new__(cls)
        feet.flags.writeable = False
        contacts.flags.writeable = False
        q.flags.writeable = False
        com.flags.writeable = False
        normals.flags.writeable = False
        # frozen dataclass: fill the instance dict directly (what object.__setattr__ does)
        out.__dict__.update(
            chassis=pin.SE3(base.chassis if chassis is None else chassis),
            feet=feet,
            contacts=contacts,
            q=q,
            com=com,
            normals=normals,
            robot=base.robot,
        )
        return out

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_feet(
        cls,
        robot: StanceKinematics,
        chassis: pin.SE3,
        feet: np.ndarray,
        contacts: Sequence[bool] | None = None,
        normals: np.ndarray | None = None,
        flat_feet: bool = False,
        wheels: np.ndarray | None = None,
    ) -> Stance:
        """Solve every leg's IK for ``feet`` from ``chassis`` and build the stance.

        Raises:
            Unreachable: a foot is out of its leg's reach.
        """
        feet = np.asarray(feet, dtype=float)
        nrm = np.tile(_UP, (6, 1)) if normals is None else np.asarray(normals, dtype=float)
        leg_q = np.empty((6, 6))
        fast = feet.shape == (6, 3) and bool(np.isfinite(feet).all()) and not flat_feet
        for i in range(6):
            # the closed-form IK's scalar path (what leg_ik runs); leg_ik itself for a foot it
            # refuses (its message), for flat feet (its normal check) or unchecked input
            if fast:
                q_i, _miss, ok = robot.leg_ik_try(i, chassis, feet[i])
                if ok:
                    leg_q[i] = q_i
                    continue
            leg_q[i] = robot.leg_ik(i, chassis, feet[i], normal=nrm[i] if flat_feet else None)
        q = robot.configuration(chassis, leg_q, wheels)
        c = np.ones(6, bool) if contacts is None else np.asarray(contacts, bool)
        return cls(chassis, feet, c, q, robot.com(q), nrm, robot)

    # ------------------------------------------------------------------ views
    def cached(self, name: str, compute: Callable[[], Any]) -> Any:
        """``compute()``, a value that depends on this stance's fields alone, kept on it.

        The stance's arrays are read-only and its chassis a private copy, so a value computed
        from them once (the support margin, say) is the answer of every later computation on
        the same object: it is kept under ``name`` and handed back. Only for a pure function
        of the stance's own fields (its ``name`` saying which); the first call computes it.
        """
        memo = self.__dict__.get("_cached")
        if memo is None:
            memo = {}
            self.__dict__["_cached"] = memo
        elif name in memo:
            return memo[name]
        value = compute()
        memo[name] = value
        return value

    @property
    def pose2(self) -> Pose2:
        """Chassis pose projected on the ground plane."""
        t = self.chassis.translation
        return Pose2(float(t[0]), float(t[1]), yaw_of(self.chassis.rotation))

    @property
    def height(self) -> float:
        """Chassis (hip plane) height [m], world z."""
        return float(self.chassis.translation[2])

    @property
    def contact_legs(self) -> tuple[int, ...]:
        """Indices of the legs in contact."""
        return tuple(int(i) for i in np.flatnonzero(self.contacts))

    def leg_q(self, leg: int) -> np.ndarray:
        """The 6 joint angles [rad] of ``leg``."""
        return self.q[self.robot.q_indices(leg)].copy()

    # ------------------------------------------------------------------ edits
    def _wheels(self) -> np.ndarray:
        return np.array([self.q[self.robot.wheel_q_index(i)] for i in range(6)])

    def with_foot(
        self,
        leg: int,
        xyz: np.ndarray,
        contact: bool | None = None,
        normal: np.ndarray | None = None,
    ) -> Stance:
        """A stance with ``leg``'s foot moved to ``xyz`` (world) [m], chassis fixed.

        Args:
            contact: new contact flag (default: unchanged).
            normal: terrain normal under the new foot (default: unchanged).

        Raises:
            Unreachable: out of the leg's reach from the current chassis.
        """
        robot = self.robot
        i = leg if type(leg) is int and 0 <= leg < 6 else robot.leg_index(leg)
        p = np.array(xyz, dtype=float)
        if p.shape != (3,) or not all(map(math.isfinite, p.tolist())):
            raise InvalidInput(f"foot position must be a finite (3,) point [m], got {xyz!r}")
        if normal is not None:
            v = np.asarray(normal, dtype=float)
            nn = float(np.sqrt(v @ v)) if v.shape == (3,) else math.nan
            if not (math.isfinite(nn) and nn > 1e-9):
                raise InvalidInput(f"normal must be a finite non-zero (3,) vector, got {normal!r}")
        # the closed-form IK of this leg only (leg_ik's scalar path; leg_ik again for its error)
        leg_q, _miss, ok = robot.leg_ik_try(i, self.chassis, p)
        if not ok:
            leg_q = robot.leg_ik(i, self.chassis, p)  # raises Unreachable with its message
        q = self.q.copy()
        q[robot.q_indices(i)] = leg_q
        feet = self.feet.copy()
        feet[i] = p
        c = self.contacts.copy()
        if contact is not None:
            c[i] = bool(contact)
        n = self.normals.copy()
        if normal is not None:
            n[i] = v / nn
        return Stance._derived(self, feet, c, q, robot.com_unchecked(q), n)

    def lifted(self, leg: int, height: float = 0.3) -> Stance:
        """``leg`` lifted straight up by ``height`` [m] (finite, >= 0) and out of contact.

        Raises:
            InvalidInput: ``height`` negative or not finite.
            Unreachable: the lifted foot is out of reach.
        """
        if (
            isinstance(height, bool)
            or not isinstance(height, (int, float, np.integer, np.floating))
            or not math.isfinite(height)
            or height < 0.0
        ):
            raise InvalidInput(f"lift height must be a finite number >= 0 [m], got {height!r}")
        i = self.robot.leg_index(leg)
        return self.with_foot(i, self.feet[i] + np.array([0.0, 0.0, height]), contact=False)

    def with_contacts(self, contacts: Sequence[bool]) -> Stance:
        """The same configuration with new contact flags."""
        return Stance(self.chassis, self.feet, contacts, self.q, self.com, self.normals, self.robot)

    def with_chassis(self, chassis: pin.SE3 | Pose2, height: float | None = None) -> Stance:
        """A stance with the chassis moved to ``chassis`` and every foot left where it is.

        A :class:`Pose2` keeps the current height (or ``height`` [m]) and stays level.

        Raises:
            Unreachable: a foot is out of reach from the new chassis placement.
        """
        if isinstance(chassis, Pose2):
            if height is not None and not (
                isinstance(height, (int, float, np.integer, np.floating)) and math.isfinite(height)
            ):
                raise InvalidInput(f"height must be a finite number [m], got {height!r}")
            chassis = se3_from_pose2(chassis, self.height if height is None else float(height))
        if not isinstance(chassis, pin.SE3):
            raise InvalidInput(f"chassis must be a pinocchio.SE3 or a Pose2, got {chassis!r}")
        if not (np.all(np.isfinite(chassis.translation)) and np.all(np.isfinite(chassis.rotation))):
            raise InvalidInput("chassis placement must be finite")
        q = self.q.copy()
        for i in range(6):
            # one closed-form IK per leg (six scalar solves beat one batch of six); a foot out
            # of reach raises Unreachable with its message
            q[self.robot.q_indices(i)] = self.robot.leg_ik(i, chassis, self.feet[i])
        q[:7] = pin.SE3ToXYZQUAT(chassis)
        return Stance._derived(
            self,
            self.feet.copy(),
            self.contacts.copy(),
            q,
            self.robot.com_unchecked(q),
            self.normals.copy(),
            chassis=chassis,
        )

    def shifted(self, delta: np.ndarray) -> Stance:
        """Chassis translated by ``delta`` ``(3,)`` [m] (world), feet fixed."""
        d = np.asarray(delta, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise InvalidInput(f"shift must be a finite (3,) vector [m], got {delta!r}")
        return self.with_chassis(pin.SE3(self.chassis.rotation, self.chassis.translation + d))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Stance):
            return NotImplemented
        return (
            np.allclose(self.q, other.q)
            and np.array_equal(self.contacts, other.contacts)
            and np.allclose(self.feet, other.feet)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        p = self.pose2
        return (
            f"Stance(chassis=({p.x:.3f}, {p.y:.3f}, z={self.height:.3f}, yaw={p.yaw:.3f}), "
            f"contacts={self.contacts.astype(int).tolist()}, com={np.round(self.com, 3).tolist()})"
        )
