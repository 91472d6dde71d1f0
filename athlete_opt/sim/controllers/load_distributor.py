"""The onboard weight-distribution controller (torque feedforward + force feedback)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv

from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Onboard

_ARANGE6 = np.arange(6)
_EYE3 = np.eye(3)

__all__ = ["LoadDistributor"]


class LoadDistributor:
    r"""Onboard weight distribution: the legs carry the load as the best force distribution.

    Stiff PD servos alone make a statically indeterminate stance share its load as springs do:
    with six feet (18 force components, 6 equilibrium equations) the 12 *internal* forces (the
    self-equilibrated part of the distribution) are set by the servo and contact compliances and
    by how the joint references happen to fit where the feet stand, not by the torque limits
    (measured: ~1.25-1.45x the optimum's largest utilisation), and the legs sag by
    ``tau / kp``. This is the robot's weight-distribution controller, in four parts:

    1. **Desired forces.** On the *measured* stance (joint angles, chassis pose, the local map's
       ground normals under the feet) with the *support set* ``S`` -- the feet on the ground
       (``C``: by the force sensors, joining above ``touch_force``, leaving below
       ``release_force``) minus the legs a controller is unloading (``unload``) -- it solves
       :func:`athlete_opt.stability.contact_forces` (min-max torque utilisation, friction
       ``mu``, at least ``min_normal`` per foot) at ``rate`` Hz and whenever ``S`` changes:
       ``f*``.
    2. **Commanded distribution.** ``f_c`` follows ``f*`` through a first-order filter,
       ``f_c <- f_c + alpha (f* - f_c)`` per control tick, with ``alpha = tick / tau_f`` (rows of
       feet off the ground are zero). A convex combination of equilibrium distributions is one,
       and the largest utilisation is convex in the forces, so a load transfer between two
       distributions (a foot unloaded before a lift, loaded after a touch-down) never needs
       more torque than its end points.
    3. **Torque feedforward** of that distribution plus a correction ``c`` (below),
       ``tau_ff = g(q) - sum_i J_i(q)^T (f_c,i + c_i)`` on the 36 leg joints (``J_i`` the foot
       Jacobian, translational, world-aligned; a leg in the air gets its own gravity torque
       ``g_i``). The servos then carry the load with no sag: the PD terms only correct errors,
       and the robot stands where its references are (less the contact compression).
    4. **Force feedback** through the servos' measured torques ``tau_m`` (the motor currents),
       for what the feedforward does not realise: references that do not fit the feet exactly
       (the wheels roll a little under the tangential forces, the ground compresses), the
       wheel touching off the foot frame, dynamics. On the big joints (hip yaw, hip pitch,
       knee pitch: they carry the load; the wrist torques also depend on where the rim
       touches) of the legs in ``C``, with leg columns ``J_i^q`` and base columns ``J_i^b``
       of ``J_i``, the error ``e_i = tau_m,i - (g_i - J_i^{qT} f_c,i)`` is
       ``J_i^{qT} (f_c,i - f_i)`` in static equilibrium; its *internal* part is the weighted
       least squares

       .. math:: d = \arg\min_d \sum_{i \in C} |W_i (J_i^{qT} d_i - e_i)|^2
                 \quad\text{s.t.}\quad \sum_{i \in C} J_i^{bT} d_i = 0

       (``W = diag(1 / effort limit)``: utilisation units), integrated as ``c <- c + gain d``.
       ``c`` is a set of *self-equilibrated* forces (world frame, re-projected on
       ``sum J_i^{bT} c_i = 0`` when ``C`` or the configuration changes): a feedforward
       ``-J^{qT} c`` moves nothing while the feet stick -- the ground takes it -- so the loop
       never pushes the chassis (holding the pose is the PD servos' job, so the integrator
       cannot wind up against it) and the measured distribution converges to ``f_c`` (time
       constant ``tick / gain``; slower for a leg the servos hold stiffly, near-stretched).
       Anti-windup: a leg whose feedforward is at an effort limit is not integrated, and
       ``|c_i|`` stays within half a foot's share of the weight.

    The loop runs at 50 Hz (``update_period``). The servo law stays
    ``tau = sat(kp (q_ref - q) + kd (v_ref - v) + tau_ff)``: saturation, effort limits and the
    torque monitor are untouched, and a joint sags by ``(tau - tau_ff) / kp``, the torque
    *not* fed forward over its stiffness.

    Controllers *shift weight* before lifting a leg by adding it to ``unload``: its desired
    force is then zero (``f*`` of the other feet) and the filter moves its load to the other
    feet while it is still on the ground. A marked leg stays in ``C`` (target zero) whatever its
    sensor reads until the controller releases it with the leg up (:meth:`release`): the
    feedforward does not push the foot down again while the lift starts. Once the foot is off
    the ground -- its sensor reads less than ``release_force``, or the controller has started
    lifting it (:meth:`lift`; a drifted sensor may read more than ``release_force`` in the
    air) -- its correction is no longer integrated (a foot in the air carries no force the
    least squares could fit) and fades out at the filter's rate, the other feet's
    corrections re-projected around it, so it is ~0 when the leg is released and the
    feedforward stays continuous. A released leg leaves ``C`` whatever its sensor reads and
    joins it again only above ``touch_force`` (its touch-down).

    Args:
        sim: the onboard computer (the robot model, servos, sensors).
        rate: how often [Hz] ``f*`` is recomputed (and at every change of ``S``).
        gain: fraction of the internal-force error corrected per control tick (0 < gain <= 1).
        filter_time: ``tau_f`` [s], time constant of the commanded distribution.
        mu: friction coefficient of the desired distribution [-] (a conservative estimate,
            the planner's).
        min_normal: least normal force [N] of a supporting foot in ``f*``.
        touch_force: sensed force [N] above which a foot joins the contact set.
        release_force: sensed force [N] below which it leaves it.

    Attributes:
        tau_ff: ``(42,)`` torque feedforward [N m] in the order of ``v[6:]`` (0 on the wheels).
        desired: ``(6, 3)`` desired forces ``f*`` [N] (zero rows outside the support set).
        forces: ``(6, 3)`` commanded forces ``f_c`` [N].
        support: the support set of ``desired`` (empty: no valid ``f*``, the targets hold).
        contact: ``(6,)`` the contact set ``C``.
        unload: legs to unload.
        lifting: the marked legs a controller has started lifting (:meth:`lift`).
        result: the last :class:`~athlete_opt.stability.forces.ForceResult` (or None).
    """

    update_period = 0.02
    corr_cap = 1.0

    def __init__(
        self,
        sim: Onboard,
        rate: float,
        gain: float,
        filter_time: float,
        mu: float,
        min_normal: float,
        touch_force: float,
        release_force: float,
    ) -> None:
        self.sim = sim
        self.model = sim.robot.model
        self.data = self.model.createData()
        # the loop runs every ``period`` control ticks (50 Hz at the default 100 Hz)
        self.period = max(1, int(round(self.update_period / sim.tick)))
        self.every = max(1, int(round(1.0 / (rate * sim.tick * self.period))))
        alpha = min(1.0, sim.tick / filter_time) if filter_time > 0 else 1.0
        self.gain = 1.0 - (1.0 - float(gain)) ** self.period
        self.alpha = 1.0 - (1.0 - alpha) ** self.period
        self.mu = float(mu)
        self.min_normal = float(min_normal)
        self.touch_force = float(touch_force)
        self.release_force = float(release_force)
        self.cols = sim.servos.leg_slices  # (6, 6) indices into the joint arrays
        self.vcols = self.cols + 6  # the same in v
        # index of the legs' own columns in the (6, 3, nv) foot Jacobians: (6, 3, 6)
        self._jl_index = (_ARANGE6[:, None, None], np.arange(3)[None, :, None], self.vcols[:, None])
        self._big = self.cols[:, :3].copy()  # the big joints' columns (6, 3)
        self.lim = sim.servos.limit[self.cols]  # (6, 6)
        self._neg_lim = -self.lim
        self.w2 = 1.0 / self.lim**2  # LS weights
        self.fids = [sim.robot.frame_id(f"leg{i}_foot") for i in range(6)]
        import qpsolvers

        # the same strictly convex QP on any backend; daqp is the fastest here (~1 ms)
        self.solver = "daqp" if "daqp" in qpsolvers.available_solvers else "proxqp"
        self.reset()

    def reset(self) -> None:
        """Forget the feedforward, the targets and the contact history."""
        self.tau_ff = np.zeros(len(self.sim.servos.limit))
        self.corr = np.zeros((6, 3))
        self._clipped = np.zeros(6, dtype=bool)
        self.desired = np.zeros((6, 3))
        self.forces = np.zeros((6, 3))
        self.support: tuple[int, ...] = ()
        self.contact = np.zeros(6, dtype=bool)
        self.unload: set[int] = set()
        self.lifting: set[int] = set()
        self.result = None
        self._age = 1 << 30
        self._tick = -1
        self._projected: list[int] = []

    def prime(self, q: np.ndarray, contacts: np.ndarray, normals: np.ndarray) -> None:
        """Start from the best distribution of the current configuration on ``contacts``.

        Used when the robot is placed in a stance (:meth:`Simulator.reset`): the feet of the
        stance count as on the ground (ground ``normals`` ``(6, 3)``), and the feedforward
        carries the weight from the start.

        Args:
            q: the configuration ``(nq,)`` the robot is placed in.
            contacts: ``(6,)`` the feet on the ground.
            normals: ``(6, 3)`` the ground normals under them.
        """
        self.reset()
        self.contact = np.asarray(contacts, dtype=bool).copy()
        self._kinematics(q)
        support = tuple(int(i) for i in np.flatnonzero(self.contact))
        if len(support) >= 3:
            self._solve(q, support, normals)
            self.forces = self.desired.copy()
        self._feedforward()

    def lift(self, leg: int) -> None:
        """The weight shift off marked ``leg`` is over and its foot is going up.

        The leg stays marked (target zero, in ``C``); its correction fades out from now on,
        whatever its force sensor reads.
        """
        self.unload.add(leg)
        self.lifting.add(leg)

    def release(self, leg: int) -> None:
        """Clear the mark of ``leg``, which is up: it leaves ``C`` until its touch-down.

        With the leg in the air the force sensor's reading is its drift alone (up to the
        bias at which the motors refuse commands, more than ``release_force``): the leg
        joins ``C`` again only when its sensor reads more than ``touch_force``.
        """
        self.unload.discard(leg)
        self.lifting.discard(leg)
        self.contact[leg] = False
        self.corr[leg] = 0.0

    def target_normals(self, legs: list[int]) -> np.ndarray | None:
        """Desired normal forces ``(len(legs),)`` [N] of ``legs`` (None without a target)."""
        if not self.support:
            return None
        return self.desired[legs, 2].copy()

    def _kinematics(self, q: np.ndarray) -> None:
        """Foot Jacobians (base ``jb`` and leg ``jl`` columns, ``(6, 3, 6)``), gravity."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        for f in self.fids:  # only the feet's frames are read
            pin.updateFramePlacement(m, d, f)
        g = pin.computeGeneralizedGravity(m, d, q)
        lwa = pin.LOCAL_WORLD_ALIGNED
        frame_jacobian = pin.getFrameJacobian
        jac = np.array([frame_jacobian(m, d, f, lwa)[:3] for f in self.fids])  # (6, 3, nv)
        self.jb = jac[:, :, :6]
        self.jl = jac[self._jl_index]
        self.gl = g[self.vcols]

    def _feedforward(self) -> None:
        f = self.forces + self.corr
        tau = self.gl - (self.jl.transpose(0, 2, 1) @ f[:, :, None])[:, :, 0]
        self._clipped = (np.abs(tau) > self.lim).any(axis=1)
        np.maximum(tau, self._neg_lim, out=tau)
        self.tau_ff[self.cols] = np.minimum(tau, self.lim, out=tau)

    def _wrench_map(self, contact: list[int]) -> np.ndarray:
        """``(6, 3k)``: net wrench on the base of forces on the feet ``contact``."""
        return self.jb[contact].transpose(2, 0, 1).reshape(6, -1)

    def _internal(self, contact: list[int], held: list[int] | None = None) -> None:
        """Project the correction on the self-equilibrated forces of the feet in ``contact``.

        The corrections of the feet in ``held`` (a subset of ``contact``: marked legs off the
        ground, whose corrections fade out) are kept as they are; the others are projected
        (least change) so that the whole is self-equilibrated, ``sum_i J_i^{bT} c_i = 0``.
        """
        c = self.corr
        c[~self.contact] = 0.0
        held = [] if held is None else held
        free = [i for i in contact if i not in held]
        if not free:
            c[contact] = 0.0
            return
        a = self._wrench_map(free)
        x = c[free].ravel()
        r = a @ x
        if held:
            r += self._wrench_map(held) @ c[held].ravel()
        try:
            x = x - a.T @ np.linalg.solve(a @ a.T, r)
        except np.linalg.LinAlgError:
            x = np.zeros_like(x)
            c[held] = 0.0
        c[free] = x.reshape(-1, 3)

    def _solve(
        self, q: np.ndarray, support: tuple[int, ...], normals: np.ndarray | None = None
    ) -> None:
        from athlete_opt.errors import AthleteOptError
        from athlete_opt.stability import contact_forces
        from athlete_opt.stance import Stance

        sim = self.sim
        m, d = self.model, self.data
        mask = np.zeros(6, dtype=bool)
        mask[list(support)] = True
        feet = np.array([d.oMf[f].translation for f in self.fids])
        try:
            stance = Stance(
                pin.XYZQUATToSE3(q[:7]),
                feet,
                mask,
                q,
                pin.centerOfMass(m, d, q, False),
                sim.ground_normals() if normals is None else normals,
                sim.robot,
            )
            fr = contact_forces(
                sim.robot, stance, mu=self.mu, min_normal=self.min_normal, solver=self.solver
            )
        except AthleteOptError:
            fr = None
        self.result = fr
        if fr is not None and fr.status in (Status.OK, Status.TORQUE_LIMIT):
            self.desired = np.array(fr.forces)
            self.support = support
        else:
            self.support = ()

    def update(self) -> None:
        """One control tick: contact set, desired forces, feedforward and its correction."""
        self._tick += 1
        if self._tick % self.period:
            return
        sim = self.sim
        q = sim.q
        sensed = sim.sensed_forces()
        unload = self.unload  # a leg being unloaded stays a stance leg (target 0)
        rel, touch = self.release_force, self.touch_force
        was = self.contact.tolist()
        now = [
            (f > rel or i in unload) if c else f > touch
            for i, (c, f) in enumerate(zip(was, sensed.tolist(), strict=True))
        ]
        self.contact = np.array(now)
        contact = [i for i in range(6) if now[i]]
        support = tuple(i for i in contact if i not in unload)
        self._kinematics(q)
        self._age += 1
        project = contact != self._projected
        if len(support) >= 3 and (support != self.support or self._age >= self.every):
            self._solve(q, support)
            self._age = 0
            project = True
        elif len(support) < 3:
            self.support = ()
        f = self.forces
        if self.support:
            f += self.alpha * (self.desired - f)
        if len(contact) < 6:
            f[~self.contact] = 0.0
        # a marked leg off the ground carries no force: its correction is not integrated (the
        # least squares would fit it a force the foot cannot have, the feet on the ground a
        # net wrench to balance it, a loop that feeds itself) and fades out at the rate the
        # commanded distribution moves its load, the others re-projected around it, so the
        # feedforward stays continuous when the mark is cleared with the leg up
        lifting = self.lifting
        if lifting:
            lifting &= unload  # a mark cleared by other means ends the lift too
        airborne = [i for i in contact if i in unload and (i in lifting or sensed[i] < rel)]
        if airborne:
            self.corr[airborne] *= 1.0 - self.alpha
            project = True
        if project:
            self._internal(contact, airborne)
            self._projected = contact
        loaded = [i for i in contact if i not in airborne] if airborne else contact
        if len(loaded) >= 3:
            self._correct(loaded, airborne)
        self._feedforward()

    def _correct(self, contact: list[int], held: list[int] | None = None) -> None:
        """Integrate the internal part of the measured force error into the correction.

        The error is read on the big joints (hip yaw, hip pitch, knee pitch), which carry the
        load (the wrist torques also depend on where on the rim the wheel touches). The least
        squares ``min sum_i |W_i (J_i^{qT} d_i - e_i)|^2`` over self-equilibrated ``d``
        (``A d = 0``, ``A`` the net-wrench map) is one KKT solve: with the block-diagonal
        ``M = diag(J_i^q W_i^2 J_i^{qT} + eps)`` and ``r_i = J_i^q W_i^2 e_i``,
        ``M d + A^T l = r``, ``A d = 0``. Anti-windup:
        a leg whose feedforward is at an effort limit is not integrated, and the correction of
        a foot stays within half its share of the weight.
        """
        k = len(contact)
        n = 3 * k
        if k == 6:  # all feet: views, no gathers
            jl, gl, fo, jb = self.jl[:, :, :3], self.gl[:, :3], self.forces, self.jb
            w2, tm = self.w2[:, None, :3], self.sim.tau_measured()[self._big]
        else:
            jl, gl, fo, jb = (
                self.jl[contact][:, :, :3],
                self.gl[contact][:, :3],
                self.forces[contact],
                self.jb[contact],
            )
            w2, tm = self.w2[contact][:, None, :3], self.sim.tau_measured()[self._big[contact]]
        jt = jl.transpose(0, 2, 1)  # (k, 3, 3)
        e = tm - gl + (jt @ fo[:, :, None])[:, :, 0]  # measured - (gravity - J^T f)
        jw = jl * w2
        m = jw @ jt
        m += (1e-3 * (m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]))[:, None, None] * _EYE3
        # the equality-constrained least squares as one KKT system [M A^T; A 0] [d; l] = [r; 0]
        # (its right side in the last column), solved by LAPACK's gesv
        kkt = np.zeros((n + 6, n + 7))
        kkt[:n, :n].reshape(k, 3, k, 3)[_ARANGE6[:k], :, _ARANGE6[:k], :] = m
        at = jb.reshape(n, 6)  # rows: the feet's force components
        kkt[:n, n : n + 6] = at
        kkt[n:, :n] = at.T
        kkt[:n, n + 6] = (jw @ e[:, :, None]).ravel()
        _, _, x, info = dgesv(kkt[:, : n + 6], kkt[:, n + 6])
        if info != 0:
            return
        d = x[:n].reshape(k, 3)
        sel = slice(None) if k == 6 else contact  # all feet: views, no gathers
        clipped = self._clipped[sel]
        any_clipped = clipped.any()
        if any_clipped:
            d[clipped] = 0.0
        c = self.corr
        d *= self.gain
        c[sel] += d
        cap = self.corr_cap * self.sim.weight / len(contact)
        cc = c[sel]
        norm = np.sqrt((cc * cc).sum(axis=1))
        if any_clipped or norm.max() > cap:
            c[sel] *= np.minimum(1.0, cap / np.maximum(norm, 1e-9))[:, None]
            self._internal(contact + (held or []), held)
