"""The roll model: the maximum roll from a stance along the chassis plan, without search.

After the ATHLETE planning paper: advance along the chassis plan by ``ds``; when a wheel's
progress is impeded (a rise or drop it cannot roll over, or unacceptable terrain ahead), put
down any lifted leg that is no longer impeded, and lift the impeded one(s) straight up if the
remaining stance stays stable (support margin) and torque-feasible (contact-force QP). The
:class:`~athlete_opt.commands.Roll` command carries that lift / put-down schedule.

The roll starts from the stance's own chassis pose. When that pose is off the chassis plan
(after a chassis shift, say) the offset is blended out linearly over the first translation
segment, so the Roll command (a straight line from the start pose) produces exactly the
stances listed; a rotation in place keeps the xy offset and blends out the yaw offset only.
World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from athlete_opt.commands import Command, LegEvent, Roll, Rotate
from athlete_opt.errors import SolveError, Unreachable
from athlete_opt.geometry import Pose2, se3_from_pose2, wrap_angle
from athlete_opt.moves.feasibility import Feasibility, margin_of
from athlete_opt.moves.ground import GroundModel
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.plan import RollOutcome
from athlete_opt.moves.settings import MoveSettings
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.terrain import Terrain

__all__ = ["RollModel"]

#: Increments between torque checks of the intermediate stances of a roll.
_CHECK_EVERY = 4
#: Increments whose terrain a roll queries in one batch (a roll stopped early wastes the rest).
_WINDOW = 8
#: Roll distance per metre of descent [m/m] a wheel put down while rolling takes to touch down
#: (the simulator's put-down: ~0.6 m of roll for a 0.5 m descent). Until then the leg does not
#: carry load: a lift in that stretch is checked with it still in the air.
TOUCH_DOWN_PER_DESCENT = 1.3


@dataclass
class _Track:
    """The chassis pose along one roll: the path plus an offset blended out per segment."""

    path: ChassisPath
    lo: float
    hi: float
    off: np.ndarray  # (dx, dy, dyaw) at ``lo``
    rotating: bool

    @classmethod
    def start(cls, path: ChassisPath, pose: Pose2, s0: float) -> _Track:
        p = path.pose_at(s0)
        off = np.array([pose.x - p.x, pose.y - p.y, float(wrap_angle(pose.yaw - p.yaw))])
        off[np.abs(off) < 1e-12] = 0.0
        return cls(path, s0, path.segment_end(s0), off, path.is_rotation(s0))

    def pose(self, s: float) -> Pose2:
        base = self.path.pose_at(s)
        span = self.hi - self.lo
        k = 0.0 if span < 1e-12 else max(0.0, 1.0 - (s - self.lo) / span)
        kxy = 1.0 if self.rotating else k
        return Pose2(
            base.x + kxy * float(self.off[0]),
            base.y + kxy * float(self.off[1]),
            float(wrap_angle(base.yaw + k * float(self.off[2]))),
        )

    def next_segment(self) -> None:
        off = self.off.copy()
        off[2] = 0.0
        if not self.rotating:
            off[:2] = 0.0
        self.lo = self.hi
        self.hi = self.path.segment_end(self.lo)
        self.off = off
        self.rotating = self.path.is_rotation(self.lo)


@dataclass
class _Window:
    """The next few increments of one roll segment, with their terrain queried in one batch.

    ``ss[k]`` is the progress [m] of increment ``k`` (``ss[0]`` the current one), reached by the
    same sums the roll makes; ``xy`` ``(K+1, 6, 2)`` the feet there [m], ``z`` ``(K+1, 6)``
    the ground under them [m] (NaN off the map), ``normals`` ``(K+1, 6, 3)``, ``belly``
    ``(K+1,)`` the belly floor [m]; ``norms`` ``(K, 6)`` each foot's motion [m] to the next
    increment, and ``ok, za, zf`` ``(K, 6, 3)`` what :meth:`GroundModel.samples` finds ahead
    of each moving wheel there (NaN / False for a foot that does not move); ``put_down``
    each lifted leg's put-down heights, filled when first asked.
    """

    ss: list[float]
    poses: list[Pose2]
    xy: np.ndarray
    z: np.ndarray
    normals: np.ndarray
    belly: np.ndarray
    norms: np.ndarray
    ok: np.ndarray
    za: np.ndarray
    zf: np.ndarray
    put_down: dict[int, np.ndarray] = field(
        default_factory=dict
    )  # leg -> RollModel._put_down_tests

    def at(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """The ground of increment ``k``: feet xy, heights, normals, belly floor."""
        return self.xy[k], self.z[k], self.normals[k], float(self.belly[k])


@dataclass
class _Roll:
    """The mutable state of one roll (what a back-off restores)."""

    s: float
    cur: Stance
    contacts: np.ndarray
    lifted_z: dict[int, float]
    seg_start: float
    seg_start_lifted: tuple[int, ...]
    seg_events: list[LegEvent] = field(default_factory=list)
    seg_min: float = math.inf
    commands: list[Command] = field(default_factory=list)
    stances: list[Stance] = field(default_factory=list)
    margins: list[float] = field(default_factory=list)
    events: list[tuple[int, str, float]] = field(default_factory=list)
    transit: dict[int, float] = field(default_factory=dict)  # leg -> progress it touches down

    def copy(self) -> _Roll:
        return _Roll(
            self.s,
            self.cur,
            self.contacts.copy(),
            dict(self.lifted_z),
            self.seg_start,
            self.seg_start_lifted,
            list(self.seg_events),
            self.seg_min,
            list(self.commands),
            list(self.stances),
            list(self.margins),
            list(self.events),
            dict(self.transit),
        )


class RollModel:
    """The paper's maximum rollable distance, with its lift / put-down schedule.

    Args:
        robot: the robot model.
        terrain: the terrain.
        settings: validated planner settings (``ds``, ``margin``, ``max_lifted``,
            ``lift_clearance``).
        feasibility: the memoised stability / torque checks.
        ground: the wheel / terrain model.
    """

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain,
        settings: MoveSettings,
        feasibility: Feasibility,
        ground: GroundModel,
    ) -> None:
        self.robot = robot
        self.terrain = terrain
        self.settings = settings
        self.feas = feasibility
        self.ground = ground
        self._wheel_q = np.array([robot.wheel_q_index(i) for i in range(6)])

    # ------------------------------------------------------------------ stances
    def stance_at(
        self,
        base: Stance,
        rel: np.ndarray,
        pose: Pose2,
        contacts: np.ndarray,
        lifted_z: dict[int, float],
        h_body: float,
        at: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None,
    ) -> Stance:
        """Stance with the feet at chassis-relative xy ``rel`` from ``pose``.

        ``lifted_z``: each lifted foot's height [m] relative to the chassis (hip plane): the
        robot's roll controller holds a lifted foot at its height relative to the chassis,
        so it rises and sinks with the chassis as the feet on the ground change. ``at``: the
        ground at ``pose`` already queried (feet xy, heights, normals, belly floor, as
        :meth:`_Window.at` gives), else it is queried here.

        Raises:
            Unreachable: a foot over unknown terrain or out of its leg's reach.
        """
        if at is None:
            xy = pose.transform(rel)
            z = self.ground.heights(xy)
            nrm_all, belly = None, None
        else:
            xy, z, nrm_all, belly = at
        feet = np.column_stack([xy, z])
        cont = np.asarray(contacts, bool)
        if not np.all(np.isfinite(z[cont])):
            raise Unreachable("a foot is over unknown terrain")
        zc = self.chassis_z(pose, z, cont, h_body, belly)
        for i, zi in lifted_z.items():
            feet[i, 2] = zc + zi
        if not np.all(np.isfinite(feet)):
            raise Unreachable("a foot is over unknown terrain")
        chassis = se3_from_pose2(pose, zc)
        normals = base.normals.copy()
        if cont.any():
            normals[cont] = self.terrain.normal_at(xy[cont]) if nrm_all is None else nrm_all[cont]
        wheels = base.q[self._wheel_q]
        return Stance.from_feet(self.robot, chassis, feet, cont, normals, wheels=wheels)

    def chassis_z(
        self,
        pose: Pose2,
        z: np.ndarray,
        contacts: np.ndarray,
        h_body: float,
        belly: float | None = None,
    ) -> float:
        """Chassis (hip plane) height [m] at ``pose`` over feet at heights ``z`` ``(6,)``.

        ``h_body`` above the mean height of the feet in ``contacts`` (what the roll controller
        holds), at least the belly floor (``belly`` [m] if already known at ``pose``).
        """
        zc = float(np.mean(z[contacts])) + h_body
        return max(zc, self.ground.belly_floor(pose) if belly is None else belly)

    def lift_height(
        self, track: _Track, s: float, s_stop: float, rel: np.ndarray, leg: int
    ) -> float:
        """Height [m] at which a wheel lifted at ``s`` clears its track ahead (2 m lookahead)."""
        ss = np.arange(s, min(s_stop, s + 2.0) + 1e-9, self.settings.ds)
        pts = np.array([track.pose(v).transform(rel[leg]) for v in ss])
        z = self.ground.heights(pts)
        z0 = float(z[0])
        top = float(np.nanmax(z)) if np.isfinite(z).any() else z0
        return max(z0 + 0.2, top + self.settings.lift_clearance)

    # ------------------------------------------------------------------ the roll
    def max_roll(self, stance: Stance, path: ChassisPath, s0: float, s_stop: float) -> RollOutcome:
        """Roll from ``stance`` (at progress ``s0``) as far as possible towards ``s_stop``.

        Follows the paper: advance by ``ds``; when a wheel in contact is impeded, put down
        any lifted leg that no longer is, and lift the impeded leg(s) straight up if the stance
        without them stays stable and torque-feasible, else stop. Every few increments (and at
        each segment's end) the intermediate stance's torque is checked too; a failure backs
        off to the last verified stance. Returns one Roll/Rotate command per chassis-plan
        segment crossed.
        """
        cfg = self.settings
        track = _Track.start(path, stance.pose2, s0)
        rel = stance.pose2.inverse_transform(stance.feet[:, :2])
        contacts = stance.contacts.copy()
        h_body = stance.height - float(np.mean(stance.feet[contacts, 2]))
        lifted0 = {i: float(stance.feet[i, 2]) - stance.height for i in range(6) if not contacts[i]}
        r = _Roll(s0, stance, contacts, lifted0, s0, tuple(sorted(lifted0)))
        r.seg_min = margin_of(stance)
        verified = r.copy()
        blocked, impeded_legs = "", ()
        s_stop = min(s_stop, path.length)
        since_check, torque_stop = 0, False
        win, j = None, 0
        while r.s < s_stop - 1e-9:
            seg_end = track.hi
            if win is None or j >= len(win.ss) - 1:
                win, j = self._window(track, r.s, s_stop, rel), 0
            s_next = win.ss[j + 1]
            pose_c, pose_n = win.poses[j], win.poses[j + 1]
            impeded = self._impeded(r, win, j)
            changed = self._put_down(r, rel, track, win, j, h_body)
            if impeded:
                why = self._lift(r, rel, pose_c, impeded, track, s_stop, h_body, win.at(j))
                if why:
                    blocked, impeded_legs = self._blocked_text(r.s, impeded, why), tuple(impeded)
                    break
                changed = True
            if changed:
                verified, since_check = r.copy(), 0
            try:
                nxt = self.stance_at(
                    r.cur, rel, pose_n, r.contacts, r.lifted_z, h_body, win.at(j + 1)
                )
            except SolveError as exc:
                blocked = f"roll blocked at s={r.s:.2f} m: {exc}"
                break
            m = margin_of(nxt)
            if m < cfg.margin:
                blocked = f"roll blocked at s={r.s:.2f} m: margin {m:.2f} m"
                break
            since_check += 1
            at_end = s_next >= seg_end - 1e-9 or s_next >= s_stop - 1e-9
            if at_end or since_check >= _CHECK_EVERY:
                if not self.feas.torque_ok(nxt):
                    blocked = f"roll stopped at s={s_next:.2f} m: torque limit"
                    torque_stop = True
                    r = verified
                    break
                since_check = 0
            r.cur, r.s, j = nxt, s_next, j + 1
            r.seg_min = min(r.seg_min, m)
            if since_check == 0:
                verified = r.copy()
            if r.s >= seg_end - 1e-9:
                self._close_segment(r, track)
                track.next_segment()
                verified, win = r.copy(), None
        tail = r.s - r.seg_start > 1e-6
        if tail and not torque_stop and not self.feas.torque_ok(r.cur):
            blocked = blocked or f"roll stopped at s={r.s:.2f} m: torque limit"
            r = verified
        self._close_segment(r, track)  # the verified tail (nothing if none)
        return RollOutcome(
            distance=r.s - s0,
            commands=r.commands,
            stances=r.stances,
            s_end=r.s,
            blocked=blocked,
            lifted_events=r.events,
            margins=r.margins,
            impeded_legs=impeded_legs,
        )

    def _window(self, track: _Track, s: float, s_stop: float, rel: np.ndarray) -> _Window:
        """The next ``_WINDOW`` increments from ``s`` in ``track``'s segment, queried at once."""
        ds, seg_end = self.settings.ds, track.hi
        ss = [s]
        while (
            len(ss) <= _WINDOW and ss[-1] < s_stop - 1e-9 and not ss[-1] >= seg_end - 1e-9
        ) or len(ss) == 1:
            ss.append(min(ss[-1] + ds, s_stop, seg_end))
        poses = [track.pose(v) for v in ss]
        xy = np.array([p.transform(rel) for p in poses])
        flat = xy.reshape(-1, 2)
        n = len(ss)
        z = self.ground.heights(flat).reshape(n, 6)
        normals = np.asarray(self.terrain.normal_at(flat, outside="nan")).reshape(n, 6, 3)
        belly = self.ground.belly_floors(poses)
        motion = xy[1:] - xy[:-1]
        norms = np.linalg.norm(motion, axis=2)
        ok = np.zeros((n - 1, 6, 3), bool)
        za = np.full((n - 1, 6, 3), np.nan)
        zf = np.full((n - 1, 6, 3), np.nan)
        mv = norms > 1e-9
        if mv.any():
            dirs = motion[mv] / norms[mv][:, None]
            ok[mv], za[mv], zf[mv] = self.ground.samples(xy[1:][mv], dirs)
        return _Window(ss, poses, xy, z, normals, belly, norms, ok, za, zf)

    def _put_down_tests(self, win: _Window, i: int, track: _Track) -> np.ndarray:
        """Per increment of ``win``: the height [m] leg ``i`` may be put down at, NaN if not.

        Not if the ground there does not take the wheel or the wheel could not roll on to
        the next increment (:meth:`GroundModel.put_down_heights`, :meth:`GroundModel.blocked`).
        """
        k_n = len(win.ss) - 1
        dirs = np.empty((k_n, 2))
        for k in range(k_n):
            d = win.xy[k + 1, i] - win.xy[k, i]
            n = float(np.linalg.norm(d))
            dirs[k] = d / n if n > 1e-9 else track.path.direction_at(win.ss[k])
        zg = self.ground.put_down_heights(win.xy[:-1, i], dirs)
        ks = np.flatnonzero(np.isfinite(zg))
        if ks.size:
            whys = self.ground.blocked(win.xy[1:, i][ks], zg[ks], dirs[ks])
            zg[ks[[bool(w) for w in whys]]] = np.nan
        return zg

    def _impeded(self, r: _Roll, win: _Window, j: int) -> dict[int, str]:
        """Which wheels in contact are impeded on the way to increment ``j + 1``, and why."""
        moving = np.flatnonzero(r.contacts & (win.norms[j] > 1e-9))
        if not moving.size:
            return {}
        whys = self.ground.why_blocked(
            win.ok[j, moving], win.za[j, moving], win.zf[j, moving], r.cur.feet[moving, 2]
        )
        return {int(i): w for i, w in zip(moving, whys, strict=True) if w}

    def _put_down(
        self,
        r: _Roll,
        rel: np.ndarray,
        track: _Track,
        win: _Window,
        j: int,
        h_body: float,
    ) -> bool:
        """Put down the lifted legs that are no longer impeded (at the current position)."""
        if not r.lifted_z:
            return False
        changed = False
        pose_c = win.poses[j]
        for i in sorted(r.lifted_z):
            zgs = win.put_down.get(i)
            if zgs is None:
                zgs = win.put_down[i] = self._put_down_tests(win, i, track)
            zg = float(zgs[j])
            if math.isnan(zg):
                continue
            c2 = r.contacts.copy()
            c2[i] = True
            lz = {k: v for k, v in r.lifted_z.items() if k != i}
            try:
                cand = self.stance_at(r.cur, rel, pose_c, c2, lz, h_body, win.at(j))
            except SolveError:
                continue
            if not self.feas.is_stable(cand):
                continue
            descent = max(0.0, float(r.cur.feet[i, 2]) - zg)
            r.transit[i] = r.s + TOUCH_DOWN_PER_DESCENT * descent
            r.contacts, r.lifted_z, r.cur = c2, lz, cand
            r.seg_min = min(r.seg_min, margin_of(cand))
            r.events.append((i, "put_down", r.s))
            r.seg_events.append(LegEvent(i, "put_down", self._seg_dist(r, track, pose_c)))
            changed = True
        return changed

    def _lift(
        self,
        r: _Roll,
        rel: np.ndarray,
        pose_c: Pose2,
        impeded: dict[int, str],
        track: _Track,
        s_stop: float,
        h_body: float,
        at: tuple[np.ndarray, np.ndarray, np.ndarray, float],
    ) -> str:
        """Lift the impeded legs if the rest stays stable; '' on success, else why not.

        ``at``: the ground at ``pose_c`` (:meth:`_Window.at`).
        """
        c2 = r.contacts.copy()
        for i in impeded:
            c2[i] = False
        # legs put down a moment ago are still on their way down: no load on them yet
        landing = [i for i, until in r.transit.items() if until > r.s + 1e-9 and c2[i]]
        loaded = c2.copy()
        loaded[landing] = False
        if int((~loaded).sum()) > self.settings.max_lifted or loaded.sum() < 3:
            return "too many legs would be lifted" + (
                f" (leg {landing[0]} is still touching down)" if landing else ""
            )
        # the robot lifts a foot relative to the chassis, which then moves to its height over
        # the feet left on the ground: where it sinks, the lift is higher by as much, so that
        # the foot still clears the track ahead
        ground = {i: float(r.cur.feet[i, 2]) for i in impeded}
        z_old = r.cur.height
        z_new = self.chassis_z(pose_c, at[1], c2, h_body, at[3])
        if not math.isfinite(z_new):
            return "a foot left on the ground is over unknown terrain"
        lz = dict(r.lifted_z)
        raise_by = {}
        for i in impeded:
            top = self.lift_height(track, r.s, s_stop, rel, i)
            raise_by[i] = max(1e-3, top - ground[i] + max(0.0, z_old - z_new))
            lz[i] = ground[i] + raise_by[i] - z_old
        try:
            cand = self.stance_at(r.cur, rel, pose_c, c2, lz, h_body, at)
        except SolveError as exc:
            return f"the lifted leg cannot reach: {exc}"
        check = cand.with_contacts(loaded) if landing else cand
        m = margin_of(check)
        still = f" while leg {landing[0]} touches down" if landing else ""
        if m < self.settings.margin:
            return f"lifting would leave margin {m:.2f} m{still}"
        if not self.feas.torque_ok(check):
            return f"lifting would exceed a joint torque{still}"
        r.contacts, r.lifted_z, r.cur = c2, lz, cand
        r.seg_min = min(r.seg_min, m)
        for i in impeded:
            r.events.append((i, "lift", r.s))
            r.seg_events.append(
                LegEvent(i, "lift", self._seg_dist(r, track, pose_c), height=raise_by[i])
            )
        return ""

    @staticmethod
    def _seg_dist(r: _Roll, track: _Track, pose: Pose2) -> float:
        """Distance [m] rolled in the current segment (from its start) up to ``pose``."""
        return float(np.linalg.norm(pose.xy - track.pose(r.seg_start).xy))

    def _close_segment(self, r: _Roll, track: _Track) -> None:
        """End the current command at ``r.s`` (a Roll, or a Rotate for a turn in place)."""
        if r.s - r.seg_start < 1e-6:
            return
        pa, pb = track.pose(r.seg_start), track.pose(r.s)
        dist = float(np.linalg.norm(pb.xy - pa.xy))
        dyaw = float(wrap_angle(pb.yaw - pa.yaw))
        if dist < 1e-6:
            if abs(dyaw) > 1e-9:
                r.commands.append(Rotate(dyaw=dyaw))
        else:
            heading = math.atan2(pb.y - pa.y, pb.x - pa.x)
            sched = tuple(
                LegEvent(e.leg, e.action, min(max(e.at, 0.0), dist), e.height) for e in r.seg_events
            )
            r.commands.append(
                Roll(
                    distance=dist,
                    heading=heading,
                    schedule=sched,
                    dyaw=dyaw,
                    initially_lifted=r.seg_start_lifted,
                )
            )
        r.stances.append(r.cur)
        r.margins.append(r.seg_min)
        r.seg_min = margin_of(r.cur)
        r.seg_start, r.seg_events = r.s, []
        r.seg_start_lifted = tuple(sorted(i for i in range(6) if not r.cur.contacts[i]))

    @staticmethod
    def _blocked_text(s: float, impeded: dict[int, str], why: str) -> str:
        parts = ", ".join(f"{v} under leg {k}" for k, v in sorted(impeded.items()))
        return f"roll blocked at s={s:.2f} m by {parts}; {why}"
