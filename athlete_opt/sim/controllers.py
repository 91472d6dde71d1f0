"""The robot's onboard controllers: they turn a command into joint references, tick by tick.

These are the robot's own executives (not the planners): each reads the *measured* state
(chassis pose, foot positions by forward kinematics, wheel headings, force-sensor readings --
true force plus drift) and produces the 42 joint references that the servos track. They use the
robot's closed-form leg IK only.

Common conventions:

* Paths are minimum-jerk in time, ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``, with durations
  chosen so that every joint stays below ``speed_fraction`` of its velocity limit: a uniformly
  sampled joint path of length ``L`` [rad] takes ``T = 1.875 L / (f v_max)`` (1.875 is the peak
  of ``ds/dtau``; a non-uniform one is timed by its steepest segment).
* **Delta IK.** A loaded leg stands ``(tau - tau_ff) / kp`` short of its reference (joint sag;
  with the weight-distribution feedforward only its small residual). A controller that
  recomputed the references from the measured pose would drop that preload and the chassis
  would sink. So each controller records, at its start, ``offset = q_ref - IK(measured)`` per
  leg and adds it to every IK reference it computes (a leg whose offset exceeds 0.15 rad, i.e. a
  different IK branch, gets none).
* **Weight distribution.** :class:`LoadDistributor` runs underneath every controller (when
  ``Limits.load_distribution``): it feeds the torques of the best force distribution forward to
  the servos. Controllers that lift a foot first *shift the weight* off it (they add the leg to
  ``LoadDistributor.unload`` and wait until its sensor reads less than ``Limits.unload_force``,
  at most ``Limits.unload_time``), and the roll comes to rest for every scheduled lift and
  put-down.
* Wheels keep their current rolling direction (world heading of the fork's z axis) unless the
  command steers them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.geometry import convex_hull, rot_z, wrap_angle
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.commands import JointMove
    from athlete_opt.sim.simulator import Measurement, Simulator

__all__ = [
    "Controller",
    "HoldController",
    "JointMoveController",
    "LoadDistributor",
    "RollController",
    "SequenceController",
    "ShiftController",
    "StepController",
    "min_jerk",
]

_SPEED_FRACTION = 0.6
_MAX_OFFSET = 0.15


def min_jerk(tau: float) -> float:
    """Minimum-jerk time scaling ``s(tau)``, ``tau`` clipped to [0, 1]."""
    t = min(max(tau, 0.0), 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def _duration(path: np.ndarray, vlim: np.ndarray, t_min: float) -> float:
    """Minimum-jerk duration [s] of a joint path ``(K, n)`` within ``_SPEED_FRACTION * vlim``.

    The samples are equally spaced in the path parameter ``u``, so a joint moves at
    ``|dq_k| (K - 1) du/dt`` on segment ``k``; with ``du/dt <= 1.875 / T`` the duration is set
    by the steepest segment (the total length ``L`` for a uniform path; a path that is fast on
    a few segments -- a wrist near its singularity -- gets the time it needs there).
    """
    if len(path) < 2:
        return t_min
    steep = np.abs(np.diff(path, axis=0)).max(axis=0) * (len(path) - 1)
    return max(t_min, float(np.max(1.875 * steep / (_SPEED_FRACTION * vlim))))


def _interp(u: np.ndarray, qs: np.ndarray, s: float) -> np.ndarray:
    """Piecewise-linear interpolation of samples ``qs (K, n)`` at parameters ``u (K,)``."""
    if s <= u[0]:
        return qs[0].copy()
    if s >= u[-1]:
        return qs[-1].copy()
    k = int(np.searchsorted(u, s)) - 1
    w = (s - u[k]) / (u[k + 1] - u[k])
    return (1.0 - w) * qs[k] + w * qs[k + 1]


def _offset(qref_leg: np.ndarray, q_ik: np.ndarray) -> np.ndarray:
    """Sag offset ``(6,)`` of a leg: ``q_ref - q_ik`` on the three big joints.

    The wrist carries little torque and may switch IK branch when the wheel steers, so it gets
    none; an offset above 0.15 rad (a different IK branch) is dropped.
    """
    off = np.zeros(6)
    d = np.asarray(wrap_angle(qref_leg[:3] - q_ik[:3]), dtype=float)
    if np.max(np.abs(d)) <= _MAX_OFFSET:
        off[:3] = d
    return off


def _flip_wrist(q: np.ndarray) -> np.ndarray:
    """The other wrist solution ``(n, 6)`` of leg angles ``q``.

    The same fork axis with the wheel turned by pi about it (axle and rolling direction
    reversed): ``R' = Rx(a) Ry(b) Rz(c) Rx(pi)`` re-expressed in the wrist's X-Y-Z angles (knee
    roll, ankle pitch, ankle roll).
    """
    a, b, c = q[:, 3], q[:, 4], q[:, 5]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    # entries of R = Rx(a) Ry(b) Rz(c) needed below; R' = R diag(1, -1, -1)
    r00, r01, r02 = cb * cc, -cb * sc, sb
    r12 = -sa * cb
    r22 = ca * cb
    out = q.copy()
    out[:, 4] = np.arcsin(np.clip(-r02, -1.0, 1.0))
    out[:, 3] = np.arctan2(r12, -r22)
    out[:, 5] = np.arctan2(r01, r00)
    return out


def leg_ik(
    sim: Simulator,
    leg: int,
    chassis: pin.SE3,
    targets: np.ndarray,
    heading: float,
    near: np.ndarray,
    max_jump: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leg IK whose wheel orientation is continuous with the joint angles ``near`` ``(6,)``.

    The closed-form IK chooses between the two orientations of the wheel (rolling direction
    ``+-heading``) by the smaller wrist angles, which flips the wrist by pi when the heading
    crosses the tie (a wheel steered tangentially sits exactly on it). A controller must not do
    that under load, so of the two wrist solutions the one closer to ``near`` is kept (if it is
    within the joint limits).

    With ``max_jump`` [rad] (incremental tracking, where any real motion is small), a solution
    whose wrist is farther than that from ``near`` -- a +-pi joint wrapped at its limit -- is not
    ok: the servo would spin the wrist round under load.

    Returns:
        ``q (n, 6)``, ``miss (n,)``, ``ok (n,)`` as :meth:`AthleteModel.leg_ik_batch`.
    """
    pts = np.asarray(targets, dtype=float).reshape(-1, 3)
    q, miss, ok = sim.robot.leg_ik_batch(leg, chassis, pts, heading=heading)
    alt = _flip_wrist(q)
    lo, hi = sim.robot.leg_limits(leg)
    alt_ok = np.all((alt >= lo - 1e-9) & (alt <= hi + 1e-9), axis=1) & (miss <= 0.0)
    d1 = np.max(np.abs(np.asarray(wrap_angle(q[:, 3:] - near[3:]))), axis=1)
    d2 = np.max(np.abs(np.asarray(wrap_angle(alt[:, 3:] - near[3:]))), axis=1)
    take = alt_ok & ((d2 < d1) | ~ok)
    q = np.where(take[:, None], alt, q)
    ok = np.where(take, True, ok)
    # unwrap the +-pi wrist joints next to ``near`` when the limits allow
    for j in (3, 5):
        cand = near[j] + np.asarray(wrap_angle(q[:, j] - near[j]))
        inside = (cand >= lo[j]) & (cand <= hi[j])
        q[:, j] = np.where(inside, cand, q[:, j])
    if max_jump is not None:
        ok = ok & (np.max(np.abs(q[:, 3:] - near[3:]), axis=1) <= max_jump)
    return q, miss, ok


def desired_loads(
    weight: float,
    feet_xy: np.ndarray,
    com_xy: np.ndarray,
    levers: np.ndarray | None = None,
) -> np.ndarray | None:
    """Normal forces ``(n,)`` [N] that hold ``weight`` over the feet.

    ``argmin sum w_i F_i^2`` s.t. ``sum F = weight`` and ``sum F (p_i - com) = 0`` (moment
    balance about the centre of mass ``com_xy``), with ``w_i = levers_i^2`` (the horizontal
    hip-to-foot distances: a stretched leg's load costs more hip torque) or ``w_i = 1``
    (minimum norm: what a compliant PD-servoed stance settles to on flat ground). None with
    fewer than three feet or collinear feet.
    """
    if len(feet_xy) < 3:
        return None
    a = np.vstack([np.ones(len(feet_xy)), (feet_xy - com_xy).T])
    winv = np.ones(len(feet_xy)) if levers is None else 1.0 / np.maximum(levers, 0.3) ** 2
    try:
        aw = a * winv
        return aw.T @ np.linalg.solve(aw @ a.T, np.array([weight, 0.0, 0.0]))
    except np.linalg.LinAlgError:
        return None


def hip_levers(sim: Simulator, m: Measurement, legs: list[int]) -> np.ndarray:
    """Horizontal distances [m] from each leg's hip to its foot."""
    return np.array(
        [np.linalg.norm(m.feet[i, :2] - sim.robot.hip_position(i, m.base)[:2]) for i in legs]
    )


class Controller:
    """Base class: ``start`` once, then ``update`` every control tick until it returns None.

    Attributes:
        nominal_duration: planned duration [s] (for time-outs and random failures).
        expect_slip: wheels may slide during this command without it being ``SLIPPED``.
        expected_delta: ``(dx, dy, dz)`` [m] world displacement of the chassis the command
            intends.
        expected_dyaw: intended chassis yaw change [rad].
    """

    nominal_duration: float = 0.0
    expect_slip: bool = False

    def __init__(self) -> None:
        self.expected_delta = np.zeros(3)
        self.expected_dyaw = 0.0

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state; return an error message if no reference exists."""
        return None

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """Joint references ``(42,)`` for time ``t`` [s] since the start, or None when done."""
        raise NotImplementedError

    def finish(self, sim: Simulator) -> tuple[Status, str] | None:
        """Final check of the outcome (None: fine)."""
        return None


class HoldController(Controller):
    """Hold the current references for ``duration`` [s]."""

    def __init__(self, duration: float) -> None:
        super().__init__()
        self.nominal_duration = float(duration)

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        self.ref = sim.q_ref.copy()
        return None

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        return None if t > self.nominal_duration + 1e-9 else self.ref


class SequenceController(Controller):
    """Run controllers one after the other (each starts from the state the previous left)."""

    def __init__(self, parts: list[Controller]) -> None:
        super().__init__()
        self.parts = parts

    @property
    def nominal_duration(self) -> float:  # type: ignore[override]
        """Sum of the parts' (planned or estimated) durations [s]."""
        return sum(p.nominal_duration for p in self.parts)

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        self._k = 0
        self._t0 = 0.0
        return self.parts[0].start(sim)

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        while self._k < len(self.parts):
            ref = self.parts[self._k].update(sim, t - self._t0)
            if ref is not None:
                return ref
            bad = self.parts[self._k].finish(sim)
            if bad is not None:
                self.failure = bad
                return None
            self._k += 1
            self._t0 = t
            if self._k < len(self.parts):
                err = self.parts[self._k].start(sim)
                if err is not None:
                    self.failure = (Status.UNREACHABLE, err)
                    return None
        return None

    def finish(self, sim: Simulator) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        return getattr(self, "failure", None)


# ----------------------------------------------------------------------------- JointMove


class JointMoveController(Controller):
    """Track a :class:`~athlete_opt.commands.JointMove`; legs not listed hold.

    Between samples: cubic Hermite if the move has velocities, linear otherwise. If the move
    does not start at the current references, a minimum-jerk transition to its first sample is
    prepended. Ends with a settle period at the last sample. With the weight-distribution
    controller (``unload`` given) and at least three loaded legs not in the move (so the base
    stays put), a listed leg that is on the ground and whose foot the move raises by more than
    2 cm is unloaded first (weight shift, as :class:`StepController`); the
    move starts when those feet are unloaded (or the wait is over), and the mark is cleared
    once the foot is 2 cm up.

    A listed leg whose foot the move raises is *guarded*: once it is off the ground, a sensed
    force above ``bump_factor * touch_force`` while the planned foot is still more than
    ``bump_clearance`` above its planned end height (forward kinematics of the references,
    base fixed) means the swing struck terrain the plan did not know about; the move stops
    there, holding, with ``TRACKING_ERROR`` (a real leg's collision stop) instead of pushing the
    foot on into the obstacle until a standing leg saturates. A guarded foot that ends the
    move without carrying ``seek_load * touch_force`` (the ground is lower than the plan's
    map, or the foot only grazes it) is lowered along the vertical at ``seek_speed`` until it
    does, at most ``seek_depth`` (a guarded move to contact), so the weight distribution counts
    it and loads it; the settle period starts after that.
    """

    bump_factor = 1.5
    bump_clearance = 0.05
    seek_speed = 0.05
    seek_depth = 0.10
    seek_load = 2.0

    def __init__(
        self,
        cmd: JointMove,
        settle: float,
        unload: tuple[float, float] | None = None,
        touch_force: float = 300.0,
    ) -> None:
        super().__init__()
        self.cmd = cmd
        self.settle = settle
        self.unload = unload
        self.touch = touch_force

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        cmd = self.cmd
        self.cols = np.concatenate([sim.servos.leg_slices[leg] for leg in cmd.legs])
        self.ref = sim.q_ref.copy()
        q0 = self.ref[self.cols]
        gap = np.abs(cmd.q[0] - q0)
        self.t0 = 0.0
        if gap.max() > 1e-3:
            self.t0 = _duration(np.stack([q0, cmd.q[0]]), sim.servos.vlim[self.cols], 0.3)
            sim.event(f"transition of {gap.max():.3f} rad to the first sample ({self.t0:.2f} s)")
        self.q_start = q0
        self.nominal_duration = self.t0 + cmd.duration + self.settle
        self.seeking: dict[int, tuple[np.ndarray, float]] | None = None
        self.t_seek_end: float | None = None
        self.t_shift: float | None = 0.0
        self.raised: dict[int, float] = {}
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        self._guard(sim, m)
        holding = [i for i in range(6) if i not in cmd.legs and m.sensed[i] > self.touch]
        if self.unload is not None and len(holding) >= 3:  # the base stays where it is
            for leg in cmd.legs:
                if m.sensed[leg] > self.unload[0] and self._rise(leg) > 0.02:
                    self.raised[leg] = float(m.feet[leg, 2])
                    sim.loads.unload.add(leg)
            if self.raised:
                self.t_shift = None
                self.nominal_duration += self.unload[1]
        return None

    def _guard(self, sim: Simulator, m: Measurement) -> None:
        """Per raised leg: the samples where the planned foot is above its end height."""
        self.guarded: dict[int, np.ndarray] = {}  # leg -> bool per sample
        self.airborne: set[int] = set()
        self.bump: tuple[int, np.ndarray, float] | None = None
        self.z0: dict[int, float] = {}  # foot height at the start
        # per listed leg: the foot height now and at every sample (forward kinematics, base
        # fixed)
        self.heights: dict[int, tuple[float, np.ndarray]] = {}
        q = sim.q.copy()
        for k, leg in enumerate(self.cmd.legs):
            qi = sim.robot.q_indices(leg)
            now = float(sim.robot.foot_position(q, leg)[2])
            z = np.empty(len(self.cmd.q))
            for j, row in enumerate(self.cmd.q[:, 6 * k : 6 * k + 6]):
                q[qi] = row
                z[j] = sim.robot.foot_position(q, leg)[2]
            q[qi] = sim.q[qi]
            self.heights[leg] = (now, z)
            if m.sensed[leg] <= self.touch:
                continue  # a leg already in the air: nothing to tell a bump from
            if z.max() - z[0] > 0.02:
                self.guarded[leg] = z - z[-1] > self.bump_clearance
                self.z0[leg] = float(m.feet[leg, 2])

    def _seek(self, sim: Simulator, t: float) -> bool:
        """Lower the guarded feet that did not touch; False once every one touched or gave up."""
        m = sim.measure()
        if self.seeking is None:
            light = [leg for leg in self.guarded if m.sensed[leg] < self.seek_load * self.touch]
            self.seeking = {leg: (m.feet[leg].copy(), t) for leg in light}
            self.nominal_duration += self.seek_depth / self.seek_speed
        for leg, (p0, ts) in list(self.seeking.items()):
            dz = self.seek_speed * (t - ts)
            found = m.sensed[leg] > self.seek_load * self.touch
            if found or dz > self.seek_depth:
                sim.event(
                    f"leg {leg} {'touched' if found else 'found no ground'} "
                    f"{dz:.3f} m below its planned end"
                )
                del self.seeking[leg]
                continue
            cols = sim.servos.leg_slices[leg]
            q, _, ok = leg_ik(
                sim, leg, m.base, p0 - np.array([0.0, 0.0, dz]), m.headings[leg], self.ref[cols]
            )
            if ok[0]:
                self.ref[cols] = q[0]
        if self.seeking:
            return True
        self.t_seek_end = t
        return False

    def _bumped(self, sim: Simulator, tm: float) -> bool:
        """Whether a guarded swing struck the terrain at move time ``tm``."""
        if not self.guarded:
            return False
        m = sim.measure()
        k = int(np.clip(np.searchsorted(self.cmd.t, tm, side="right") - 1, 0, len(self.cmd.t) - 1))
        for leg, above in self.guarded.items():
            if leg not in self.airborne:
                if m.feet[leg, 2] > self.z0[leg] + 0.02 and m.sensed[leg] < self.touch:
                    self.airborne.add(leg)
                continue
            # still above the end at this sample and the next, and pressing on something
            if above[k : k + 2].all() and m.sensed[leg] > self.bump_factor * self.touch:
                self.bump = (leg, m.feet[leg].copy(), float(m.sensed[leg]))
                return True
        return False

    def finish(self, sim: Simulator) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        if self.bump is None:
            return None
        leg, p, f = self.bump
        return (
            Status.TRACKING_ERROR,
            f"leg {leg} struck the terrain at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m during its "
            f"swing ({f:.0f} N sensed): the terrain there is higher than the plan's map; "
            "the move stopped with the foot on it",
        )

    def _rise(self, leg: int) -> float:
        """Highest rise [m] of ``leg``'s foot along the move (forward kinematics, base fixed)."""
        now, z = self.heights[leg]
        return max(float(z.max()), now) - now

    def _sample(self, t: float) -> np.ndarray:
        cmd = self.cmd
        tt, qq = cmd.t, cmd.q
        if t >= tt[-1]:
            return qq[-1]
        k = int(np.searchsorted(tt, t, side="right")) - 1
        h = tt[k + 1] - tt[k]
        s = (t - tt[k]) / h
        if cmd.v is None:
            return (1.0 - s) * qq[k] + s * qq[k + 1]
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        return h00 * qq[k] + h10 * h * cmd.v[k] + h01 * qq[k + 1] + h11 * h * cmd.v[k + 1]

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        if self.t_shift is None:  # the weight shift before the move
            m = sim.measure()
            light = all(m.sensed[leg] < self.unload[0] for leg in self.raised)
            if not light and t < self.unload[1]:
                return self.ref
            sim.event(
                f"leg(s) {sorted(self.raised)} unloaded to "
                f"{', '.join(f'{m.sensed[leg]:.0f}' for leg in self.raised)} N in {t:.2f} s"
            )
            self.t_shift = t
            self.nominal_duration += t - self.unload[1]
        if self.raised:
            feet = sim.measure().feet
            for leg, z0 in list(self.raised.items()):
                if feet[leg, 2] > z0 + 0.02:
                    sim.loads.unload.discard(leg)
                    del self.raised[leg]
        t = t - self.t_shift
        t_end = self.t0 + self.cmd.duration
        if t > t_end and self.guarded and self.t_seek_end is None:
            if self._seek(sim, t):
                return self.ref
        if t > (self.t_seek_end or t_end) + self.settle + 1e-9:
            return None
        if t >= self.t0 and self._bumped(sim, t - self.t0):
            sim.event(self.finish(sim)[1])
            return None
        if t < self.t0:
            s = min_jerk(t / self.t0)
            self.ref[self.cols] = (1.0 - s) * self.q_start + s * self.cmd.q[0]
        else:
            self.ref[self.cols] = self._sample(t - self.t0)
        return self.ref


# ----------------------------------------------------------------------------- Step


class StepController(Controller):
    """Lift a foot vertically, move it over, put it down with touch-down detection and loading.

    Phases: with the weight-distribution controller, *unload* first (weight shift: the leg's
    desired force is zero, the foot's reference rises ``k_unload`` m/(N s) times the sensed
    force, until the sensor reads less than the unload force or the wait is over); *lift* the
    foot straight up to ``max(start z, target z) + lift_height``; optional
    *pause* (``on_apex`` is called then: Recalibrate re-zeroes the force sensor there); *swing*
    horizontally over the target; *descend* to the target height (re-planned from the chassis
    pose measured at the end of the swing, so chassis sway during the swing is compensated);
    *probe* further down at 4 cm/s until the force sensor reads ``touch_force`` (touch-down; if
    the ground is not found within ``search_depth`` the step fails with ``TRACKING_ERROR``); *load*:
    with the weight-distribution controller the foot joins its support set and is loaded by
    force (the reference only follows the foot down as the ground compresses) until it carries
    ``load_fraction`` of its desired force (or the unload wait is over); without it, keep
    pressing at 3 cm/s until the leg carries ``load_fraction`` of its share of the weight
    (:func:`desired_loads`, at most 6 cm past touch-down), the reference moving ``splay``
    outward (radially from the chassis centre) over the first 2 cm: friction holds the foot,
    so this is a tangential preload -- the ground pushes the foot inward, which unloads the
    hip pitch joints as the torque-optimal force distribution does; *settle*.
    """

    k_unload = 2.0e-5

    def __init__(
        self,
        leg: int,
        target: np.ndarray | None,
        lift_height: float,
        settle: float,
        touch_force: float,
        search_depth: float = 0.12,
        pause: float = 0.0,
        on_apex: object = None,
        load_fraction: float = 0.9,
        splay: float = 0.0,
        unload: tuple[float, float] | None = None,
    ) -> None:
        super().__init__()
        self.leg = leg
        self.unload = unload
        self.target = None if target is None else np.asarray(target, dtype=float)
        self.lift = float(lift_height)
        self.settle = settle
        self.touch_force = touch_force
        self.search = search_depth
        self.pause = pause
        self.on_apex = on_apex
        self.load_fraction = load_fraction
        self.splay = float(splay)
        self.q_splay = None
        self.nominal_duration = 4.0 + self.pause + self.settle  # estimate until start()

    def _ik(self, sim: Simulator, chassis: pin.SE3, pts: np.ndarray) -> tuple[np.ndarray, bool]:
        q, _, ok = leg_ik(sim, self.leg, chassis, pts, self.heading, self.near)
        return q, bool(np.all(ok))

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        leg = self.leg
        p0 = m.feet[leg].copy()
        tgt = p0.copy() if self.target is None else self.target
        self.tgt = tgt
        self.heading = float(m.headings[leg])
        self.chassis = m.base
        self.near = sim.q_ref[sim.servos.leg_slices[leg]]
        zc = max(p0[2], tgt[2]) + self.lift
        n = 12
        lift_pts = np.linspace(p0, [p0[0], p0[1], zc], n)
        q_lift, ok1 = self._ik(sim, m.base, lift_pts)
        dxy = float(np.hypot(*(tgt[:2] - p0[:2])))
        swing_pts = np.linspace(
            [p0[0], p0[1], zc], [tgt[0], tgt[1], zc], max(2, int(dxy / 0.05) + 2)
        )
        q_swing, ok2 = self._ik(sim, m.base, swing_pts)
        down_pts = np.linspace([tgt[0], tgt[1], zc], tgt, n)
        _, ok3 = self._ik(sim, m.base, down_pts)
        if not (ok1 and ok2 and ok3):
            return (
                f"step of leg {leg} from {np.round(p0, 3).tolist()} to "
                f"{np.round(tgt, 3).tolist()} m with lift {self.lift:.2f} m is out of the leg's "
                "reach (or joint limits) from the measured chassis pose"
            )
        cols = sim.servos.leg_slices[leg]
        self.cols = cols
        self.vlim = sim.servos.vlim[cols]
        self.ref = sim.q_ref.copy()
        self.offset = _offset(self.ref[cols], q_lift[0])
        self.q_lift = q_lift
        self.u_lift = np.linspace(0.0, 1.0, n)
        self.T_lift = _duration(q_lift, self.vlim, 1.0)
        self.q_swing = q_swing
        self.u_swing = np.linspace(0.0, 1.0, len(q_swing))
        self.T_swing = _duration(q_swing, self.vlim, 0.5) if dxy > 1e-3 else 0.0
        self.zc = zc
        self.phase = "lift"
        self.t_phase = 0.0
        self.nominal_duration = self.T_lift + self.pause + self.T_swing + 2.0 * self.T_lift + 2.5
        self.nominal_duration += self.settle
        self.dq_unload = np.zeros(6)
        self.dz_unload = 0.0
        if self.unload is not None and m.sensed[leg] > self.unload[0]:
            # shift the weight off the foot before lifting it
            sim.loads.unload.add(leg)
            self.phase = "unload"
            self.nominal_duration += self.unload[1]
            self.z_grid_unload = np.linspace(0.0, 0.05, 6)
            self.q_unload, _ = self._ik(sim, m.base, p0 + np.outer(self.z_grid_unload, [0, 0, 1]))
        return None

    def _plan_descent(self, sim: Simulator) -> None:
        m = sim.measure()
        tgt = self.tgt
        z_end = tgt[2] - self.search
        self.z_grid = np.linspace(self.zc, z_end, max(8, int((self.zc - z_end) / 0.02) + 1))
        pts = np.column_stack(
            [np.full_like(self.z_grid, tgt[0]), np.full_like(self.z_grid, tgt[1]), self.z_grid]
        )
        near = self.ref[self.cols]
        self.chassis_descent = m.base
        q, _, ok = leg_ik(sim, self.leg, m.base, pts, self.heading, near)
        if not ok[: int(np.searchsorted(-self.z_grid, -tgt[2])) + 1].all():
            self.chassis_descent = self.chassis
            q, _, ok = leg_ik(sim, self.leg, self.chassis, pts, self.heading, near)
        last = int(np.argmin(ok)) if not ok.all() else len(ok)
        self.z_grid, self.q_down = self.z_grid[: max(last, 2)], q[: max(last, 2)]
        self.T_down = _duration(self.q_down[self.z_grid >= tgt[2] - 1e-9], self.vlim, 0.8)

    def _q_at_z(self, z: float) -> np.ndarray:
        return _interp(-self.z_grid, self.q_down, -z)

    def _goto(self, phase: str, t: float) -> None:
        self.phase = phase
        self.t_phase = t

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        tau = t - self.t_phase
        cols = self.cols
        if self.phase == "unload":
            f = sim.sensed(self.leg)
            # admittance: the reference rises with the remaining load, which unloads a leg the
            # servos hold stiffly (near-stretched) faster than the torque feedforward can
            self.dz_unload = min(0.05, self.dz_unload + self.k_unload * max(f, 0.0) * sim.tick)
            lifted = _interp(self.z_grid_unload, self.q_unload, self.dz_unload)
            self.dq_unload = lifted - self.q_lift[0]
            self.ref[cols] = self.q_lift[0] + self.offset + self.dq_unload
            if f < self.unload[0] or tau >= self.unload[1]:
                sim.event(f"leg {self.leg} unloaded to {f:.0f} N in {tau:.2f} s")
                self._goto("lift", t)
                tau = 0.0
        if self.phase == "lift":
            s = min_jerk(tau / self.T_lift)
            self.ref[cols] = _interp(self.u_lift, self.q_lift, s) + (1.0 - s) * (
                self.offset + self.dq_unload
            )
            if tau >= self.T_lift:
                sim.loads.unload.discard(self.leg)
                self._goto("pause" if self.pause > 0 else "swing", t)
                if self.on_apex is not None and self.pause <= 0:
                    self.on_apex(self.leg)
        elif self.phase == "pause":
            if tau >= self.pause:
                if self.on_apex is not None:
                    self.on_apex(self.leg)
                self._goto("swing", t)
        elif self.phase == "swing":
            if self.T_swing > 0:
                s = min_jerk(tau / self.T_swing)
                self.ref[cols] = _interp(self.u_swing, self.q_swing, s)
            if tau >= self.T_swing:
                self._plan_descent(sim)
                self.ref_swing_end = self.ref[cols].copy()
                self._goto("descend", t)
        elif self.phase == "descend":
            s = min_jerk(tau / self.T_down)
            self.z = self.zc + s * (self.tgt[2] - self.zc)
            q = self._q_at_z(self.z)
            # blend out the difference between the swing's and the re-planned descent's start
            self.ref[cols] = q + (1.0 - s) * (self.ref_swing_end - self.q_down[0])
            if sim.sensed(self.leg) > self.touch_force:
                self._touch(sim, t)
            elif tau >= self.T_down:
                self._goto("probe", t)
        elif self.phase == "load" and self.unload is not None:
            # the weight-distribution controller loads the foot (force feedback); the
            # reference follows the foot down as the ground compresses (no position preload),
            # until the foot carries load_fraction of its desired force
            self.z = max(
                float(self.z_grid[-1]), min(self.z, float(sim.measure().feet[self.leg, 2]))
            )
            self.ref[cols] = self._q_at_z(self.z)
            f = sim.sensed(self.leg)
            loads = sim.loads
            want = float(loads.desired[self.leg, 2]) if self.leg in loads.support else math.inf
            if f >= self.load_fraction * want or tau >= self.unload[1]:
                sim.event(f"leg {self.leg} loaded: {f:.0f} N")
                self._goto("settle", t)
        elif self.phase in ("probe", "load"):
            speed = 0.04 if self.phase == "probe" else 0.03
            self.z -= speed * sim.tick
            if self.z <= self.z_grid[-1]:
                self.z = float(self.z_grid[-1])
                if self.phase == "probe":
                    self.no_ground = True
                    return None
                self._goto("settle", t)
            q = self._q_at_z(self.z)
            if self.phase == "load" and self.q_splay is not None:
                w = min(1.0, (self.z_touch - self.z) / 0.02)
                q = (1.0 - w) * q + w * _interp(-self.z_grid, self.q_splay, -self.z)
            self.ref[cols] = q
            f = sim.sensed(self.leg)
            if self.phase == "probe" and f > self.touch_force:
                self._touch(sim, t)
            elif self.phase == "load" and (f >= self.f_load or self.z <= self.z_touch - 0.06):
                sim.event(f"leg {self.leg} loaded: {f:.0f} N")
                self._goto("settle", t)
        elif self.phase == "settle" and tau >= self.settle:
            return None
        return self.ref

    def _touch(self, sim: Simulator, t: float) -> None:
        m = sim.measure()
        self.z_touch = self.z
        legs = [i for i in range(6) if i == self.leg or m.sensed[i] > self.touch_force]
        f = desired_loads(sim.weight, m.feet[legs, :2], m.com[:2], hip_levers(sim, m, legs))
        share = sim.weight / len(legs) if f is None else float(f[legs.index(self.leg)])
        self.f_load = self.load_fraction * max(share, 2.0 * self.touch_force)
        # press the loaded foot outward by the stance preload (friction holds it in place)
        self.q_splay = None
        radial = self.tgt[:2] - m.base.translation[:2]
        if self.splay > 0 and np.linalg.norm(radial) > 1e-6:
            off = np.r_[self.splay * radial / np.linalg.norm(radial), 0.0]
            pts = (
                np.column_stack(
                    [
                        np.full_like(self.z_grid, self.tgt[0]),
                        np.full_like(self.z_grid, self.tgt[1]),
                        self.z_grid,
                    ]
                )
                + off
            )
            q, _, ok = leg_ik(
                sim, self.leg, self.chassis_descent, pts, self.heading, self.ref[self.cols]
            )
            if ok.all():
                self.q_splay = q
        sim.event(
            f"leg {self.leg} touch-down at z = {m.feet[self.leg, 2]:.3f} m "
            f"(target {self.tgt[2]:.3f} m)"
        )
        self._goto("load", t)

    def finish(self, sim: Simulator) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        if getattr(self, "no_ground", False):
            return (
                Status.TRACKING_ERROR,
                f"leg {self.leg} found no ground within {self.search:.2f} m below the target "
                f"{np.round(self.tgt, 3).tolist()} m",
            )
        return None


# ----------------------------------------------------------------------------- Shift / twist


class ShiftController(Controller):
    """Move the chassis by ``delta`` [m] (world) and turn it by ``dyaw`` [rad] about its centre.

    Every foot on the ground (in the weight distribution's contact set, or sensing more than
    ``touch_force``) stays fixed there (IK of each such leg along a minimum-jerk chassis path,
    with ``IK(T C0, p) = IK(C0, T^-1 p)`` for the world transform ``T``); lifted legs ride
    along unchanged.
    """

    def __init__(self, delta: np.ndarray, dyaw: float, settle: float, touch_force: float) -> None:
        super().__init__()
        self.delta = np.asarray(delta, dtype=float)
        self.dyaw = float(dyaw)
        self.settle = settle
        self.touch_force = touch_force
        self.expected_delta = self.delta.copy()
        self.expected_dyaw = self.dyaw

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        c0 = m.base.translation.copy()
        # the feet on the ground: the weight distribution's contact set (a lightly loaded foot
        # below touch_force is still on the ground and must stay put), or the force sensors
        on = sim.loads.contact if sim.limits.load_distribution else np.zeros(6, dtype=bool)
        self.legs = [i for i in range(6) if on[i] or m.sensed[i] > self.touch_force]
        self.ref = sim.q_ref.copy()
        n = 25
        self.u = np.linspace(0.0, 1.0, n)
        self.paths = {}
        allq = []
        for leg in self.legs:
            p = m.feet[leg]
            rows = []
            for s in self.u:
                # IK(T(s) C0, p) = IK(C0, T(s)^-1 p) for T a yaw about c0 plus a translation
                local = c0 + rot_z(-self.dyaw * s) @ (p - c0 - self.delta * s)
                rows.append(local)
            pts = np.array(rows)
            near = self.ref[sim.servos.leg_slices[leg]]
            # sample by sample, each wrist solution next to the previous one (a batch against
            # the start alone flips the wrist by pi where the other solution gets closer)
            out = []
            for k, s in enumerate(self.u):
                o = leg_ik(sim, leg, m.base, pts[k : k + 1], m.headings[leg] - self.dyaw * s, near)
                out.append(o)
                if o[2][0]:
                    near = o[0][0]
            q = np.concatenate([o[0] for o in out])
            miss = np.concatenate([o[1] for o in out])
            ok = np.concatenate([o[2] for o in out])
            if not ok.all():
                k = int(np.argmin(ok))
                return (
                    f"chassis shift by {np.round(self.delta, 3).tolist()} m, yaw "
                    f"{math.degrees(self.dyaw):.1f} deg: leg {leg} cannot keep its foot at "
                    f"{np.round(p, 3).tolist()} m beyond {100 * self.u[k]:.0f} % of the path "
                    f"(miss {miss[k]:.3f} m)"
                )
            cols = sim.servos.leg_slices[leg]
            self.paths[leg] = (cols, q + _offset(self.ref[cols], q[0]))
            allq.append(q)
        vl = np.concatenate([sim.servos.vlim[sim.servos.leg_slices[leg]] for leg in self.legs])
        self.T = _duration(np.concatenate(allq, axis=1), vl, 1.0) if allq else 1.0
        self.nominal_duration = self.T + self.settle
        return None

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        if t > self.nominal_duration + 1e-9:
            return None
        s = min_jerk(t / self.T)
        for cols, q in self.paths.values():
            self.ref[cols] = _interp(self.u, q, s)
        return self.ref


# ----------------------------------------------------------------------------- Roll / Rotate


@dataclass
class _Profile:
    """Trapezoidal speed profile of a path parameter ``s`` in [0, 1]."""

    sdot: float
    sddot: float

    def __post_init__(self) -> None:
        t_acc = self.sdot / self.sddot
        if self.sddot * t_acc * t_acc >= 1.0:  # triangle
            t_acc = math.sqrt(1.0 / self.sddot)
            self.sdot = self.sddot * t_acc
        self.t_acc = t_acc
        self.T = 2.0 * t_acc + (1.0 - self.sddot * t_acc * t_acc) / self.sdot

    def at(self, t: float) -> tuple[float, float]:
        """``(s, ds/dt)`` at time ``t`` [s]."""
        a, v, ta, T = self.sddot, self.sdot, self.t_acc, self.T
        if t <= 0.0:
            return 0.0, 0.0
        if t < ta:
            return 0.5 * a * t * t, a * t
        if t < T - ta:
            return 0.5 * a * ta * ta + v * (t - ta), v
        if t < T:
            r = T - t
            return 1.0 - 0.5 * a * r * r, a * r
        return 1.0, 0.0


class _Stops:
    """Trapezoidal speed profiles of ``s`` from stop to stop: ``0 = s_0 < s_1 < ... < 1``.

    The roll comes to rest (zero speed, limited deceleration) at every stop, so pausing it
    there for a leg that goes up or down does not jerk the robot.
    """

    def __init__(self, stops: list[float], sdot: float, sddot: float) -> None:
        self.knots = [0.0, *sorted({s for s in stops if 1e-6 < s < 1.0 - 1e-6}), 1.0]
        self.parts = []
        self.t0 = [0.0]
        for a, b in zip(self.knots[:-1], self.knots[1:], strict=True):
            prof = _Profile(sdot / (b - a), sddot / (b - a))
            self.parts.append(prof)
            self.t0.append(self.t0[-1] + prof.T)
        self.T = self.t0[-1]

    def at(self, t: float) -> tuple[float, float]:
        """``(s, ds/dt)`` at time ``t`` [s]."""
        if t >= self.T:
            return 1.0, 0.0
        k = max(0, int(np.searchsorted(self.t0, t, side="right")) - 1)
        a, b = self.knots[k], self.knots[k + 1]
        u, udot = self.parts[k].at(t - self.t0[k])
        return a + (b - a) * u, (b - a) * udot


class RollController(Controller):
    """Roll (and/or turn) on the wheels with active compliance.

    The chassis twist is ``distance * (cos h, sin h)`` plus ``dyaw`` spread over a path parameter
    ``s`` in [0, 1] with a trapezoidal profile (foot speeds at most ``max_speed``). Each wheel is
    steered along its own velocity ``d u + dyaw z x r_i`` (tangent to the circle for a rotation in
    place) by the wrist IK, and spun at ``|v_i| / r_w`` (the *nominal* radius) by its servo.
    Phases: *steer* the wheels in place (feet fixed), *roll*, *settle* (wheels locked again).

    The leg IK runs at ``1 / (ik_every * tick)`` (10 Hz) from the measured chassis x, y and yaw
    (predicted one update ahead), so the legs never fight the wheels for the chassis position.
    With ``active_compliance`` the IK uses a *level* chassis at ``h_nom`` above the mean measured
    height of the stance feet (the chassis stays level and at its height whatever the terrain;
    the height follows through a critically damped filter of natural frequency ``z_omega``
    rad/s, so it rises smoothly when a foot touches down on a ledge); each loaded
    foot is horizontally compliant -- its target is where its wheel actually rolls, pulled back
    by ``pull`` (30 % per update) toward its place ``p_i`` in the hexagon -- and the *wheel*
    tracks that place: it is steered and spun for the velocity
    ``v_i = v_ff,i + k_track (p_i - x_i)`` (the error less ``track_deadband``, at most
    ``max_track_error`` m, the steering change at most ``max_track_steer`` rad, faded in with
    speed, and no tracking for a wheel lagging its reference by ``max_track_lag`` rad: blocked
    or skidding; only the
    stance's deformation is tracked, not its rigid drift, which is the chassis' own), so wheels
    rolling at slightly different speeds (radius errors, slopes, bumps) neither deform the
    stance nor, roll after roll, build internal forces
    between the legs (measured on the base-camp terrain: without the wheel term the feet drift
    ~3 cm per 4 m roll and the largest torque ratio creeps from 0.30 to 0.86 in six rolls; with
    it the ratio stays at 0.30-0.31). Consecutive rolls keep the shape the first one started
    with (``Simulator.roll_shape``; any other command clears it), so the deadband does not let
    the stance creep roll after roll. Its height
    target is its measured height plus an admittance offset ``dz_i`` that balances the loads::

        d(dz_i)/dt = k_a (F_i - F_des_i),  F_des = argmin |F|^2 s.t. sum F = m g,
                                                   sum F (p_i - com)_xy = 0

    (``F_i`` the sensed normal force; a wheel that lost the ground over a dip is pushed down until
    it carries its share). With the weight-distribution controller (``unload`` given) that
    controller sets the loads of the feet on the ground and the admittance only pushes a stance
    foot that lost the ground down (``F_des = 1.5 touch_force``) and lets a foot being unloaded
    up (``F_des = 0``). Without compliance the legs are rigid in the chassis frame.

    Scheduled legs are lifted by their event's ``height`` (default 0.3 m; minimum-jerk over
    max(1.5 s, height / 0.25 m/s)) and put down at 8 cm/s until the force sensor detects the
    ground; the roll waits while a leg goes straight up or down, as the paper's lifts do, and,
    with the weight-distribution controller, while the weight is shifted off a leg before it is
    lifted. The speed profile comes to rest at every scheduled event (a trapezoid from stop to
    stop, :class:`_Stops`), so the roll never stops dead for a leg, and while it is at rest the
    legs hold the chassis where it stopped instead of following its measured position.
    """

    max_speed = 0.25
    z_omega = 1.5
    max_accel = 0.1
    ik_every = 10
    k_admit = 2.0e-5
    pull = 0.3
    k_track = 0.5
    max_track_steer = 0.2
    max_track_error = 0.05
    track_deadband = 0.005
    max_track_lag = 0.05
    lift_height = 0.3

    def __init__(
        self,
        distance: float,
        heading: float,
        dyaw: float,
        settle: float,
        touch_force: float,
        compliance: bool = True,
        schedule: tuple = (),
        initially_lifted: tuple[int, ...] = (),
        unload: tuple[float, float] | None = None,
    ) -> None:
        super().__init__()
        self.unload = unload
        self.d = float(distance)
        self.h = float(heading)
        self.dyaw = float(dyaw)
        self.settle = settle
        self.touch_force = touch_force
        self.compliance = bool(compliance)
        self.schedule = list(schedule)
        self.lifted0 = set(initially_lifted)
        self.expected_delta = np.array([self.d * math.cos(self.h), self.d * math.sin(self.h), 0.0])
        self.expected_dyaw = self.dyaw
        self.u = np.array([math.cos(self.h), math.sin(self.h), 0.0])

    # foot velocity per unit s, world frame, for a foot at horizontal offset r from the centre
    def _foot_rate(self, r: np.ndarray) -> np.ndarray:
        return self.d * self.u + self.dyaw * np.column_stack([-r[:, 1], r[:, 0], np.zeros(len(r))])

    def start(self, sim: Simulator) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        m = sim.measure()
        self.c0 = m.base.translation.copy()
        yaw0 = float(m.rpy[2])
        self.rel = (m.feet - self.c0) @ rot_z(yaw0)  # foot offsets in the level chassis frame
        # consecutive rolls keep the shape the first one started with (no slow creep of the
        # stance, a few mm per roll within the tracking deadband, over many rolls)
        shape = sim.roll_shape
        if (
            shape is not None
            and not self.lifted0
            and np.max(np.linalg.norm(shape[:, :2] - self.rel[:, :2], axis=1)) < 0.1
        ):
            self.rel[:, :2] = shape[:, :2]
        sim.roll_shape = None if self.lifted0 else self.rel.copy()
        self.lifted = set(self.lifted0)
        self.contact = [i for i in range(6) if i not in self.lifted]
        zc = m.feet[self.contact, 2] if self.contact else m.feet[:, 2]
        self.h_nom = float(self.c0[2] - np.mean(zc))
        self.z_cmd = float(self.c0[2])
        self.z_rate = 0.0
        self.rel3 = np.array([m.base.actInv(p) for p in m.feet])
        rates = self._foot_rate(m.feet[:, :2] - self.c0[:2])
        length = float(max(np.max(np.linalg.norm(rates, axis=1)), abs(self.d), 1e-9))
        stops = [e.at / self.d for e in self.schedule] if abs(self.d) > 1e-9 else []
        self.profile = _Stops(stops, self.max_speed / length, self.max_accel / length)
        self.ref = sim.q_ref.copy()
        # steering targets
        self.heading = np.array(m.headings, dtype=float)
        for i in range(6):
            if np.linalg.norm(rates[i, :2]) > 1e-6:
                self.heading[i] = math.atan2(rates[i, 1], rates[i, 0])
        self.err = sim.steering_error
        self.offset = np.zeros((6, 6))
        self.q_from = np.zeros((6, 6))
        self.q_to = np.zeros((6, 6))
        for i in range(6):
            cols = sim.servos.leg_slices[i]
            near = self.ref[cols]
            q_now, _, ok0 = leg_ik(sim, i, m.base, m.feet[i], m.headings[i], near)
            q_st, miss, ok = leg_ik(sim, i, m.base, m.feet[i], self.heading[i] + self.err[i], near)
            if not ok[0]:
                return f"leg {i} cannot steer its wheel to {math.degrees(self.heading[i]):.1f} deg"
            self.offset[i] = _offset(self.ref[cols], q_now[0]) if ok0[0] else np.zeros(6)
            self.q_from[i] = self.ref[cols]
            # the steering moves the wrist only: keep the loaded shoulder/knee references
            self.q_to[i] = q_st[0] + self.offset[i]
            self.q_to[i, :3] = self.ref[cols][:3]
        wrist = np.concatenate([(self.q_to[i] - self.q_from[i])[3:] for i in range(6)])
        vl = np.concatenate([sim.servos.vlim[sim.servos.leg_slices[i]][3:] for i in range(6)])
        big = np.max(np.abs(wrist) / (_SPEED_FRACTION * vl))
        self.T_steer = 0.0 if np.max(np.abs(wrist)) < 1e-3 else max(0.5, 1.875 * big)
        self.theta = self.ref[sim.servos.wheel].copy()
        self.spin = np.zeros(6)
        self.spin_track = np.zeros(6)
        self.dz = np.zeros(6)
        self.events = list(self.schedule)
        self.lift_h: dict[int, float] = {}
        self.unloading: dict[int, float] = {}  # legs being unloaded before a lift: start time
        self.hold: tuple[np.ndarray, float] | None = None  # chassis xy, yaw held at rest
        self.paused = 0.0  # time [s] the roll waited for legs going straight up or down
        # lifted legs: (mode, t0, z relative to the chassis at t0); modes hold / up / down
        self.lift_state: dict[int, tuple[str, float, float]] = {
            i: ("hold", 0.0, float(m.feet[i, 2] - self.c0[2])) for i in self.lifted
        }
        self.ik_prev = self.ref.copy()
        self.ik_next = self.ref.copy()
        self.k_tick = 0
        waits = sum(
            max(1.5, (e.height or self.lift_height) / 0.25) if e.action == "lift" else 4.0
            for e in self.schedule
        )
        if self.unload is not None:
            waits += self.unload[1] * sum(e.action == "lift" for e in self.schedule)
        self.nominal_duration = self.T_steer + self.profile.T + self.settle + 1.0 + waits
        return None

    # -- the compliance / steering IK -------------------------------------------------------
    def _ik_update(self, sim: Simulator, t_roll: float, sdot: float) -> None:
        m = sim.measure()
        ahead = self.ik_every * sim.tick
        if sdot > 0.0 or self.hold is None:
            yaw = float(m.rpy[2]) + self.dyaw * sdot * ahead
            xy = m.base.translation[:2] + self.d * sdot * ahead * self.u[:2]
            # at rest (waiting for a leg, or done) the chassis is held where it stopped
            self.hold = None if sdot > 0.0 else (xy.copy(), yaw)
        else:
            xy, yaw = self.hold
        contact = [i for i in range(6) if i not in self.lifted]
        if self.compliance:
            zf = m.feet[contact, 2] if contact else m.feet[:, 2]
            z_goal = float(np.mean(zf)) + self.h_nom
            # the chassis height follows the feet through a critically damped second-order
            # filter (natural frequency z_omega), so a foot touching down on a ledge or lifted
            # off a lower ground does not jerk the chassis up: the height's rate and
            # acceleration stay continuous and small (a first-order filter would start moving
            # at full rate at once)
            w = self.z_omega
            acc = w * w * (z_goal - self.z_cmd) - 2.0 * w * self.z_rate
            self.z_rate += acc * ahead
            self.z_cmd += self.z_rate * ahead
            z = self.z_cmd
            chassis = pin.SE3(rot_z(yaw), np.array([xy[0], xy[1], z]))
            self._admittance(sim, m, contact, ahead)
        else:
            chassis = pin.SE3(m.base)
        rz = rot_z(yaw)
        rates = self._foot_rate(m.feet[:, :2] - m.base.translation[:2])
        ref = self.ref.copy()
        track = self._track(m, chassis, rz, rates, sdot, ahead) if self.compliance else None
        if track is None:
            track = np.zeros((6, 3))  # wheel-tracking velocity [m/s], world frame
        for i in range(6):
            if self.compliance:
                tgt = chassis.translation + rz @ np.array([self.rel[i, 0], self.rel[i, 1], 0.0])
            if np.linalg.norm(rates[i, :2]) * sdot > 1e-4 and i not in self.lifted:
                v_ff = rates[i, :2] * sdot
                v = v_ff + track[i, :2]
                dev = wrap_angle(math.atan2(v[1], v[0]) - math.atan2(v_ff[1], v_ff[0]))
                # steering corrections fade in with speed (a slow wheel would turn far)
                cap = self.max_track_steer * min(1.0, float(np.linalg.norm(v_ff)) / self.max_speed)
                dev = float(np.clip(dev, -cap, cap))
                self.heading[i] = math.atan2(v_ff[1], v_ff[0]) + dev
            if self.compliance:
                if i in self.lifted:
                    tgt[2] = self._lifted_z(sim, m, i, t_roll, chassis.translation[2])
                else:
                    # horizontally compliant: follow the wheel where it actually rolls, pulled
                    # softly back to its place in the hexagon (no fight between the legs
                    # when wheels roll at slightly different speeds, on slopes or over bumps)
                    rolled = m.feet[i, :2] + (rates[i, :2] * sdot + track[i, :2]) * ahead
                    tgt[:2] = rolled + self.pull * (tgt[:2] - rolled)
                    tgt[2] = m.feet[i, 2] + self.dz[i]
            else:
                tgt = chassis.act(self.rel3[i])
                if i in self.lifted:
                    tgt[2] = self._lifted_z(sim, m, i, t_roll, chassis.translation[2])
            cols = sim.servos.leg_slices[i]
            q, _, ok = leg_ik(
                sim,
                i,
                chassis,
                tgt,
                self.heading[i] + self.err[i],
                self.ik_next[cols],
                max_jump=0.5,
            )
            if ok[0]:
                ref[sim.servos.leg_slices[i]] = q[0] + (
                    self.offset[i] if i not in self.lifted else 0
                )
            else:
                sim.event(f"leg {i}: compliance target out of reach, holding")
        self.ik_prev = self.ref.copy()
        self.ik_next = ref
        # wheel spin per unit ds/dt: omega_i = -v_i . (a_i x d_i) / r_w, with d_i the direction
        # from the axle to the ground contact in the wheel plane and v_i the foot velocity along
        # the ground (the rim point at r d moves at omega r a x d relative to the axle; rolling
        # without slip cancels v_i). The ground normal is the robot's local-map estimate.
        a = m.axles
        n = sim.ground_normals()
        dn = -(n - np.sum(n * a, axis=1, keepdims=True) * a)
        dn /= np.maximum(np.linalg.norm(dn, axis=1, keepdims=True), 1e-9)
        rates = rates.copy()
        rates[:, 2] = -(n[:, 0] * rates[:, 0] + n[:, 1] * rates[:, 1]) / n[:, 2]
        axd = np.column_stack(
            [
                a[:, 1] * dn[:, 2] - a[:, 2] * dn[:, 1],
                a[:, 2] * dn[:, 0] - a[:, 0] * dn[:, 2],
                a[:, 0] * dn[:, 1] - a[:, 1] * dn[:, 0],
            ]
        )
        self.spin = -np.sum(rates * axd, axis=1) / sim.wheel_radius
        track[:, 2] = -(n[:, 0] * track[:, 0] + n[:, 1] * track[:, 1]) / n[:, 2]
        self.spin_track = -np.sum(track * axd, axis=1) / sim.wheel_radius

    def _track(
        self,
        m: Measurement,
        chassis: pin.SE3,
        rz: np.ndarray,
        rates: np.ndarray,
        sdot: float,
        ahead: float,
    ) -> np.ndarray | None:
        """Wheel-tracking velocities ``(6, 3)`` [m/s] (None: fewer than three wheels rolling).

        ``k_track`` times the *deformation* of the rolling stance: the place errors less their
        rigid-body part (a translation and a turn about the centroid, the chassis' own drift:
        the wheels must not push the chassis, only keep the hexagon), less ``track_deadband``,
        at most ``max_track_error``.
        """
        rolling = [
            i
            for i in range(6)
            if i not in self.lifted and np.linalg.norm(rates[i, :2]) * sdot > 1e-4
        ]
        if len(rolling) < 3:
            return None
        idx = np.array(rolling)
        place = chassis.translation[:2] + (rz[:2, :2] @ self.rel[idx, :2].T).T
        err = place - (m.feet[idx, :2] + rates[idx, :2] * sdot * ahead)
        r = place - place.mean(axis=0)
        err = err - err.mean(axis=0)
        w = float(np.sum(r[:, 0] * err[:, 1] - r[:, 1] * err[:, 0]) / max(np.sum(r * r), 1e-9))
        err = err - w * np.column_stack([-r[:, 1], r[:, 0]])
        norm = np.maximum(np.linalg.norm(err, axis=1, keepdims=True), 1e-9)
        err *= np.clip(norm - self.track_deadband, 0.0, self.max_track_error) / norm
        track = np.zeros((6, 3))
        track[idx, :2] = self.k_track * err
        return track

    def _admittance(self, sim: Simulator, m: Measurement, contact: list[int], dt: float) -> None:
        if self.unload is not None:
            # the weight-distribution controller sets the loads of the feet on the ground; a
            # stance foot that lost the ground (a dip) is pushed down until it touches again
            lost = [i for i in contact if not sim.loads.contact[i] and i not in self.unloading]
            f = m.sensed[lost]
            push = self.k_admit * (f - 1.5 * self.touch_force) * dt
            self.dz[lost] = np.clip(self.dz[lost] + push, -0.1, 0.1)
            # a foot being unloaded before a lift rises with its remaining load (a leg the
            # servos hold stiffly sheds its load faster so)
            up = [i for i in contact if i in self.unloading]
            rise = self.k_admit * np.maximum(m.sensed[up], 0.0) * dt
            self.dz[up] = np.clip(self.dz[up] + rise, -0.1, 0.1)
            return
        f_des = desired_loads(
            sim.weight, m.feet[contact, :2], m.com[:2], hip_levers(sim, m, contact)
        )
        if f_des is None:
            return
        f_des = np.maximum(f_des, 100.0)
        f = m.sensed[contact]
        self.dz[contact] = np.clip(self.dz[contact] + self.k_admit * (f - f_des) * dt, -0.1, 0.1)

    def _lifted_z(self, sim: Simulator, m: Measurement, i: int, t: float, zc: float) -> float:
        """World height target of lifted leg ``i`` for a chassis at height ``zc``."""
        mode, t0, zr = self.lift_state[i]
        if mode == "hold":
            return zc + zr
        if mode == "up":
            h = self.lift_h.get(i, self.lift_height)
            rise = max(1.5, h / 0.25)
            if t - t0 >= rise:
                self.lift_state[i] = ("hold", t, zr + h)
                sim.loads.unload.discard(i)
            return zc + zr + h * min_jerk((t - t0) / rise)
        z = zc + zr - 0.08 * (t - t0)
        if m.sensed[i] > self.touch_force:
            sim.event(f"leg {i} touch-down while rolling at z = {m.feet[i, 2]:.3f} m")
            self.lifted.discard(i)
            del self.lift_state[i]
            # press 5 mm to load it (without the weight-distribution controller, which loads it)
            self.dz[i] = -0.005 if self.unload is None else 0.0
            self.rel3[i] = m.base.actInv(m.feet[i])
        elif t - t0 > (0.6 + self.lift_h.get(i, self.lift_height)) / 0.08:
            self.no_ground = i
        return z

    def _events(self, sim: Simulator, s: float, t: float) -> None:
        while self.events and self.events[0].at <= s * self.d + 1e-9:
            e = self.events.pop(0)
            m = sim.measure()
            zr = float(m.feet[e.leg, 2] - m.base.translation[2])
            if e.action == "lift":
                if getattr(e, "height", None) is not None:
                    self.lift_h[e.leg] = float(e.height)
                sim.event(f"lift leg {e.leg} at {e.at:.2f} m")
                if self.unload is not None and m.sensed[e.leg] > self.unload[0]:
                    # shift the weight off the foot first (the leg stays a stance leg)
                    sim.loads.unload.add(e.leg)
                    self.unloading[e.leg] = t
                else:
                    self.lifted.add(e.leg)
                    self.lift_state[e.leg] = ("up", t, zr)
            else:
                self.lift_state[e.leg] = ("down", t, zr)
                sim.event(f"put down leg {e.leg} at {e.at:.2f} m")

    def _unloaded(self, sim: Simulator, t: float) -> None:
        """Lift the legs whose weight shift is over (sensed force low, or waited long enough)."""
        m = sim.measure()
        for i, t0 in list(self.unloading.items()):
            if m.sensed[i] < self.unload[0] or t - t0 >= self.unload[1]:
                del self.unloading[i]
                sim.event(f"leg {i} unloaded to {m.sensed[i]:.0f} N in {t - t0:.2f} s")
                self.lifted.add(i)
                # the lift starts where the unloading admittance left the foot's reference
                zr = float(m.feet[i, 2] + max(self.dz[i], 0.0) - m.base.translation[2])
                self.lift_state[i] = ("up", t, zr)
                self.dz[i] = 0.0

    def update(self, sim: Simulator, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        if getattr(self, "no_ground", None) is not None:
            return None
        if t < self.T_steer:
            s = min_jerk(t / self.T_steer)
            for i in range(6):
                self.ref[sim.servos.leg_slices[i]] = (1 - s) * self.q_from[i] + s * self.q_to[i]
            self.ik_next = self.ref.copy()
            return self.ref
        # the roll waits while a leg is unloaded, goes straight up or down (the paper's lifts)
        clock = t - self.T_steer  # lifts and put-downs are timed on the unpaused clock
        if self.unloading:
            self._unloaded(sim, clock)
        moving = bool(self.unloading) or any(
            v[0] in ("up", "down") for v in self.lift_state.values()
        )
        if moving and self.k_tick > 0:
            self.paused += sim.tick
        tr = t - self.T_steer - self.paused
        if tr > self.profile.T + self.settle + 1e-9 and not self._pending():
            return None
        s, sdot = self.profile.at(tr)
        if moving:
            sdot = 0.0
        self._events(sim, s, clock)
        if self.k_tick % self.ik_every == 0:
            self._ik_update(sim, clock, sdot)
        w = (self.k_tick % self.ik_every + 1) / self.ik_every
        self.ref = (1.0 - w) * self.ik_prev + w * self.ik_next
        self.k_tick += 1
        if sdot > 0.0:
            # every wheel spins at its ground speed, lifted ones too: a wheel leaves the ground
            # and touches down again rolling, without skidding
            # anti-windup: a wheel that does not follow (blocked, skidding) gets no tracking
            lag = self.theta - sim.q[7:][sim.servos.wheel]
            follow = (np.abs(lag) < self.max_track_lag) | (lag * self.spin_track < 0.0)
            self.theta += sim.tick * (sdot * self.spin + np.where(follow, self.spin_track, 0.0))
        self.ref[sim.servos.wheel] = self.theta
        return self.ref

    def _pending(self) -> bool:
        return bool(self.unloading) or any(v[0] == "down" for v in self.lift_state.values())

    def finish(self, sim: Simulator) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        leg = getattr(self, "no_ground", None)
        if leg is not None:
            return (Status.TRACKING_ERROR, f"leg {leg} found no ground within 0.6 m while rolling")
        return None


def support_polygon(points_xy: np.ndarray) -> np.ndarray:
    """Convex hull ``(m, 2)`` of the contact points (fewer than 3: the points themselves)."""
    if len(points_xy) < 3:
        return np.asarray(points_xy, dtype=float).reshape(-1, 2)
    return convex_hull(points_xy)


# ----------------------------------------------------------------------------- weight distribution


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
    sensor reads, its correction fading out once the foot is off the ground, until the
    controller clears the mark with the leg up: the feedforward does not push the foot down
    again while the lift starts.

    Args:
        sim: the simulator (its model, servos, sensors).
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
        result: the last :class:`~athlete_opt.stability.forces.ForceResult` (or None).
    """

    update_period = 0.02
    corr_cap = 1.0

    def __init__(
        self,
        sim: Simulator,
        rate: float,
        gain: float,
        filter_time: float,
        mu: float,
        min_normal: float,
        touch_force: float,
        release_force: float,
    ) -> None:
        self.sim = sim
        self.model = sim._model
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
        self.lim = sim.servos.limit[self.cols]  # (6, 6)
        self.w2 = 1.0 / self.lim**2  # LS weights
        self.fids = list(sim._foot_fids)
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
        self.result = None
        self._age = 1 << 30
        self._tick = -1
        self._projected: list[int] = []

    def prime(self, contacts: np.ndarray, normals: np.ndarray) -> None:
        """Start from the best distribution of the current configuration on ``contacts``.

        Used when the robot is placed in a stance (:meth:`Simulator.reset`): the feet of the
        stance count as on the ground (ground ``normals`` ``(6, 3)``), and the feedforward
        carries the weight from the start.
        """
        self.reset()
        self.contact = np.asarray(contacts, dtype=bool).copy()
        q = self.sim._q
        self._kinematics(q)
        support = tuple(int(i) for i in np.flatnonzero(self.contact))
        if len(support) >= 3:
            self._solve(q, support, normals)
            self.forces = self.desired.copy()
        self._feedforward()

    def target_normals(self, legs: list[int]) -> np.ndarray | None:
        """Desired normal forces ``(len(legs),)`` [N] of ``legs`` (None without a target)."""
        if not self.support:
            return None
        return self.desired[legs, 2].copy()

    def _kinematics(self, q: np.ndarray) -> None:
        """Foot Jacobians (base ``jb`` and leg ``jl`` columns, ``(6, 3, 6)``), gravity."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        g = pin.computeGeneralizedGravity(m, d, q)
        jac = [pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in self.fids]
        self.jb = np.array([j[:, :6] for j in jac])
        self.jl = np.array([j[:, c] for j, c in zip(jac, self.vcols, strict=True)])
        self.gl = g[self.vcols]

    def _feedforward(self) -> None:
        f = self.forces + self.corr
        tau = self.gl - (self.jl.transpose(0, 2, 1) @ f[:, :, None])[:, :, 0]
        self._clipped = np.any(np.abs(tau) > self.lim, axis=1)
        self.tau_ff[self.cols] = np.clip(tau, -self.lim, self.lim)

    def _wrench_map(self, contact: list[int]) -> np.ndarray:
        """``(6, 3k)``: net wrench on the base of forces on the feet ``contact``."""
        return self.jb[contact].transpose(2, 0, 1).reshape(6, -1)

    def _internal(self, contact: list[int]) -> None:
        """Project the correction on the self-equilibrated forces of the feet in ``contact``."""
        c = self.corr
        c[~self.contact] = 0.0
        if not contact:
            return
        a = self._wrench_map(contact)
        x = c[contact].ravel()
        try:
            x = x - a.T @ np.linalg.solve(a @ a.T, a @ x)
        except np.linalg.LinAlgError:
            x = np.zeros_like(x)
        c[contact] = x.reshape(-1, 3)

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
        q = sim._q
        sensed = sim.contacts.normal_forces + sim.faults.bias
        held = np.zeros(6, dtype=bool)
        held[list(self.unload)] = True  # a leg being unloaded stays a stance leg (target 0)
        self.contact = np.where(
            self.contact, (sensed > self.release_force) | held, sensed > self.touch_force
        )
        contact = [i for i in range(6) if self.contact[i]]
        support = tuple(i for i in contact if i not in self.unload)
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
        f[~self.contact] = 0.0
        for i in self.unload:  # a marked leg off the ground: its correction fades out
            if self.contact[i] and sensed[i] < self.release_force:
                self.corr[i] *= 1.0 - self.gain
                project = True
        if project:
            self._internal(contact)
            self._projected = contact
        if len(contact) >= 3:
            self._correct(contact)
        self._feedforward()

    def _correct(self, contact: list[int]) -> None:
        """Integrate the internal part of the measured force error into the correction.

        The error is read on the big joints (hip yaw, hip pitch, knee pitch), which carry the
        load (the wrist torques also depend on where on the rim the wheel touches). The least
        squares is solved through its Schur complement: with the block-diagonal
        ``M = diag(J_i^q W_i^2 J_i^{qT} + eps)``, ``r_i = J_i^q W_i^2 e_i`` and the net-wrench
        map ``A``, ``d = M^-1 (r - A^T l)`` with ``(A M^-1 A^T) l = A M^-1 r``. Anti-windup:
        a leg whose feedforward is at an effort limit is not integrated, and the correction of
        a foot stays within half its share of the weight.
        """
        jl = self.jl[contact][:, :, :3]  # (k, 3, 3)
        jt = jl.transpose(0, 2, 1)
        cols = self.cols[contact][:, :3]
        e = self.sim._tau_applied[cols] - (
            self.gl[contact][:, :3] - (jt @ self.forces[contact][:, :, None])[:, :, 0]
        )
        jw = jl * self.w2[contact][:, None, :3]
        m = jw @ jt
        m += 1e-3 * np.trace(m, axis1=1, axis2=2)[:, None, None] * np.eye(3)
        try:
            minv = np.linalg.inv(m)  # (k, 3, 3)
            x = (minv @ (jw @ e[:, :, None]))[:, :, 0]  # M^-1 r, (k, 3)
            a = self.jb[contact]  # (k, 3, 6): net wrench = sum_i a_i^T d_i
            am = a.transpose(0, 2, 1) @ minv  # (k, 6, 3)
            sc = np.einsum("kij,kjl->il", am, a)  # A M^-1 A^T (6, 6)
            lam = np.linalg.solve(sc, np.einsum("kij,kj->i", a.transpose(0, 2, 1), x))
            d = x - (minv @ (a @ lam)[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            return
        d[self._clipped[contact]] = 0.0
        c = self.corr
        c[contact] += self.gain * d
        cap = self.corr_cap * self.sim.weight / len(contact)
        norm = np.linalg.norm(c[contact], axis=1)
        big = norm > cap
        if big.any() or self._clipped[contact].any():
            c[contact] *= np.minimum(1.0, cap / np.maximum(norm, 1e-9))[:, None]
            self._internal(contact)
