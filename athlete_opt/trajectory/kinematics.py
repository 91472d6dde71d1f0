"""CasADi kinematics and dynamics of one leg with the chassis fixed, built from the Pinocchio model.

``pinocchio.casadi`` is not shipped in the pip wheel (STACK_NOTES section 2), so the
expressions are generated here from the ``pin.Model`` itself: joint placements, joint axes,
parents, link inertias and frames. They are written once for any CasADi type, so the same code
evaluates numerically (``DM`` / numpy) and builds ``SX`` / ``MX`` graphs for the optimizer.

Conventions follow Pinocchio: a joint's placement ``jointPlacements[i] = (R_i, p_i)`` maps the
joint frame at zero angle into its parent joint's frame; a spatial motion is
``(linear, angular)`` expressed in the body frame; a spatial force is ``(force, moment)``. The
chassis (free-flyer base) is fixed at a world placement ``base`` (``v_base = a_base = 0``), so
the leg is a fixed-base serial chain whose root is the chassis.

The recursive Newton-Euler algorithm (Featherstone, "Rigid Body Dynamics Algorithms", 2008,
Table 5.1), for bodies ``i`` with parent ``l(i)``, joint axis ``s_i`` (unit, body frame) and
``X_i = {}^{l(i)}M_i`` (placement times joint rotation)::

    v_i = X_i^{-1} v_l(i) + s_i qd_i
    a_i = X_i^{-1} a_l(i) + s_i qdd_i + v_i x (s_i qd_i),        a_base = (-R_base^T g, 0)
    f_i = I_i a_i + v_i x* I_i v_i
    tau_i = s_i . n_i,      f_l(i) += X_i f_i   (backward pass)

with the body inertia ``I_i (v, w) = (m (v - c x w), I_c w + c x m (v - c x w))`` for mass
``m``, centre of mass ``c`` and rotational inertia ``I_c`` about it. Gravity ``g`` is the
model's (``(0, 0, -9.81)`` m/s^2). The joint torques equal those of the full-model
``pin.rnea(q, v, a)`` on the leg's rows when the base and the other legs are at rest, since a
joint's torque depends only on the motion of its own subtree.

Joints of the leg's subtree that are not among its six (the wheel) are held at a fixed angle
(``wheel_angle``) with zero velocity and acceleration.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput, UnknownName

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = ["LegKinematics", "base_matrix", "leg_kinematics", "scratch_data"]

_SCRATCH = threading.local()


def scratch_data(robot: Any, site: str) -> pin.Data:
    """A ``pin.Data`` of ``robot.model`` kept for one call site (``site``), per thread.

    ``model.createData()`` costs about 1 ms; the planners call it several times a step. Every
    Pinocchio algorithm recomputes what it reads from ``q``, so a site may reuse its own data
    from one call to the next; distinct sites never share one (a caller's results survive the
    functions it calls).
    """
    cache = getattr(_SCRATCH, "data", None)
    if cache is None:
        cache = _SCRATCH.data = {}
    key = (id(robot.model), site)
    hit = cache.get(key)
    if hit is None or hit[0] is not robot.model:
        if len(cache) > 64:
            cache.clear()
        hit = cache[key] = (robot.model, robot.model.createData())
    return hit[1]


_AXES = {"RX": (1.0, 0.0, 0.0), "RY": (0.0, 1.0, 0.0), "RZ": (0.0, 0.0, 1.0)}


def base_matrix(base: pin.SE3 | np.ndarray) -> np.ndarray:
    """Homogeneous ``(4, 4)`` matrix of a chassis placement (a ``pin.SE3`` or a 4x4 array).

    Raises:
        InvalidInput: not an SE3 nor a finite ``(4, 4)`` array.
    """
    if isinstance(base, pin.SE3):
        return np.asarray(base.homogeneous, dtype=float)
    m = np.asarray(base, dtype=float)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise InvalidInput(f"base must be a pinocchio.SE3 or a finite (4, 4) matrix, got {m.shape}")
    return m


def _rot(axis: tuple[float, float, float], q: Any) -> Any:
    """Rotation matrix about a unit coordinate axis by angle ``q`` (any CasADi type)."""
    c, s = ca.cos(q), ca.sin(q)
    if axis == (1.0, 0.0, 0.0):
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == (0.0, 1.0, 0.0):
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    if axis == (0.0, 0.0, 1.0):
        return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    # general unit axis: Rodrigues
    e = np.asarray(axis, dtype=float)
    k = np.array([[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]])
    return ca.DM.eye(3) + s * ca.DM(k) + (1 - c) * ca.DM(k @ k)


def _joint_axis(model: pin.Model, jid: int) -> tuple[float, float, float]:
    name = model.joints[jid].shortname()
    for key, axis in _AXES.items():
        if name.endswith(key):
            return axis
    if "RevoluteUnaligned" in name:
        ax = np.asarray(model.joints[jid].extract().axis, dtype=float)
        return (float(ax[0]), float(ax[1]), float(ax[2]))
    raise InvalidInput(
        f"joint {model.names[jid]!r} is a {name}; the CasADi leg model supports revolute "
        "joints only (RX, RY, RZ or unaligned)"
    )


class LegKinematics:
    """CasADi forward kinematics, frame positions, gravity and RNEA of one leg (chassis fixed).

    Every method accepts numeric (numpy / ``DM``) or symbolic (``SX`` / ``MX``) arguments and
    returns an expression of the same kind; ``*_function`` methods wrap them in
    ``casadi.Function`` objects.

    Args:
        robot: the robot.
        leg: leg index or name.
        wheel_angle: angle [rad] at which the wheel joint (and any other non-leg joint of the
            subtree) is held.

    Attributes:
        leg: leg index.
        joint_ids: Pinocchio ids of the leg's six joints, hip to ankle.
        q_indices / v_indices: their indices in the full ``q`` / ``v``.
        gravity_vector: the model's gravity ``(3,)`` [m/s^2].

    Raises:
        UnknownName: not a leg of the robot.
        InvalidInput: the leg has a joint type other than revolute.
    """

    def __init__(self, robot: AthleteModel, leg: int | str, wheel_angle: float = 0.0) -> None:
        self.robot = robot
        self.leg = robot.leg_index(leg)
        model = robot.model
        self.joint_ids = tuple(robot.joint_id(n) for n in robot.joint_names(self.leg))
        self.q_indices = robot.q_indices(self.leg)
        self.v_indices = robot.v_indices(self.leg)
        self.gravity_vector = np.asarray(model.gravity.linear, dtype=float).copy()
        root = self.joint_ids[0]
        self._chain = [int(j) for j in model.subtrees[root]]  # topological order
        self._slot = {j: k for k, j in enumerate(self.joint_ids)}
        self._fixed = {j: float(wheel_angle) for j in self._chain if j not in self._slot}
        self._parent = {j: int(model.parents[j]) for j in self._chain}
        self._base_joint = self._parent[root]
        self._axis = {j: _joint_axis(model, j) for j in self._chain}
        self._placement = {
            j: (
                np.asarray(model.jointPlacements[j].rotation, float).copy(),
                np.asarray(model.jointPlacements[j].translation, float).copy(),
            )
            for j in self._chain
        }
        self._inertia = {}
        for j in self._chain:
            ine = model.inertias[j]
            self._inertia[j] = (
                float(ine.mass),
                np.asarray(ine.lever, float).copy(),
                np.asarray(ine.inertia, float).copy(),
            )
        self._frames = {}
        for f in model.frames:
            if f.parentJoint in self._chain or f.parentJoint == self._base_joint:
                self._frames.setdefault(
                    f.name,
                    (
                        int(f.parentJoint),
                        np.asarray(f.placement.rotation, float).copy(),
                        np.asarray(f.placement.translation, float).copy(),
                    ),
                )
        self._functions: dict[tuple, ca.Function] = {}

    # ------------------------------------------------------------------ helpers
    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of the frames attached to the leg's links (and the chassis)."""
        return tuple(self._frames)

    def _angle(self, q: Any, j: int) -> Any:
        if j in self._slot:
            return q[self._slot[j]]
        return self._fixed[j]

    @staticmethod
    def _split_base(base: Any) -> tuple[Any, Any]:
        if isinstance(base, pin.SE3):
            return ca.DM(base.rotation), ca.DM(base.translation)
        if isinstance(base, np.ndarray):
            b = base_matrix(base)
            return ca.DM(b[:3, :3]), ca.DM(b[:3, 3])
        return base[:3, :3], base[:3, 3]

    def _local(self, q: Any, j: int) -> tuple[Any, Any]:
        """Placement of joint ``j`` in its parent: ``(R_j Rot(axis, q_j), p_j)``."""
        r0, p0 = self._placement[j]
        return ca.mtimes(ca.DM(r0), _rot(self._axis[j], self._angle(q, j))), ca.DM(p0)

    # ------------------------------------------------------------------ kinematics
    def joint_placements(self, q: Any, base: Any) -> dict[int, tuple[Any, Any]]:
        """World placements ``{joint id: (R, p)}`` of the leg's joints (and the base joint).

        Args:
            q: ``(6,)`` leg joint angles [rad].
            base: chassis placement (``pin.SE3``, ``(4, 4)`` array or a symbolic 4x4).
        """
        rb, pb = self._split_base(base)
        out: dict[int, tuple[Any, Any]] = {self._base_joint: (rb, pb)}
        for j in self._chain:
            rp, pp = out[self._parent[j]]
            rl, pl = self._local(q, j)
            out[j] = (ca.mtimes(rp, rl), pp + ca.mtimes(rp, pl))
        return out

    def frame_placement(self, q: Any, base: Any, frame: str) -> tuple[Any, Any]:
        """World rotation ``(3, 3)`` and position ``(3,)`` [m] of a frame of the leg.

        Raises:
            UnknownName: the frame is not attached to this leg or the chassis.
        """
        if frame not in self._frames:
            raise UnknownName("frame", frame, self.frame_names)
        parent, rf, pf = self._frames[frame]
        rp, pp = self.joint_placements(q, base)[parent]
        return ca.mtimes(rp, ca.DM(rf)), pp + ca.mtimes(rp, ca.DM(pf))

    def frame_position(self, q: Any, base: Any, frame: str) -> Any:
        """World position ``(3,)`` [m] of ``frame``."""
        return self.frame_placement(q, base, frame)[1]

    def points(self, q: Any, base: Any, points: Sequence[tuple[str, np.ndarray]]) -> Any:
        """World positions ``(3, k)`` [m] of points fixed to frames: ``[(frame, offset), ...]``.

        ``offset`` ``(3,)`` [m] is expressed in the frame.
        """
        cache = self.joint_placements(q, base)
        cols = []
        for frame, off in points:
            if frame not in self._frames:
                raise UnknownName("frame", frame, self.frame_names)
            parent, rf, pf = self._frames[frame]
            rp, pp = cache[parent]
            local = rf @ np.asarray(off, float) + pf
            cols.append(pp + ca.mtimes(rp, ca.DM(local)))
        return ca.horzcat(*cols)

    def joint_points(self, q: Any, base: Any, points: Sequence[tuple[int, np.ndarray]]) -> Any:
        """World positions ``(3, k)`` [m] of points fixed to joints: ``[(joint id, offset), ...]``.

        ``offset`` ``(3,)`` [m] is expressed in the joint's frame (as geometry placements are).

        Raises:
            InvalidInput: a joint is not one of this leg's (or the base joint).
        """
        cache = self.joint_placements(q, base)
        cols = []
        for jid, off in points:
            if jid not in cache:
                raise InvalidInput(f"joint {jid} is not on leg {self.leg} (joints {self._chain})")
            rp, pp = cache[jid]
            cols.append(pp + ca.mtimes(rp, ca.DM(np.asarray(off, float))))
        return ca.horzcat(*cols)

    def frame_jacobian(self, q: Any, base: Any, frame: str) -> Any:
        """Translational Jacobian ``(3, 6)`` of ``frame``'s origin w.r.t. the leg's joints.

        World-aligned axes (Pinocchio's ``LOCAL_WORLD_ALIGNED`` linear rows). ``q`` must be a
        CasADi symbol (or use :meth:`jacobian_function`).
        """
        return ca.jacobian(self.frame_position(q, base, frame), q)

    # ------------------------------------------------------------------ dynamics
    def potential_energy(self, q: Any, base: Any) -> Any:
        """Gravitational potential energy of the leg's links [J]: ``-sum_i m_i g . c_i``."""
        pl = self.joint_placements(q, base)
        g = ca.DM(self.gravity_vector)
        e = 0
        for j in self._chain:
            m, c, _ = self._inertia[j]
            r, p = pl[j]
            e = e - m * ca.dot(g, p + ca.mtimes(r, ca.DM(c)))
        return e

    def rnea(self, q: Any, v: Any, a: Any, base: Any) -> Any:
        """Joint torques ``(6,)`` [N m] of the leg: ``tau = M(q) a + C(q, v) v + g(q)``.

        Args:
            q: ``(6,)`` joint angles [rad].
            v: ``(6,)`` joint velocities [rad/s].
            a: ``(6,)`` joint accelerations [rad/s^2].
            base: chassis placement (fixed: zero velocity and acceleration).
        """
        rb, _ = self._split_base(base)
        zero = ca.DM.zeros(3)
        vel: dict[int, tuple[Any, Any]] = {self._base_joint: (zero, zero)}
        acc: dict[int, tuple[Any, Any]] = {
            self._base_joint: (-ca.mtimes(rb.T, ca.DM(self.gravity_vector)), zero)
        }
        local: dict[int, tuple[Any, Any]] = {}
        force: dict[int, list[Any]] = {}
        for j in self._chain:
            r, p = self._local(q, j)
            local[j] = (r, p)
            s = ca.DM(self._axis[j])
            k = self._slot.get(j)
            qd = v[k] if k is not None else 0
            qdd = a[k] if k is not None else 0
            vl, vw = vel[self._parent[j]]
            al, aw = acc[self._parent[j]]
            # X^{-1} m = (R^T (lin - p x ang), R^T ang)
            w = ca.mtimes(r.T, vw) + s * qd
            lin = ca.mtimes(r.T, vl - ca.cross(p, vw))
            aw_j = ca.mtimes(r.T, aw) + s * qdd + ca.cross(w, s * qd)
            al_j = ca.mtimes(r.T, al - ca.cross(p, aw)) + ca.cross(lin, s * qd)
            vel[j] = (lin, w)
            acc[j] = (al_j, aw_j)
            m, c, ic = self._inertia[j]
            cd, icd = ca.DM(c), ca.DM(ic)

            def inertia_times(mv: Any, mw: Any, m=m, cd=cd, icd=icd) -> tuple[Any, Any]:
                h = m * (mv - ca.cross(cd, mw))
                return h, ca.mtimes(icd, mw) + ca.cross(cd, h)

            hf, hn = inertia_times(al_j, aw_j)
            pf, pn = inertia_times(lin, w)
            # v x* f = (w x f, w x n + v x f)
            force[j] = [hf + ca.cross(w, pf), hn + ca.cross(w, pn) + ca.cross(lin, pf)]
        tau: list[Any] = [0] * 6
        for j in reversed(self._chain):
            f, n = force[j]
            k = self._slot.get(j)
            if k is not None:
                tau[k] = ca.dot(ca.DM(self._axis[j]), n)
            parent = self._parent[j]
            if parent in force:
                r, p = local[j]
                rf = ca.mtimes(r, f)
                force[parent][0] = force[parent][0] + rf
                force[parent][1] = force[parent][1] + ca.mtimes(r, n) + ca.cross(p, rf)
        return ca.vertcat(*tau)

    def gravity(self, q: Any, base: Any) -> Any:
        """Gravity torques ``(6,)`` [N m] that hold the leg still: ``rnea(q, 0, 0)``."""
        z = ca.DM.zeros(6)
        return self.rnea(q, z, z, base)

    # ------------------------------------------------------------------ Functions
    def _function(self, key: tuple, build: Any) -> ca.Function:
        if key not in self._functions:
            self._functions[key] = build()
        return self._functions[key]

    def _symbols(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        return ca.SX.sym("q", 6), ca.SX.sym("v", 6), ca.SX.sym("a", 6), ca.SX.sym("base", 4, 4)

    def frame_position_function(self, frame: str) -> ca.Function:
        """``Function(q (6,), base (4, 4)) -> p (3,)`` [m] of ``frame``."""
        if frame not in self._frames:
            raise UnknownName("frame", frame, self.frame_names)

        def build() -> ca.Function:
            q, _, _, b = self._symbols()
            return ca.Function(
                f"leg{self.leg}_{frame}_position", [q, b], [self.frame_position(q, b, frame)]
            )

        return self._function(("pos", frame), build)

    def frame_rotation_function(self, frame: str) -> ca.Function:
        """``Function(q (6,), base (4, 4)) -> R (3, 3)`` of ``frame``."""
        if frame not in self._frames:
            raise UnknownName("frame", frame, self.frame_names)

        def build() -> ca.Function:
            q, _, _, b = self._symbols()
            return ca.Function(
                f"leg{self.leg}_{frame}_rotation", [q, b], [self.frame_placement(q, b, frame)[0]]
            )

        return self._function(("rot", frame), build)

    def jacobian_function(self, frame: str) -> ca.Function:
        """``Function(q (6,), base (4, 4)) -> J (3, 6)``: translational Jacobian of ``frame``."""
        if frame not in self._frames:
            raise UnknownName("frame", frame, self.frame_names)

        def build() -> ca.Function:
            q, _, _, b = self._symbols()
            return ca.Function(
                f"leg{self.leg}_{frame}_jacobian", [q, b], [self.frame_jacobian(q, b, frame)]
            )

        return self._function(("jac", frame), build)

    def rnea_function(self) -> ca.Function:
        """``Function(q, v, a (6,), base (4, 4)) -> tau (6,)`` [N m]."""

        def build() -> ca.Function:
            q, v, a, b = self._symbols()
            return ca.Function(f"leg{self.leg}_rnea", [q, v, a, b], [self.rnea(q, v, a, b)])

        return self._function(("rnea",), build)

    def gravity_function(self) -> ca.Function:
        """``Function(q (6,), base (4, 4)) -> g (6,)`` [N m], from the RNEA."""

        def build() -> ca.Function:
            q, _, _, b = self._symbols()
            return ca.Function(f"leg{self.leg}_gravity", [q, b], [self.gravity(q, b)])

        return self._function(("grav",), build)

    def energy_gravity_function(self) -> ca.Function:
        """``Function(q (6,), base (4, 4)) -> dV/dq (6,)`` [N m]: gravity from the energy.

        The gradient of the potential energy, an independent route to
        :meth:`gravity_function`.
        """

        def build() -> ca.Function:
            q, _, _, b = self._symbols()
            g = ca.gradient(self.potential_energy(q, b), q)
            return ca.Function(f"leg{self.leg}_energy_gravity", [q, b], [g])

        return self._function(("egrav",), build)

    def __repr__(self) -> str:
        return f"LegKinematics(leg={self.leg}, joints={len(self.joint_ids)}, chain={self._chain})"


_KINEMATICS: dict[tuple[int, int], tuple[Any, LegKinematics]] = {}


def leg_kinematics(robot: AthleteModel, leg: int | str) -> LegKinematics:
    """The cached :class:`LegKinematics` of ``leg`` (its CasADi functions are reused).

    Robot models are immutable, so one instance per (robot, leg) serves every plan.
    """
    i = robot.leg_index(leg)
    key = (id(robot), i)
    hit = _KINEMATICS.get(key)
    if hit is not None and hit[0] is robot:
        return hit[1]
    kin = LegKinematics(robot, i)
    _KINEMATICS[key] = (robot, kin)
    return kin
