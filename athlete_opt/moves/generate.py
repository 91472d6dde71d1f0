"""Move generation: the paper's Algorithm 1 (SELECT-GOOD-MOVES) at one search node.

The roll, if the maximum rollable distance along the chassis plan is positive, comes first;
then steps (``p`` foothold candidates per leg, from the foothold QP) and chassis shifts (from
the chassis-shift QP), ordered by the progress they make. The costly checks of a candidate
(the stability of its end stance and the C-space planner's search-free step checks) run only
when the search asks for it, in that order, so a node whose first child succeeds pays for one.
World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from athlete_opt.commands import Command, Roll, ShiftChassis, Step
from athlete_opt.errors import SolveError
from athlete_opt.moves.feasibility import Feasibility, margin_of
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.plan import RollOutcome
from athlete_opt.moves.recentre import (  # the recentring moves (issue 17b), re-exported
    MIN_RECENTRE_GAIN,
    RECENTRE_BONUS,
    Recentring,
    roll_stuck_legs,
)
from athlete_opt.moves.roll import RollModel
from athlete_opt.moves.settings import MoveBudget, MoveSettings
from athlete_opt.moves.shift_path import check_shift_path
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.status import Status

__all__ = [
    "ENABLE_BONUS",
    "MIN_SHIFT_GAIN",
    "MIN_STEP_GAIN",
    "RECENTRE_BONUS",
    "Move",
    "MoveGenerator",
    "end_lag",
    "excluded",
    "roll_stuck_legs",
]

#: Rank bonus [m] of a shift that lets a leg blocking the roll be lifted (the paper's "shift
#: before a lift that needs it"). 0: such shifts are ranked by their progress like every move
#: (they are still generated before the free legs' steps are, when they can rank above them);
#: 1.0 (above the free legs' steps) turned the 0.5 m ledge's OK plan into a partial one.
ENABLE_BONUS = 0.0
#: Least progress [m] a step of a foot in contact must be worth: shorter steps (a few
#: centimetres of "catching up") only multiply the branches of a search that is stuck.
MIN_STEP_GAIN = 0.1
#: Least progress [m] a shift made for a leg's step must make on its own when no step of that
#: leg passes its checks after it (a shift of a few centimetres that frees no step leads to
#: the node's own stance again: backtracking then searched the same subtree twice).
MIN_SHIFT_GAIN = 0.1


@dataclass
class Move:
    """One branch of a search node: one or more commands and the stances they produce.

    Attributes:
        commands: the commands (a roll across several plan segments is several).
        stances: the stance after each command.
        rationale: why, one line per command.
        s_after: progress [m] along the chassis plan after the move.
        delta: the progress Algorithm 1 ranks by [m].
        margins: smallest support margin [m] during each command.
        leg: the leg a step moves or a shift frees (-1 for a roll).
        rank: ties of the ordering: 0 step, 1 smallest shift, 2 forward shift.
        verified: the end stance's stability (and a step's C-space checks) were checked.
        free: a step of a foot in contact that does not block the roll (steps like that
            commute: the search tries them in one order only).
        follow: a shift whose leg steps right after it, in the same move (the paper's
            "shift before the lift that needs it": the step is what the shift is for).
        swing: a step whose ``lift_height`` is the one its swing fits
            (:func:`~athlete_opt.moves.feasibility.step_lift_height`), set when it is
            verified (until then the default 0.3 m).
        alone: for a free step, the other legs that had no step at its node when it was
            yielded (their candidates all failed, or there were none) and none to come:
            a step of such a leg after this one is no permutation of a sibling branch.
    """

    commands: list[Command]
    stances: list[Stance]
    rationale: list[str]
    s_after: float
    delta: float
    margins: list[float]
    leg: int = -1
    rank: int = 0
    verified: bool = True
    target: np.ndarray | None = field(default=None, repr=False)
    free: bool = False
    follow: bool = False
    swing: bool = False
    alone: frozenset[int] = frozenset()


def end_lag(robot: AthleteModel, stance: Stance, path: ChassisPath) -> np.ndarray:
    """``(6,)`` how far [m] each foot is behind its hexagon place at the path's end.

    "Behind" is along the final direction of travel, from the foot's place in the nominal
    hexagon of the last chassis pose.
    """
    nominal = robot.nominal_foot_xy(path.poses[-1])
    return (nominal - stance.feet[:, :2]) @ path.direction_at(path.length)


def _smallest_failed(forward: Any) -> bool:
    """The forward shift's solve already showed that the smallest shift fails its checks.

    :func:`~athlete_opt.footholds.solve_shift` backs off from a most-progress shift that
    fails the torque check to the smallest shift of the same (first) linearization: the very
    QP the smallest-shift solve (``direction=None``) starts from. When that shift failed the
    torque check too, the smallest-shift solve would verify the same shift, fail the same
    way and stop (a torque failure does not re-linearize): its QP need not be solved again.
    """
    return (
        forward is not None
        and forward.status is Status.TORQUE_LIMIT
        and forward.iterations == 1
        and forward.message.startswith("even the smallest shift fails")
    )


def excluded(c: Command, exclude: tuple[Command, ...]) -> bool:
    """True if ``c`` repeats an excluded command.

    A step of the same leg within 0.15 m of the same target, a shift within 0.05 m, a roll
    within 0.1 m and 0.05 rad of heading.
    """
    for e in exclude:
        if type(e) is not type(c):
            continue
        if isinstance(c, Step) and isinstance(e, Step) and e.leg == c.leg:
            if np.linalg.norm(np.asarray(e.target) - np.asarray(c.target)) < 0.15:
                return True
        elif isinstance(c, ShiftChassis) and isinstance(e, ShiftChassis):
            if np.linalg.norm(e.delta - c.delta) < 0.05:
                return True
        elif isinstance(c, Roll) and isinstance(e, Roll):
            if abs(e.distance - c.distance) < 0.1 and abs(e.heading - c.heading) < 0.05:
                return True
    return False


@dataclass
class _StepContext:
    """What every leg's step candidates at one node share (see :meth:`worth`)."""

    stance: Stance
    s: float
    path: ChassisPath
    roll: RollOutcome
    direction: np.ndarray
    credit: np.ndarray
    pull_to: np.ndarray
    ahead: np.ndarray
    at_end: bool
    tol: float
    excess: np.ndarray
    blocking: frozenset[int]
    needs_shift: list[int]
    stuck: frozenset[int]
    place: np.ndarray

    @classmethod
    def at(
        cls,
        robot: AthleteModel,
        cfg: MoveSettings,
        st: Stance,
        s: float,
        path: ChassisPath,
        roll: RollOutcome,
        budget: MoveBudget,
        stuck: frozenset[int] | None = None,
    ) -> _StepContext:
        """The context at ``st``.

        ``stuck``: the legs whose joints stop the roll (default: :func:`roll_stuck_legs`
        when the roll makes no progress).
        """
        direction = path.direction_at(s)
        if stuck is None:
            stuck = frozenset()
            if roll.distance < 1e-6 and roll.blocked:
                stuck = roll_stuck_legs(robot, st, s, path, cfg.ds)
        # a free foot is credited with the progress up to its hexagon place ``lookahead``
        # further along the plan; a step aims ``1 / step_pull`` beyond that (both at most
        # the plan's end); the foothold QP pulls to ``aim - d / step_pull``, so that an
        # unconstrained step lands on the aim
        credit = robot.nominal_foot_xy(path.pose_at(s + cfg.lookahead))
        aim = robot.nominal_foot_xy(path.pose_at(s + cfg.lookahead + 1.0 / cfg.step_pull))
        tol = budget.settle_tolerance if budget.settle_tolerance is not None else math.inf
        return cls(
            stance=st,
            s=s,
            path=path,
            roll=roll,
            direction=direction,
            credit=credit,
            pull_to=aim - direction[None, :] / cfg.step_pull,
            ahead=(credit - st.feet[:, :2]) @ direction,
            # at the end of the plan: how far each foot is behind its final place beyond
            # the settle tolerance (what the goal test checks)
            at_end=s >= path.length - 1e-6,
            tol=tol,
            excess=np.maximum(0.0, end_lag(robot, st, path) - tol),
            blocking=frozenset(roll.impeded_legs),
            needs_shift=list(roll.impeded_legs),
            stuck=stuck,
            place=robot.nominal_foot_xy(st.pose2),
        )

    def bound(self, leg: int) -> float:
        """The most a step of ``leg`` can be worth (what :meth:`worth` can return)."""
        if not self.stance.contacts[leg] or leg in self.blocking or leg in self.stuck:
            return math.inf
        if self.at_end:
            return float(self.excess[leg])
        far = float(np.linalg.norm(self.stance.feet[leg, :2] - self.credit[leg]))
        return max(float(self.ahead[leg]), far)

    def worth(self, leg: int, position: np.ndarray, new: Stance, robot: AthleteModel) -> float:
        """Progress [m] a step of ``leg`` to ``position`` is ranked by."""
        st = self.stance
        delta = float((position[:2] - st.feet[leg, :2]) @ self.direction)
        if leg in self.blocking:
            return delta
        if self.at_end:
            # the chassis is there: only what brings a foot left behind up counts
            after = max(0.0, float(end_lag(robot, new, self.path)[leg]) - self.tol)
            return float(self.excess[leg]) - after
        # a free leg's step is worth what it catches up on its place ahead (a foot already
        # there gains nothing by stepping on), or how much nearer that place it lands (a
        # recentring step)
        settle = float(
            np.linalg.norm(st.feet[leg, :2] - self.credit[leg])
            - np.linalg.norm(position[:2] - self.credit[leg])
        )
        return max(min(delta, float(self.ahead[leg])), settle)


class MoveGenerator:
    """Algorithm 1 over the roll model and the foothold / chassis-shift QPs.

    Args:
        robot: the robot model.
        settings: validated planner settings.
        feasibility: the memoised checks and QPs.
        roll: the roll model.
    """

    def __init__(
        self,
        robot: AthleteModel,
        settings: MoveSettings,
        feasibility: Feasibility,
        roll: RollModel,
    ) -> None:
        self.robot = robot
        self.settings = settings
        self.feas = feasibility
        self.roll = roll
        self.recentring = Recentring(robot, feasibility.terrain, settings)
        #: the hip-yaw margin [rad] a shift's path keeps at its end (the planner sets 0 for
        #: its second search when no plan keeps it)
        self.joint_margin = settings.shift_joint_margin

    def select_good_moves(
        self, stance: Stance, s: float, path: ChassisPath, budget: MoveBudget
    ) -> Iterator[Move]:
        """Yield the moves from ``stance`` (at progress ``s``), most favoured first."""
        roll = self.roll.max_roll(stance, path, s, path.length)
        if (
            roll.distance > 1e-6
            and roll.commands
            and not excluded(roll.commands[0], budget.exclude)
        ):
            yield Move(
                commands=roll.commands,
                stances=roll.stances,
                margins=roll.margins,
                rationale=self._roll_rationale(roll),
                s_after=roll.s_end,
                delta=roll.distance,
            )
        yield from self._ranked(stance, s, path, roll, budget)

    def _ranked(
        self, st: Stance, s: float, path: ChassisPath, roll: RollOutcome, budget: MoveBudget
    ) -> Iterator[Move]:
        """Steps and shifts by decreasing progress, each producer run only when needed.

        A leg's foothold QP runs once no candidate already found beats the most that leg's
        step could be worth (its upper bound); the shift QPs run once every leg's footholds
        are known (they decide which legs need a shift) and no step beats the largest
        progress a shift can make. The order is that of sorting every move up front.
        """
        ctx = _StepContext.at(self.robot, self.settings, st, s, path, roll, budget)
        pending = sorted(range(6), key=lambda leg: -ctx.bound(leg))
        shift_bound = self.settings.max_shift * float(np.abs(ctx.direction).sum())
        # producers not yet run: "enable" (shifts that let a leg blocking the roll be lifted,
        # ranked ENABLE_BONUS above their progress), "shifts" (the others; they need every
        # leg's foothold status)
        todo = {"shifts": shift_bound}
        if any(st.contacts[leg] for leg in ctx.blocking):  # generated apart, maybe earlier
            todo["enable"] = ENABLE_BONUS + shift_bound
        ready: list[tuple[tuple[float, int, int], Move]] = []
        seq = 0
        yielded = 0

        def add(ms: list[Move]) -> None:
            nonlocal seq
            for m in ms:
                if not excluded(m.commands[0], budget.exclude):
                    ready.append(((-m.delta, m.rank, seq), m))
                    seq += 1

        # legs whose step candidates all failed their checks (a folded leg that cannot be
        # lifted without hitting itself, say): a shift may unfold them (a recentring shift)
        unliftable: set[int] = set()
        shifted: set[int] = set()
        stepped: set[int] = set()  # legs with a step yielded here

        def has_step(leg: int) -> bool:
            return any(k[1].leg == leg and k[1].target is not None for k in ready)

        def take() -> Move | None:
            """The best ready candidate, verified (and followed up), or None."""
            _, m = ready.pop(0)
            if not self._verify(st, m):
                if m.target is not None and not has_step(m.leg):
                    unliftable.add(m.leg)
                return None
            mv = self._follow_up(ctx, m, budget)
            if mv is not None and mv.target is not None:
                stepped.add(mv.leg)
                # legs whose candidates are all known and none of which is or will be a
                # sibling: a step of theirs after this one permutes no sibling's steps
                mv.alone = frozenset(
                    j
                    for j in range(6)
                    if j != mv.leg and j not in pending and j not in stepped and not has_step(j)
                )
            return mv

        while yielded < self.settings.branch:
            leg_bound = ctx.bound(pending[0]) if pending else -math.inf
            bound = max([leg_bound, *todo.values()])
            ready.sort(key=lambda km: km[0])
            if ready and -ready[0][0][0] > bound:
                mv = take()
                if mv is not None:
                    yielded += 1
                    yield mv
                continue
            if "enable" in todo and todo["enable"] >= leg_bound:
                del todo["enable"]
                legs = [leg for leg in roll.impeded_legs if st.contacts[leg]]
                shifted.update(legs)
                add(self._shifts(st, s, path, legs, ENABLE_BONUS, frozenset(legs)))
            elif pending:
                leg = pending.pop(0)
                add(self._unexcluded_steps(ctx, leg, budget))
                if leg in ctx.stuck and leg in ctx.needs_shift and leg not in shifted:
                    # a leg whose joints stop the roll and that cannot be lifted as it
                    # stands: the shift that lets it be lifted, then its recentring step
                    shifted.add(leg)
                    add(self._freeing_shifts(st, s, path, leg))
            elif "shifts" in todo:
                del todo["shifts"]
                legs = [
                    leg for leg in ctx.needs_shift if leg not in ctx.blocking and leg not in shifted
                ]
                if not ctx.needs_shift:
                    legs = self._most_lagging(st, ctx.direction)
                shifted.update(legs)
                add(self._shifts(st, s, path, legs, 0.0))
            elif ready:
                mv = take()
                if mv is not None:
                    yielded += 1
                    yield mv
            elif unliftable - shifted:
                legs = sorted(unliftable - shifted)
                shifted.update(legs)
                add(self._shifts(st, s, path, legs, 0.0))
            else:
                return

    # ------------------------------------------------------------------ checks on demand
    def _verify(self, stance: Stance, m: Move) -> bool:
        """The costly checks of a candidate, run only when the search reaches it.

        The end stance's margin and torque; a step's C-space checks (IK, collisions along the
        vertical lift-off and touch-down); a shift's half-way stance.
        """
        if m.verified:
            return True
        new = m.stances[-1]
        if not self.feas.is_stable(new):
            return False
        if m.target is not None and not self.feas.step_ok(stance, m.leg, m.target):
            return False
        if m.swing:
            # step_ok passed: a swing fits; the step lifts by the largest height that does
            lift = self.feas.lift_height(stance, m.leg, m.target)
            m.commands = [Step(leg=m.leg, target=m.target, lift_height=lift or 0.3)]
        c = m.commands[0]
        if isinstance(c, ShiftChassis):
            # the path as the robot flies it (planted wheels kept as they stand)
            if not check_shift_path(self.robot, stance, c.delta, joint_margin=self.joint_margin).ok:
                return False
            # the transition too: the stance half-way (feet fixed, the chassis moving)
            try:
                mid = stance.shifted(0.5 * c.delta)
            except SolveError:
                return False
            if not self.feas.is_stable(mid):
                return False
        m.verified = True
        return True

    def _follow_up(self, ctx: _StepContext, m: Move, budget: MoveBudget) -> Move | None:
        """A shift made for a leg, with that leg's best verified step appended (if any).

        The step is ranked from the shifted stance as any step would be; the move's progress
        is the shift's plus the step's. Without a step that passes its checks the shift is
        returned alone if it makes at least ``MIN_SHIFT_GAIN`` of progress, else None: the
        leg it was made for still cannot step, and the stance it leads to is the node's own
        but for a few centimetres of chassis (its subtree would search the node's again).
        """
        if not m.follow or m.leg < 0:
            return m
        new = m.stances[-1]
        s_new = m.s_after
        ctx2 = _StepContext.at(
            self.robot,
            self.settings,
            new,
            s_new,
            ctx.path,
            ctx.roll,
            budget,
            stuck=ctx.stuck & {m.leg},
        )
        steps = sorted(self._leg_steps(ctx2, m.leg), key=lambda x: -x.delta)
        for mv in steps:
            if excluded(mv.commands[0], budget.exclude) or not self._verify(new, mv):
                continue
            return Move(
                commands=m.commands + mv.commands,
                stances=m.stances + mv.stances,
                rationale=m.rationale + mv.rationale,
                s_after=max(m.s_after, mv.s_after),
                delta=m.delta + mv.delta,
                margins=m.margins + mv.margins,
                leg=m.leg,
                rank=m.rank,
                verified=True,
                target=None,
            )
        return m if m.delta >= MIN_SHIFT_GAIN else None

    def _roll_rationale(self, roll: RollOutcome) -> list[str]:
        out = []
        for c, st in zip(roll.commands, roll.stances, strict=True):
            lifts = ""
            if isinstance(c, Roll) and c.schedule:
                lifts = "; " + ", ".join(
                    f"{e.action.replace('_', ' ')} leg {e.leg} at {e.at:.2f} m" for e in c.schedule
                )
            end = f"; then {roll.blocked}" if roll.blocked and c is roll.commands[-1] else ""
            out.append(
                f"roll first (Algorithm 1): {c.describe()}{lifts}, margin "
                f"{margin_of(st):.2f} m{end}"
            )
        return out

    # ------------------------------------------------------------------ steps
    def _leg_steps(
        self, ctx: _StepContext, leg: int, foothold: Callable[..., Any] | None = None
    ) -> list[Move]:
        """Step candidates of ``leg`` (unverified); notes in ``ctx`` if it needs a shift.

        A leg whose joints stop the roll (``ctx.stuck``) gets recentring steps: the foothold
        QP pulls its foot to its place in the nominal hexagon of the current chassis pose,
        and a candidate counts only if the roll's level chassis then reaches it within the
        joint limits; it ranks ``RECENTRE_BONUS`` plus the distance it recentres the foot.
        ``foothold``: the foothold QP (default: the planner's memoised one, ``p`` candidates).
        """
        cfg, st, direction = self.settings, ctx.stance, ctx.direction
        foothold = self.feas.foothold if foothold is None else foothold
        keep = cfg.p if foothold == self.feas.foothold else None
        recentre = leg in ctx.stuck and bool(st.contacts[leg])
        gap0 = float(np.linalg.norm(ctx.place[leg] - st.feet[leg, :2]))
        if recentre:
            if gap0 < MIN_RECENTRE_GAIN:
                return []
            toward = (ctx.place[leg] - st.feet[leg, :2]) / gap0
            fh = foothold(
                st,
                leg,
                direction=tuple(float(v) for v in toward),
                min_progress=None,
                max_torque=cfg.max_torque_ratio,
                nominal=tuple(float(v) for v in ctx.place[leg] - toward / cfg.step_pull),
                pull=cfg.step_pull,
            )
        else:
            fh = foothold(
                st,
                leg,
                direction=tuple(float(v) for v in direction),
                # a lifted foot may be put down anywhere, even behind: it only helps;
                # so may a foot ahead of its place step back towards it
                min_progress=0.0 if st.contacts[leg] and ctx.ahead[leg] > 0 else None,
                max_torque=1.0 if not st.contacts[leg] else cfg.max_torque_ratio,
                nominal=tuple(float(v) for v in ctx.pull_to[leg]),
                pull=cfg.step_pull,
            )
        if fh is None:
            return []
        if fh.status is Status.NEEDS_SHIFT:
            ctx.needs_shift.append(leg)
            return []
        if fh.status is not Status.OK:
            return []
        lifted_already = not st.contacts[leg]
        swing = st.with_contacts([bool(c) and i != leg for i, c in enumerate(st.contacts)])
        swing_margin = margin_of(st) if lifted_already else margin_of(swing)
        if not lifted_already and (
            swing_margin < cfg.margin - 1e-9 or not self.feas.torque_ok(swing)
        ):
            ctx.needs_shift.append(leg)
            return []
        moves = []
        for c in fh.candidates[:keep]:
            new = c.stance
            if not new.contacts[leg]:
                continue
            pos = np.asarray(c.position, dtype=float)
            if recentre:
                gain = gap0 - float(np.linalg.norm(ctx.place[leg] - pos[:2]))
                if gain < MIN_RECENTRE_GAIN or leg in roll_stuck_legs(
                    self.robot, new, ctx.s, ctx.path, cfg.ds
                ):
                    continue
                moves.append(self._recentre_move(ctx, leg, pos, new, gain, swing_margin))
                continue
            delta = ctx.worth(leg, c.position, new, self.robot)
            if lifted_already:
                delta = max(delta, 0.05) + 10.0  # putting a lifted foot down comes first
            if delta < MIN_STEP_GAIN:
                continue
            blocked = ctx.roll.blocked
            moves.append(
                Move(
                    # a foot a roll lifted over the edge swings lower (in reach: the robot
                    # refuses a step whose apex is not): its lift height is set when the
                    # step is verified (step_ok checks that one fits)
                    commands=[Step(leg=leg, target=pos)],
                    stances=[new],
                    rationale=[
                        f"step leg {leg} {delta:.2f} m forward onto "
                        f"z={pos[2]:.2f} m (foothold QP candidate), margin "
                        f"{margin_of(new):.2f} m" + (f"; {blocked}" if blocked else "")
                    ],
                    s_after=ctx.s,
                    delta=delta,
                    margins=[min(swing_margin, margin_of(new))],
                    leg=leg,
                    verified=False,
                    target=pos,
                    free=not lifted_already and leg not in ctx.blocking,
                    swing=True,
                )
            )
        return moves

    def _recentre_move(
        self,
        ctx: _StepContext,
        leg: int,
        pos: np.ndarray,
        new: Stance,
        gain: float,
        swing_margin: float,
    ) -> Move:
        """A recentring step of ``leg`` (whose joints stop the roll) to ``pos``."""
        why = ctx.roll.blocked or "the roll needs it"
        return Move(
            commands=[Step(leg=leg, target=pos)],
            stances=[new],
            rationale=[
                f"recentre leg {leg}: step {gain:.2f} m towards its hexagon place onto "
                f"z={pos[2]:.2f} m (its joints stop the roll: {why}), margin "
                f"{margin_of(new):.2f} m"
            ],
            s_after=ctx.s,
            delta=RECENTRE_BONUS + gain,
            margins=[min(swing_margin, margin_of(new))],
            leg=leg,
            verified=False,
            target=pos,
        )

    # ------------------------------------------------------------------ shifts
    # --- recentring (issue 17b; the moves themselves: athlete_opt/moves/recentre.py) ---
    def _freeing_shifts(self, st: Stance, s: float, path: ChassisPath, leg: int) -> list[Move]:
        """The shifts that let ``leg`` (its joints stop the roll) be lifted, then its step.

        The planner's own shift QPs first; when they find none, the same QPs within the
        smaller bounds of :class:`~athlete_opt.moves.recentre.Recentring`.
        """
        moves = self._shifts(st, s, path, [leg], RECENTRE_BONUS, follow=True)
        if not moves:
            moves = self._shifts(
                st, s, path, [leg], RECENTRE_BONUS, follow=True, solve=self.recentring.shift
            )
        return moves

    def _unexcluded_steps(self, ctx: _StepContext, leg: int, budget: MoveBudget) -> list[Move]:
        """``leg``'s step candidates, none only repeating commands that failed.

        When every candidate repeats a command that failed in execution
        (``budget.exclude``), those of the wider foothold QP of
        :meth:`~athlete_opt.moves.recentre.Recentring.foothold` instead.
        """
        moves = self._leg_steps(ctx, leg)
        if not budget.exclude or not moves:
            return moves
        if any(not excluded(m.commands[0], budget.exclude) for m in moves):
            return moves
        return self._leg_steps(ctx, leg, foothold=self.recentring.foothold)

    # --- end recentring ---
    def _most_lagging(self, st: Stance, direction: np.ndarray) -> list[int]:
        """The foot in contact furthest behind its hexagon place (relative to the chassis)."""
        lag = (st.feet[:, :2] - st.chassis.translation[:2]) @ direction
        nominal = (self.robot.nominal_foot_xy(st.pose2) - st.pose2.xy) @ direction
        order = np.argsort(lag - nominal, kind="stable")
        return [int(i) for i in order if st.contacts[i]][:1]

    def _shifts(
        self,
        st: Stance,
        s: float,
        path: ChassisPath,
        legs: list[int],
        bonus: float,
        skip_follow: frozenset[int] = frozenset(),
        follow: bool | None = None,
        solve: Callable[..., Any] | None = None,
    ) -> list[Move]:
        """Chassis shifts that let each of ``legs`` be lifted, ranked ``bonus`` [m] higher.

        Two per leg: the one that makes most progress, and the smallest one (which keeps the
        rear legs from being stretched behind the chassis). ``follow``: the leg's best step
        is appended to the shift (default: when ``bonus`` is 0 and the leg is not in
        ``skip_follow``). ``solve``: the shift QP (default: the planner's memoised one).
        """
        cfg = self.settings
        solve = self.feas.shift if solve is None else solve
        direction = path.direction_at(s)
        moves: list[Move] = []
        tried: set[int] = set()
        for leg in legs:
            if leg in tried or not st.contacts[leg]:
                continue
            tried.add(leg)
            sh = None
            for want in (tuple(float(v) for v in direction), None):
                if want is None and _smallest_failed(sh):
                    continue  # the forward solve found the smallest shift failing already
                sh = solve(st, leg, direction=want, max_torque=cfg.max_torque_ratio)
                if sh is None or sh.status is not Status.OK:
                    continue
                d = np.asarray(sh.shift, dtype=float)
                if float(np.linalg.norm(d)) < 0.01:
                    continue
                new = sh.stance
                s_new = max(s, path.project(new.pose2))
                kind = "forward" if want is not None else "smallest"
                why = " (the roll needs that lift)" if bonus > 0 else ""
                moves.append(
                    Move(
                        commands=[ShiftChassis(float(d[0]), float(d[1]), float(d[2]))],
                        stances=[new],
                        rationale=[
                            f"shift chassis by ({d[0]:.2f}, {d[1]:.2f}, {d[2]:.2f}) m ({kind} "
                            f"shift) so that leg {leg} can be lifted{why}, margin "
                            f"{margin_of(new):.2f} m"
                        ],
                        s_after=s_new,
                        delta=bonus + float(d[:2] @ direction),
                        margins=[min(margin_of(st), margin_of(new))],
                        leg=leg,
                        rank=2 if want is not None else 1,
                        verified=False,
                        follow=(bonus == 0.0 and leg not in skip_follow)
                        if follow is None
                        else follow,
                    )
                )
        return moves
