"""``plan_roll``: joint and wheel trajectories of a :class:`~athlete_opt.commands.Roll`.

Model of the roll (distance ``d`` along the world heading ``h``, yaw change ``dyaw``):

* **chassis**: ``c(s) = c_0 + s (cos h, sin h)`` for ``s`` in ``[0, d]``, yaw ``psi_0 + dyaw s /
  d``, the start roll and pitch kept (level for a nominal stance); its height keeps the start
  hip height above the mean terrain height under the six feet, ``z(s) = z_0 + mean_i
  h(x_i(s)) - mean_i h(x_i(0))``, smoothed by a moving average over ``smooth_window`` [m];
* **feet in contact**: carried rigidly with the chassis in ``(x, y)``, on the terrain in ``z``
  -- raised where the terrain ahead or behind would cut into the wheel, so that the wheel
  rides over a bump touching it (the envelope of the wheel profile over the terrain, along the
  direction of travel, on three lines across the wheel's width; relative to the start, so the
  first sample is the stance's) -- wheels upright and steered along the foot's direction of
  travel; each wheel turns by the 3-D distance its foot point travels divided by the wheel
  radius (the sign from the wheel axis: rolling without slipping);
* **lifted feet** (``schedule`` / ``initially_lifted``): the roll pauses, the foot goes
  straight up by ``lift_height``; while rolling it is carried at ``max(apex, highest terrain
  within a wheel radius + 10 cm of it + lift_height)``; at a ``put_down`` event the roll pauses
  and the foot goes straight down onto the terrain;
* **steer** (first, if needed): with the feet fixed, every wheel turns about its vertical fork
  to the direction of travel (the shorter way: a wheel may roll backwards).

Each phase (steer, roll segments between events, lifts, put-downs) is timed rest to rest with a
minimum-jerk profile, the shortest keeping every joint (and wheel) within ``speed`` x its
velocity limit and the chassis under ``max_chassis_speed``. Verification: reach and joint
limits (``UNREACHABLE``), collisions of the legs and the chassis on every ``path_step`` of the
path (lifted wheels above ``touch_zone`` included; the rolling wheels raised by
``contact_lift``, i.e. no rock face or over-steep slope in their way; ``COLLISION``), and the
contact-force QP of
``athlete_opt.stability`` (if available) for the feet in contact (``TORQUE_LIMIT`` /
``UNSTABLE``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.commands import Roll
from athlete_opt.errors import InvalidInput, Unreachable
from athlete_opt.status import Status
from athlete_opt.trajectory.collision import verify_configurations
from athlete_opt.trajectory.result import RollTrajectory
from athlete_opt.trajectory.shift import MIN_JERK_PEAK, min_jerk

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = ["plan_roll"]


@dataclass
class _Phase:
    kind: str  # "steer", "roll", "lift", "put_down"
    s0: float  # roll distance at the start [m]
    s1: float  # roll distance at the end [m]
    leg: int = -1  # lifting / lowering leg
    contacts: np.ndarray | None = None  # contacts during the phase


class _RollModel:
    """Chassis and feet as functions of the roll distance (see the module docstring)."""

    def __init__(
        self,
        robot: AthleteModel,
        stance: Stance,
        roll: Roll,
        terrain: Terrain,
        lift_height: float,
        smooth_window: float,
        path_step: float,
        max_climb: float = math.radians(55.0),
    ) -> None:
        self.robot, self.stance, self.roll, self.terrain = robot, stance, roll, terrain
        self.max_climb = float(max_climb)
        self.lift_height = lift_height
        self.c0 = np.asarray(stance.chassis.translation, float).copy()
        self.r0 = np.asarray(stance.chassis.rotation, float).copy()
        self.u = np.array([math.cos(roll.heading), math.sin(roll.heading)])
        self.rel = stance.feet[:, :2] - self.c0[None, :2]
        self.wheel_r = robot.leg.wheel_radius
        # chassis height profile on a fine grid
        d = roll.distance
        self.grid = np.linspace(0.0, d, max(2, int(math.ceil(d / path_step)) + 1))
        zf = np.array([self._ground(self.feet_xy(s)) for s in self.grid])  # (n, 6)
        if not np.all(np.isfinite(zf)):
            k, i = np.argwhere(~np.isfinite(zf))[0]
            raise _Off(f"foot {i} reaches unknown or off-map terrain at s = {self.grid[k]:.2f} m")
        heads0 = self.travel_heading(0.0)
        self.ride0 = self.ride(self.feet_xy(0.0), heads0, zf[0])[0]
        mean = zf.mean(axis=1)
        half = max(1, int(round(0.5 * smooth_window / (self.grid[1] - self.grid[0]))))
        pad = np.pad(mean, half, mode="edge")
        kern = np.ones(2 * half + 1) / (2 * half + 1)
        smooth = np.convolve(pad, kern, mode="valid")
        self.z = self.c0[2] + smooth - smooth[0]

    def _ground(self, xy: np.ndarray) -> np.ndarray:
        return np.asarray(self.terrain.height_at(xy, outside="nan"), float)

    def yaw(self, s: float) -> float:
        return self.roll.dyaw * s / self.roll.distance

    def feet_xy(self, s: float) -> np.ndarray:
        a = self.yaw(s)
        r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        return self.c0[None, :2] + s * self.u[None] + self.rel @ r.T

    def chassis(self, s: float) -> pin.SE3:
        a = self.yaw(s)
        rz = np.array(
            [[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1]]
        )
        xy = self.c0[:2] + s * self.u
        z = float(np.interp(s, self.grid, self.z))
        return pin.SE3(rz @ self.r0, np.array([xy[0], xy[1], z]))

    def travel_heading(self, s: float) -> np.ndarray:
        """World yaw [rad] of each foot's direction of travel at ``s``."""
        eps = 1e-4 * max(self.roll.distance, 1.0)
        a, b = max(0.0, s - eps), min(self.roll.distance, s + eps)
        d = self.feet_xy(b) - self.feet_xy(a)
        return np.arctan2(d[:, 1], d[:, 0])

    def ride(
        self, xy: np.ndarray, heading: np.ndarray, ground: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Height an upright wheel must sit above ``ground`` not to cut into the terrain.

        For contact points ``xy`` ``(n, 2)`` rolling along ``heading`` ``(n,)``: ``max_x h(p +
        x d) + sqrt(r^2 - x^2) - r - h(p)`` over the wheel's profile (``|x| <= r`` along the
        heading, on three lines across its width), and the angle [rad] from the vertical of
        the contact that sets it (0 when the wheel sits on the ground under it).

        Returns:
            ``(lift (n,), contact angle (n,))``.
        """
        r = self.wheel_r
        x = np.linspace(-r, r, 21)
        prof = np.sqrt(np.maximum(r * r - x * x, 0.0))
        d = np.stack([np.cos(heading), np.sin(heading)], 1)  # (n, 2)
        side = np.stack([-d[:, 1], d[:, 0]], 1)
        best = np.full(len(xy), -np.inf)
        arg = np.zeros(len(xy))
        for w in (-0.08, 0.0, 0.08):
            pts = xy[:, None] + x[None, :, None] * d[:, None] + w * side[:, None]
            h = self._ground(pts.reshape(-1, 2)).reshape(len(xy), len(x))
            h = np.where(np.isfinite(h), h, -np.inf) + prof[None]
            j = np.argmax(h, axis=1)
            top = h[np.arange(len(xy)), j]
            better = top > best
            best = np.where(better, top, best)
            arg = np.where(better, x[j], arg)
        lift = np.maximum(best - r - ground, 0.0)
        angle = np.where(lift > 1e-3, np.arcsin(np.clip(np.abs(arg) / r, 0.0, 1.0)), 0.0)
        return lift, angle

    def lifted_height(self, xy: np.ndarray, apex: float) -> float:
        """Height of a carried lifted foot over ``xy``: above the terrain under the wheel."""
        r = self.wheel_r + 0.1
        ang = np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)
        ring = xy[None] + r * np.stack([np.cos(ang), np.sin(ang)], 1)
        pts = np.concatenate([xy[None], 0.5 * (ring + xy[None]), ring])
        h = self._ground(pts)
        top = float(np.nanmax(h)) if np.any(np.isfinite(h)) else -np.inf
        return max(apex, top + self.lift_height)


class _Off(Exception):
    pass


class _Blocked(Exception):
    pass


def _wheel_heading(robot: AthleteModel, q: np.ndarray, leg: int) -> float:
    """Current rolling direction (world yaw) of an upright wheel, from its axis."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    axis = data.oMi[robot.joint_id(f"leg{leg}_wheel")].rotation[:, 1]
    d = np.cross(axis, np.array([0.0, 0.0, 1.0]))
    return math.atan2(d[1], d[0])


def plan_roll(
    robot: AthleteModel,
    stance: Stance,
    roll_command: Roll,
    terrain: Terrain,
    *,
    lift_height: float = 0.3,
    speed: float = 0.9,
    max_chassis_speed: float = 0.2,
    path_step: float = 0.02,
    time_step: float = 0.2,
    smooth_window: float = 0.5,
    touch_zone: float = 0.06,
    contact_lift: float | None = 0.05,
    max_climb_angle: float = math.radians(55.0),
    check_stance: bool | None = None,
    stance_samples: int = 3,
) -> RollTrajectory:
    """Joint and wheel trajectories executing ``roll_command`` from ``stance`` on ``terrain``.

    Args:
        robot: the robot.
        stance: the start stance; its contacts must match ``roll_command.initially_lifted``.
        roll_command: the :class:`~athlete_opt.commands.Roll`.
        terrain: the terrain the feet follow.
        lift_height: how far a scheduled lift raises the foot [m].
        speed: fraction of the joint (and wheel) velocity limits used at the peak [-].
        max_chassis_speed: peak chassis speed while rolling [m/s].
        path_step: resolution of the path for IK, timing and collision checks [m].
        time_step: largest time between output samples [s].
        smooth_window: chassis height smoothing window [m].
        touch_zone: a lifted wheel is checked against the terrain only above this height over
            the ground below it [m].
        contact_lift: each wheel in contact is also checked raised by this height [m]: it may
            touch the ground but not run into it (a rock face, or a slope steeper than about
            35 deg for 5 cm); None skips that check.
        max_climb_angle: a wheel in contact rolls over a bump only if the contact that lifts it
            is within this angle [rad] of the vertical (55 deg: about the move planner's
            ``0.4 r`` step); otherwise ``COLLISION`` (lift that leg).
        check_stance: contact-force QP (None or True: check; False: skip).
        stance_samples: QP samples per phase.

    Returns:
        A :class:`~athlete_opt.trajectory.result.RollTrajectory` (``JointMove`` of legs 0-5;
        ``wheel_angles`` ``(N, 6)``; ``distance``, ``phase``, ``contacts``, ``feet``).

    Raises:
        InvalidInput: not a ``Roll``, contacts inconsistent with ``initially_lifted``, or bad
            settings.
    """
    from athlete_opt.trajectory.step import stance_torque_check

    t_start, c_start = time.perf_counter(), time.process_time()
    if not isinstance(roll_command, Roll):
        raise InvalidInput(
            f"roll_command must be a commands.Roll, got {type(roll_command).__name__}"
        )
    if stance.robot is not robot:
        raise InvalidInput("the stance was computed with another robot model")
    for name, val in (
        ("lift_height", lift_height),
        ("path_step", path_step),
        ("time_step", time_step),
    ):
        if not (math.isfinite(val) and val > 0):
            raise InvalidInput(f"{name} must be > 0, got {val}")
    if not 0 < speed <= 1 or max_chassis_speed <= 0:
        raise InvalidInput("speed must be in (0, 1] and max_chassis_speed > 0")
    lifted0 = set(roll_command.initially_lifted)
    for i in range(6):
        if bool(stance.contacts[i]) == (i in lifted0):
            raise InvalidInput(
                f"leg {i} is {'in contact' if stance.contacts[i] else 'lifted'} in the stance but "
                f"the roll says it starts {'lifted' if i in lifted0 else 'in contact'}; make "
                "Roll.initially_lifted match the stance's contacts"
            )
    out = RollTrajectory(
        status=Status.OK, legs=tuple(range(6)), label=roll_command.describe(), robot=robot
    )
    out.start = stance

    def finish(status: Status, message: str) -> RollTrajectory:
        out.status, out.message = status, message
        out.solve_time = time.perf_counter() - t_start
        out.cpu_time = time.process_time() - c_start
        return out

    max_climb = float(max_climb_angle)
    try:
        model = _RollModel(
            robot, stance, roll_command, terrain, lift_height, smooth_window, path_step, max_climb
        )
    except _Off as exc:
        return finish(Status.INFEASIBLE, f"roll: {exc}")

    # ---- phases
    phases: list[_Phase] = []
    contacts = stance.contacts.copy()
    heading0 = model.travel_heading(0.0)
    current = np.array([_wheel_heading(robot, stance.q, i) for i in range(6)])
    steer = np.zeros(6)
    for i in range(6):
        d = (heading0[i] - current[i] + math.pi) % (2 * math.pi) - math.pi
        if abs(d) > math.pi / 2:  # roll backwards instead
            d = d - math.copysign(math.pi, d)
        steer[i] = d
    if np.max(np.abs(steer)) > 1e-3:
        phases.append(_Phase("steer", 0.0, 0.0, contacts=contacts.copy()))
    s_prev = 0.0
    for e in roll_command.schedule:
        if e.at > s_prev + 1e-9:
            phases.append(_Phase("roll", s_prev, e.at, contacts=contacts.copy()))
        if e.action == "lift":
            contacts[e.leg] = False
        phases.append(_Phase(e.action, e.at, e.at, leg=e.leg, contacts=contacts.copy()))
        if e.action == "put_down":
            contacts[e.leg] = True
        s_prev = e.at
    if roll_command.distance > s_prev + 1e-9:
        phases.append(_Phase("roll", s_prev, roll_command.distance, contacts=contacts.copy()))

    # ---- per-phase fine paths
    iq = [robot.q_indices(i) for i in range(6)]
    wq = [robot.wheel_q_index(i) for i in range(6)]
    q = np.array(stance.q, dtype=float)
    feet = stance.feet.copy()
    apex = {i: float(stance.feet[i, 2]) for i in lifted0}
    wheels = np.array([q[j] for j in wq])
    fine_all, fine_meta = [], []
    samples: list[dict] = []
    for ph in phases:
        try:
            fine = _phase_path(robot, model, ph, q, feet, apex, wheels, current, steer, path_step)
        except Unreachable as exc:
            return finish(Status.UNREACHABLE, f"roll ({ph.kind} at s = {ph.s0:.2f} m): {exc}")
        except _Blocked as exc:
            return finish(Status.COLLISION, f"roll: {exc}")
        samples.append(fine)
        q = fine["q"][-1].copy()
        feet = fine["feet"][-1].copy()
        wheels = fine["wheels"][-1].copy()
        fine_all.append(fine["q"])
        fine_meta.append(fine)
        if ph.kind == "steer":
            current = heading0.copy()

    # ---- timing
    vmax = robot.velocity_limit
    joints = np.concatenate([robot.v_indices(i) for i in range(6)])
    t_all, q_all, v_all, s_all, ph_all, c_all, f_all, w_all = [], [], [], [], [], [], [], []
    t_off = 0.0
    nv = robot.model.nv
    for ph, fine in zip(phases, samples, strict=True):
        p = fine["p"]
        qf = fine["q"]
        cols = np.concatenate([iq_i for iq_i in iq])
        dq = np.gradient(qf[:, cols], p, axis=0) if len(p) > 1 else np.zeros((1, len(cols)))
        dw = np.gradient(fine["wheels"], p, axis=0) if len(p) > 1 else np.zeros((1, 6))
        vj = vmax[joints]
        vw = np.array([vmax[robot.wheel_v_index(i)] for i in range(6)])
        tj = np.max(np.abs(dq).max(axis=0) / (speed * vj))
        tw = np.max(np.abs(dw).max(axis=0) / (speed * vw))
        length = ph.s1 - ph.s0
        tc = length / max_chassis_speed
        duration = max(MIN_JERK_PEAK * max(tj, tw, tc), 0.5)
        # output times: every time_step, plus the times of the fine path samples (so that the
        # executed interpolation passes through every fine, checked sample)
        u_tab = np.linspace(0.0, 1.0, 4001)
        s_tab = min_jerk(u_tab)[0]
        u_fine = np.interp(p, s_tab, u_tab)
        n_u = max(3, int(math.ceil(duration / time_step)) + 1)
        uu = np.unique(np.concatenate([np.linspace(0.0, 1.0, n_u), u_fine]))
        keep = np.concatenate([[True], np.diff(uu) * duration > 1e-3])
        uu = uu[keep]
        uu[-1] = 1.0
        tt = uu * duration
        n = len(tt)
        pp, dpdu = min_jerk(uu)
        pdot = dpdu / duration
        qk = np.stack([np.interp(pp, p, qf[:, j]) for j in range(qf.shape[1])], axis=1)
        for k in range(n):  # the base from the exact chassis pose
            s_k = ph.s0 + pp[k] * length
            qk[k, :7] = pin.SE3ToXYZQUAT(model.chassis(s_k))
        vk = np.zeros((n, nv))
        vk[:, joints] = (
            np.stack([np.interp(pp, p, dq[:, j]) for j in range(len(cols))], 1) * pdot[:, None]
        )
        for i in range(6):
            vk[:, robot.wheel_v_index(i)] = np.interp(pp, p, dw[:, i]) * pdot
        if length > 0:
            dz = np.gradient(model.z, model.grid)
            for k in range(n):
                s_k = ph.s0 + pp[k] * length
                rot = pin.XYZQUATToSE3(qk[k, :7]).rotation
                vel = np.array([model.u[0], model.u[1], float(np.interp(s_k, model.grid, dz))])
                vk[k, :3] = rot.T @ vel * length * pdot[k]
                vk[k, 3:6] = (
                    rot.T
                    @ np.array([0.0, 0.0, roll_command.dyaw / roll_command.distance])
                    * length
                    * pdot[k]
                )
        wk = np.stack([np.interp(pp, p, fine["wheels"][:, i]) for i in range(6)], 1)
        fk = np.stack(
            [
                np.stack([np.interp(pp, p, fine["feet"][:, i, j]) for j in range(3)], 1)
                for i in range(6)
            ],
            1,
        )
        start = 1 if t_all else 0  # phases meet at rest: drop the duplicate sample
        t_all.append(t_off + tt[start:])
        q_all.append(qk[start:])
        v_all.append(vk[start:])
        s_all.append((ph.s0 + pp * length)[start:])
        ph_all.append(np.full(n - start, ph.kind, dtype="<U8"))
        c_all.append(np.repeat(ph.contacts[None], n - start, axis=0))
        f_all.append(fk[start:])
        w_all.append(wk[start:])
        t_off += duration
    out.t = np.concatenate(t_all)
    out.q = np.concatenate(q_all)
    out.v = np.concatenate(v_all)
    out.distance = np.concatenate(s_all)
    out.phase = np.concatenate(ph_all)
    out.contacts = np.concatenate(c_all)
    out.feet = np.concatenate(f_all)
    out.wheel_angles = np.concatenate(w_all)
    out.chassis = out.q[:, :7].copy()
    ratios = np.abs(out.v[:, 6:]) / np.where(vmax[6:] > 0, vmax[6:], np.inf)
    out.max_joint_speed_ratio = float(ratios.max())

    # ---- collisions on the fine path
    qs_fine = np.concatenate(fine_all)
    s_fine = np.concatenate(
        [ph.s0 + f["p"] * (ph.s1 - ph.s0) for ph, f in zip(phases, fine_meta, strict=True)]
    )
    wc = np.concatenate([f["wheel_check"] for f in fine_meta])
    rep = verify_configurations(
        robot,
        terrain,
        qs_fine,
        range(6),
        wc,
        static_check=True,
        clearance=True,
        chassis_moves=True,
        contact_lift=contact_lift,
    )
    out.min_clearance = rep.min_clearance
    if not rep.ok:
        return finish(
            Status.COLLISION,
            f"roll: {rep.first_pair[0]} hits {rep.first_pair[1]} at s = "
            f"{s_fine[rep.first_index]:.2f} m (fine sample {rep.first_index} of "
            f"{len(qs_fine)}); lift that leg or change the heading",
        )
    # ---- stance forces
    from athlete_opt.stance import Stance

    worst, note = math.nan, ""
    for ph, fine in zip(phases, samples, strict=True):
        for k in np.linspace(0, len(fine["p"]) - 1, max(1, stance_samples)).round().astype(int):
            qk = fine["q"][k]
            st_k = Stance(
                pin.XYZQUATToSE3(qk[:7]),
                fine["feet"][k],
                fine["contacts"][k],
                qk,
                robot.com(qk),
                stance.normals,
                robot,
            )
            st, ratio, note = stance_torque_check(robot, st_k, check_stance, terrain)
            if st is None:
                break
            worst = ratio if not math.isfinite(worst) else max(worst, ratio)
            if not st.success:
                out.max_torque_ratio = worst
                return finish(
                    st,
                    f"roll: the stance fails during the {ph.kind} phase at s = "
                    f"{ph.s0 + fine['p'][k] * (ph.s1 - ph.s0):.2f} m ({st.value}, torque ratio "
                    f"{ratio:.2f}): {note}",
                )
        else:
            continue
        break
    out.max_torque_ratio = worst
    q_end = out.q[-1]
    out.end = Stance(
        pin.XYZQUATToSE3(q_end[:7]),
        out.feet[-1],
        out.contacts[-1],
        q_end,
        robot.com(q_end),
        stance.normals,
        robot,
    )
    text = (
        f"{roll_command.describe()}: {out.duration:.2f} s in {len(phases)} phases, "
        f"{len(out.t)} samples; min clearance {rep.min_clearance:.3f} m, peak speed "
        f"{out.max_joint_speed_ratio:.2f} of the limits"
    )
    if math.isfinite(worst):
        text += f", max stance torque ratio {worst:.2f}"
    elif note:
        text += f"; {note}"
    return finish(Status.OK, text)


def _phase_path(
    robot: AthleteModel,
    model: _RollModel,
    ph: _Phase,
    q0: np.ndarray,
    feet0: np.ndarray,
    apex: dict[int, float],
    wheels0: np.ndarray,
    current: np.ndarray,
    steer: np.ndarray,
    path_step: float,
) -> dict:
    """Fine path of one phase: ``p`` in [0, 1], q, feet, wheel angles, contacts, checks."""
    n_legs = 6
    if ph.kind == "roll":
        length = ph.s1 - ph.s0
    elif ph.kind == "steer":
        length = float(np.max(np.abs(steer))) * robot.leg.ankle_to_ground
    elif ph.kind == "lift":  # up to where the carried foot starts (clear of the ground around)
        z_top = model.lifted_height(feet0[ph.leg, :2], feet0[ph.leg, 2] + model.lift_height)
        length = float(z_top - feet0[ph.leg, 2])
    else:  # put down: onto the terrain, tangent to it under the wheel
        xy0 = feet0[ph.leg, :2][None]
        ground = float(model._ground(xy0)[0])
        head = model.travel_heading(ph.s0)[ph.leg : ph.leg + 1]
        ground += float(model.ride(xy0, head, np.array([ground]))[0][0])
        model.ride0[ph.leg] = 0.0  # rides the terrain envelope from here
        length = max(float(feet0[ph.leg, 2] - ground), 1e-3)
    n = max(2, int(math.ceil(length / path_step)) + 1)
    p = np.linspace(0.0, 1.0, n)
    qs = np.repeat(np.asarray(q0, float)[None], n, axis=0)
    feet = np.repeat(feet0[None], n, axis=0)
    wheels = np.repeat(wheels0[None], n, axis=0)
    contacts = np.repeat(ph.contacts[None], n, axis=0)
    wc = np.zeros((n, n_legs), bool)
    chassis = [model.chassis(ph.s0 + pk * (ph.s1 - ph.s0)) for pk in p]
    for k in range(n):
        qs[k, :7] = pin.SE3ToXYZQUAT(chassis[k])
    if ph.kind == "steer":
        for i in range(n_legs):
            headings = current[i] + p * steer[i]
            for k in range(n):
                qs[k, robot.q_indices(i)] = robot.leg_ik(
                    i, chassis[k], feet0[i], heading=float(headings[k])
                )
        for i in range(n_legs):  # a lifted wheel can hit the ground while turning
            if not ph.contacts[i]:
                wc[:, i] = True
        return {
            "p": p,
            "q": qs,
            "feet": feet,
            "wheels": wheels,
            "contacts": contacts,
            "wheel_check": wc,
        }
    if ph.kind in ("lift", "put_down"):
        i = ph.leg
        z0 = feet0[i, 2]
        z1 = z0 + length if ph.kind == "lift" else z0 - length
        ground = float(model._ground(feet0[i, :2][None])[0])
        h = float(model.travel_heading(ph.s0)[i])
        for k in range(n):
            feet[k, i, 2] = z0 + p[k] * (z1 - z0)
        targets = feet[:, i]
        qi, miss, ok = robot.leg_ik_batch(i, chassis[0], targets, heading=h)
        if not np.all(ok):
            k = int(np.argmin(ok))
            raise Unreachable(
                f"leg {i} cannot reach {np.round(targets[k], 3).tolist()} m during the "
                f"{ph.kind.replace('_', ' ')} (miss {miss[k]:.3f} m)"
            )
        qs[:, robot.q_indices(i)] = qi
        wc[:, i] = feet[:, i, 2] - ground > 0.06
        for j in range(n_legs):
            if j != i and not ph.contacts[j]:
                wc[:, j] = True
        if ph.kind == "lift":
            apex[i] = float(z1)
        else:
            apex.pop(i, None)
        return {
            "p": p,
            "q": qs,
            "feet": feet,
            "wheels": wheels,
            "contacts": contacts,
            "wheel_check": wc,
        }
    # rolling
    s = ph.s0 + p * (ph.s1 - ph.s0)
    xy = np.array([model.feet_xy(sk) for sk in s])  # (n, 6, 2)
    ground = np.array([model._ground(xy[k]) for k in range(n)])
    heads = np.array([model.travel_heading(sk) for sk in s])
    for i in range(n_legs):
        if ph.contacts[i]:
            feet[:, i, :2] = xy[:, i]
            lift, angle = model.ride(xy[:, i], heads[:, i], ground[:, i])
            extra = lift - model.ride0[i]
            steep = (extra > 5e-3) & (angle > model.max_climb)
            if steep.any():
                k = int(np.argmax(steep))
                raise _Blocked(
                    f"leg {i}'s wheel cannot roll over the terrain at s = {s[k]:.2f} m (foot at "
                    f"{np.round(np.append(xy[k, i], ground[k, i]), 3).tolist()} m): it would "
                    f"climb a {np.degrees(angle[k]):.0f} deg contact (limit "
                    f"{np.degrees(model.max_climb):.0f} deg); lift that leg over it"
                )
            feet[:, i, 2] = ground[:, i] + np.maximum(0.0, extra)
        else:
            feet[:, i, :2] = xy[:, i]
            feet[:, i, 2] = [model.lifted_height(xy[k, i], apex[i]) for k in range(n)]
            wc[:, i] = feet[:, i, 2] - ground[:, i] > 0.06
    for i in range(n_legs):  # the chassis moves: one closed-form IK per sample
        qi = np.zeros((n, 6))
        ok = np.zeros(n, bool)
        miss = np.zeros(n)
        for k in range(n):
            a, m, o = robot.leg_ik_batch(
                i, chassis[k], feet[k, i][None], heading=float(heads[k, i])
            )
            qi[k], miss[k], ok[k] = a[0], m[0], o[0]
        if not np.all(ok):
            k = int(np.argmin(ok))
            raise Unreachable(
                f"leg {i} cannot reach {np.round(feet[k, i], 3).tolist()} m at s = {s[k]:.2f} m "
                f"(miss {miss[k]:.3f} m)"
            )
        qs[:, robot.q_indices(i)] = qi
    # wheel spin: distance travelled by the contact point / radius, sign from the wheel axis
    data = robot.model.createData()
    r = robot.leg.wheel_radius
    for k in range(1, n):
        pin.forwardKinematics(robot.model, data, qs[k])
        wheels[k] = wheels[k - 1]
        for i in range(n_legs):
            if not ph.contacts[i]:
                continue
            dp = feet[k, i] - feet[k - 1, i]
            axis = data.oMi[robot.joint_id(f"leg{i}_wheel")].rotation[:, 1]
            sign = math.copysign(1.0, float(np.dot(np.cross(np.array([0.0, 0.0, 1.0]), dp), axis)))
            wheels[k, i] += sign * float(np.linalg.norm(dp)) / r
        for i in range(n_legs):
            qs[k, robot.wheel_q_index(i)] = wheels[k, i]
    return {
        "p": p,
        "q": qs,
        "feet": feet,
        "wheels": wheels,
        "contacts": contacts,
        "wheel_check": wc,
    }
