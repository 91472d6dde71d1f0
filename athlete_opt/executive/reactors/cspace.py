"""The C-space reactor: joint trajectories for the steps, review, execution, state monitoring.

Its goal (:class:`~athlete_opt.executive.reactors.handoff.CommandsGoal`) is a move plan. Every
step becomes a joint trajectory (:func:`athlete_opt.trajectory.plan_step`); the commands go to
the operator, then one by one to the robot through the run context. After each command it
checks that the next one can still be achieved from the actual state (the paper: "re-planning
is only required when the planned position of the subsequent move can no longer be
achieved"). A refused command (force-sensor drift) is answered with a ``Recalibrate`` of the
drifted legs, offered to the operator like any other command, and retried; an aborted command
is followed by relaxing the servos; legs a command left strained are lifted and put down.
"""

from __future__ import annotations

import math
import re

import numpy as np

from athlete_opt import commands as cmd
from athlete_opt.errors import InvalidInput, SolveError
from athlete_opt.executive.context import RunContext, utilization
from athlete_opt.executive.drift import (
    UNLOAD_UTILIZATION,
    estimated_drift,
    lifted_forces,
    unloading_shift,
)
from athlete_opt.executive.link import LinkResult, LinkState
from athlete_opt.executive.operator import Action, Suggestion, physics_line
from athlete_opt.executive.plandb import TokenStatus
from athlete_opt.executive.reactors.handoff import Cause, CommandsGoal, Outcome
from athlete_opt.executive.signals import GoalChanged, Stuck, Tipped
from athlete_opt.moves import MovePlan
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = [
    "RECALIBRATE_UTILIZATION",
    "RECENT_COMMANDS",
    "SPARE_UTILIZATION",
    "achieve",
    "cannot_spare",
    "drifted_legs",
    "dry_run_check",
    "inconsistent",
    "maintain",
    "put_down",
    "recalibrate",
    "refine",
    "send",
    "start_of",
    "strained_legs",
    "unload",
    "unstrain",
]

_ABORTS = (Status.TORQUE_LIMIT, Status.TRACKING_ERROR, Status.OFF_MAP, Status.FAILED)

SPARE_UTILIZATION = 0.85
"""Largest torque utilisation [-] of the best force distribution of the stance with a leg
lifted for which the executive lifts that leg to release it (``unstrain``, ``relax``). The
onboard weight distribution is not the best one: on base camp seed 7 stances predicted at
0.88-0.94 saturated a neighbour's knee when the leg came up. A recalibration the motors need
(force-sensor drift) is sent unless the prediction is past :data:`RECALIBRATE_UTILIZATION`."""

RECENT_COMMANDS = 5
"""Commands after a leg's ``Recalibrate`` during which :func:`drifted_legs` leaves it out."""

RECALIBRATE_UTILIZATION = 1.0
"""The same limit [-] for a recalibration the motors need: only a stance that no force
distribution holds within the effort limits with the leg lifted is refused it."""


def cannot_spare(ctx: RunContext, legs: tuple[int, ...], limit: float = SPARE_UTILIZATION) -> str:
    """Why the measured stance cannot lift one of ``legs`` in turn ('' if it can).

    Each leg standing is lifted in the planners' model of the measured stance and the rest is
    checked with :func:`athlete_opt.stability.contact_forces` (the best distribution, friction
    and joint torque limits): a leg is not spared when that needs more than ``limit`` of some
    joint's effort limit. A leg already in the air is not checked (putting it down only helps),
    nor one whose lifted stance has no distribution in the model at all (``UNSTABLE``: no
    verdict; the robot's compliant stance has lifted such legs).
    """
    q = np.asarray(ctx.state().q, dtype=float)
    stance = ctx.stance()
    for leg in legs:
        if not stance.contacts[leg]:
            continue
        # no distribution in the model at all (no solve, or UNSTABLE: the rigid model's
        # polygon, not the robot's compliant stance; base camp seeds 2 and 7 lift such legs
        # fine): no verdict, the lift is not forbidden
        fr = lifted_forces(ctx.robot, stance, leg, q=q)
        if fr is None:
            continue
        u = float(fr.max_utilization)
        if u > limit:
            return (
                f"lifting leg {leg} needs {u:.2f} x a joint's effort limit from the other legs "
                f"at best ({fr.status.value}; at most {limit:.2f} is spared)"
            )
    return ""


def achieve(ctx: RunContext, goal: CommandsGoal) -> Outcome:
    """Refine, review and execute ``goal.plan``; :attr:`Cause.DONE` when every command ran.

    Raises:
        Tipped: the robot tipped.
        Stuck: recalibration keeps failing.
        GoalChanged: the operator changed the route goal.
    """
    mplan, ftok = goal.plan, goal.token
    refined = refine(ctx, mplan.commands, mplan.stances, mplan.start, goal.terrain)
    if isinstance(refined, Outcome):
        return refined
    commands, notes = refined
    physics: list = []
    if ctx.settings.dry_run:
        physics, failed = dry_run_check(ctx, goal, commands)
        if failed is not None:
            return failed
    sugg = Suggestion(
        commands,
        list(mplan.rationale),
        level="move",
        context={"plan": mplan, "notes": notes},
        physics=physics,
    )
    decision = ctx.review(sugg)
    ctx.db.post(
        "commands",
        "review",
        {"action": decision.action.value, "reason": decision.reason, "n": len(commands)},
        owner="cspace",
        parent=ftok,
        status=TokenStatus.ACHIEVED,
    )
    if decision.action is Action.REJECT:
        # nothing runs; the planners replan from a fresh observation and ask again (the
        # operator edits the commands or changes the goal to get something different)
        return Outcome.failed(f"operator rejected: {decision.reason}", cause=Cause.OPERATOR)
    if decision.action is Action.CHANGE_GOAL:
        raise GoalChanged(decision.goal["goal_xy"], decision.goal.get("waypoints"))
    modified = decision.action is Action.MODIFY
    to_run = decision.commands if modified else commands
    planned = [None] * len(to_run) if modified else list(mplan.stances)
    for k, c in enumerate(to_run):
        out = _run_one(ctx, ftok, c, mplan, k)
        if out is not None:
            return out
        # state monitoring: does the next planned command still hold from the actual state?
        if k + 1 < len(to_run) and planned[k] is not None:
            why = inconsistent(ctx, planned[k], to_run[k + 1], mplan, k + 1)
            if why:
                return Outcome.failed(why, cause=Cause.STATE_CHANGED)
    return Outcome.done()


def send(ctx: RunContext, c: cmd.Command, ftok: int) -> LinkResult | str:
    """Execute ``c``; the result, or the robot's reason when it refused ``c`` before moving.

    The robot checks a command before anything moves (joint limits, absurd values, the
    duration cap, see :mod:`athlete_opt.sim.bounds`) and raises ``InvalidInput``: the state is
    unchanged, so the caller replans around the refused command instead of ending the run.
    """
    try:
        return ctx.execute(c, ftok)
    except InvalidInput as exc:
        ctx.replan("cspace", Cause.INVALID_COMMAND.value, f"{c.describe()} refused: {exc}")
        return str(exc)


def _run_one(ctx: RunContext, ftok: int, c: cmd.Command, mplan: MovePlan, k: int) -> Outcome | None:
    """Execute command ``k``; None if it ran, else why the plan stops here."""
    res = send(ctx, c, ftok)
    if not isinstance(res, str) and res.status is Status.REFUSED:
        before = np.asarray(ctx.state().contacts, dtype=bool).copy()
        if not recalibrate(ctx, ftok, tuple(getattr(res, "legs", ()))):
            return Outcome.failed(
                f"{c.describe()} refused, recalibration did not help", cause=Cause.REFUSED
            )
        landed = np.flatnonzero(np.asarray(ctx.state().contacts, dtype=bool) & ~before)
        if landed.size:
            # feet the plan had in the air were put down for the recalibration: the rest of
            # the plan starts from another stance
            return Outcome.failed(
                f"legs {landed.tolist()} put down to recalibrate before {c.describe()}: "
                "replan from the new stance",
                cause=Cause.STATE_CHANGED,
            )
        res = send(ctx, c, ftok)
    if isinstance(res, str):
        # refused before moving: a failed suggestion, not the end of the run; the move planner
        # does not propose it again (the move reactor's retries bound the replans)
        if k < len(mplan.commands):
            ctx.exclude(mplan.commands[k], start_of(mplan, k))
        return Outcome.failed(
            f"the robot refused {c.describe()} before moving: {res}",
            cause=Cause.INVALID_COMMAND,
        )
    if res.status is Status.TIPPED:
        raise Tipped(f"the robot tipped executing {c.describe()}")
    if res.status.success or res.status is Status.SLIPPED:
        unstrain(ctx, ftok, res)
    if res.status.success:
        moved = maintain(ctx, ftok)
        if moved:
            return Outcome.failed(moved, cause=Cause.STATE_CHANGED)
    if res.status is Status.SLIPPED:
        # the command ran but a wheel slid: replan from the actual state
        return Outcome.failed(
            f"{c.describe()} slipped: {getattr(res, 'message', '')}", cause=Cause.STATE_CHANGED
        )
    if not res.status.success:
        if k < len(mplan.commands):
            ctx.exclude(mplan.commands[k], start_of(mplan, k))
        if res.status in _ABORTS:
            relax(ctx, ftok, getattr(res, "message", ""))
        return Outcome.failed(
            f"{c.describe()}: {res.status.value} {getattr(res, 'message', '')}",
            cause=Cause.COMMAND_FAILED,
        )
    return None


def start_of(mplan: MovePlan, k: int) -> Stance:
    """The stance command ``k`` of ``mplan`` was planned to start from."""
    if 0 < k <= len(mplan.stances):
        return mplan.stances[k - 1]
    return mplan.start


def dry_run_check(
    ctx: RunContext, goal: CommandsGoal, commands: list[cmd.Command]
) -> tuple[list, Outcome | None]:
    """Run ``commands`` in :func:`athlete_opt.sim.dry_run` from the plan's start stance.

    The physics runs on the executive's own terrain knowledge (``goal.terrain``: the fused
    camera map; cells never seen are given the median known height). Returns the per-command
    outcomes and None when every command ends OK; else the outcomes so far and the failed
    outcome (cause ``dry_run_failed``): the failing command is not proposed again, and the
    suggestion is replanned without the operator seeing it. Each dry run is logged on the
    commands timeline (predicate ``dry_run``).
    """
    from athlete_opt.sim import dry_run

    terrain = _filled(goal.terrain)
    with ctx.timed("cspace"):
        try:
            res = dry_run(ctx.robot, terrain, goal.plan.start, commands, seed=0)
        except InvalidInput as exc:  # the simulator refuses a command or the stance
            res = None
            why = f"the dry run refused the suggestion: {exc}"
    ctx.dry_runs["suggestions"] += 1
    outcomes = [] if res is None else list(res.outcomes)
    ok = res is not None and res.success
    if res is not None and not ok:
        bad = res.outcomes[-1]
        why = f"{bad.command.describe()} fails in the dry run: {physics_line(bad)}: {bad.message}"
    ctx.db.post(
        "commands",
        "dry_run",
        {
            "n": len(commands),
            "run": len(outcomes),
            "status": "ok" if ok else (res.status.value if res is not None else "refused"),
            "outcomes": [physics_line(o) for o in outcomes],
        },
        owner="cspace",
        parent=goal.token,
        status=TokenStatus.ACHIEVED if ok else TokenStatus.FAILED,
    )
    if ok:
        return outcomes, None
    ctx.dry_runs["failed"] += 1
    k = max(0, len(outcomes) - 1)
    if res is not None:
        ctx.dry_runs["commands_failed"] += 1
    if k < len(goal.plan.commands):
        # the move planner must find another way from there
        ctx.exclude(goal.plan.commands[k], start_of(goal.plan, k))
    return outcomes, Outcome.failed(why, cause=Cause.DRY_RUN_FAILED)


def _filled(t: Terrain) -> Terrain:
    """``t`` with its unknown cells at the median known height (the dry run needs a floor)."""
    z = np.asarray(t.elevation, dtype=float)
    unknown = ~np.isfinite(z)
    if not unknown.any():
        return t
    return t.with_elevation(np.where(unknown, float(np.nanmedian(z)), z))


def refine(
    ctx: RunContext,
    commands: list[cmd.Command],
    stances: list[Stance],
    start: Stance,
    terrain: Terrain,
) -> tuple[list[cmd.Command], list[str]] | Outcome:
    """Joint trajectories for the steps (a ``JointMove`` each); other commands pass through.

    Returns the commands and a note per trajectory, or the failed outcome of the first step
    with no trajectory (that step is not proposed again).
    """
    if not ctx.settings.plan_trajectories:
        return list(commands), []
    from athlete_opt import trajectory

    out, notes = [], []
    prev = start
    for c, st in zip(commands, stances, strict=True):
        if isinstance(c, cmd.Step):
            with ctx.timed("cspace"):
                tr = trajectory.plan_step(ctx.robot, prev, c.leg, np.asarray(c.target), terrain)
            if not tr.status.success:
                ctx.exclude(c, prev)  # do not propose this step again from there
                return Outcome.failed(
                    f"no trajectory for {c.describe()}: "
                    f"{tr.status.value} {getattr(tr, 'message', '')}"
                )
            out.append(tr.as_command())
            notes.append(f"{c.describe()} as a {tr.t[-1]:.1f} s joint trajectory")
        else:
            out.append(c)
        prev = st
    return out, notes


def relax(ctx: RunContext, ftok: int, message: str = "") -> None:
    """After an aborted command: relieve the strained legs before replanning.

    An aborted command leaves the servos pushing towards a pose the robot did not reach, the
    wheels holding the tangential load by friction, and perhaps a foot in the air. The
    references are moved to the measured pose; then feet left off the ground are put down
    (``Recalibrate`` lifts a leg and lowers it until it touches), and each standing leg whose
    joint the failure names (a torque limit) is lifted and put down again, which lets its
    wheel and joints unload.
    """
    q = np.asarray(ctx.state().q, dtype=float)
    legs_all = tuple(range(6))
    qq = np.concatenate([q[ctx.robot.q_indices(i)] for i in legs_all])
    # a servo pushed past its limit by the aborted command reads just beyond it: hold at the
    # limit (the simulator refuses a target outside the URDF limits before anything moves)
    limits = [ctx.robot.leg_limits(i) for i in legs_all]
    qq = np.clip(
        qq, np.concatenate([lo for lo, _ in limits]), np.concatenate([hi for _, hi in limits])
    )
    hold = cmd.JointMove(
        legs=legs_all,
        t=np.array([0.0, 1.0]),
        q=np.vstack([qq, qq]),
        label="relax after an aborted command",
    )
    ctx.replan("cspace", "command_failed", "relax the servos and unload the strained legs")
    res = send(ctx, hold, ftok)
    state = ctx.state() if isinstance(res, str) else res.state
    contacts = np.asarray(state.contacts, dtype=bool)
    named = {int(m) for m in re.findall(r"leg(\d)_", message)}
    down = tuple(int(i) for i in np.flatnonzero(~contacts))
    strained = tuple(sorted(i for i in named if contacts[i]))
    if down:
        send(ctx, cmd.Recalibrate(legs=down), ftok)
    spared = tuple(i for i in strained if not cannot_spare(ctx, (i,)))
    if len(spared) < len(strained):
        ctx.replan(
            "cspace",
            "command_failed",
            f"strained legs {sorted(set(strained) - set(spared))} not lifted: the stance "
            "cannot spare them",
        )
    if spared:
        send(ctx, cmd.Recalibrate(legs=spared), ftok)


def strained_legs(ctx: RunContext, state: LinkState) -> list[tuple[int, float]]:
    """Legs of a six-foot stance working above ``strain_threshold``, most strained first."""
    tau = getattr(state, "tau", None)
    if tau is None or not np.all(state.contacts):
        return []
    ratio = utilization(ctx.robot, np.asarray(tau, dtype=float))
    per_leg = [float(ratio[ctx.robot.v_indices(i)].max()) for i in range(6)]
    out = [(i, r) for i, r in enumerate(per_leg) if r > ctx.settings.strain_threshold]
    return sorted(out, key=lambda t: -t[1])


def unstrain(ctx: RunContext, ftok: int, res: LinkResult) -> None:
    """Lift and put down the legs a command left strained (internal forces), if any."""
    strained = [(i, r) for i, r in strained_legs(ctx, res.state) if not cannot_spare(ctx, (i,))]
    if not strained:
        return
    what = ", ".join(f"leg {i} at {r:.2f}" for i, r in strained)
    _offer_lift(
        ctx,
        ftok,
        tuple(i for i, _ in strained),
        f"standing legs strained ({what} of their torque limits, internal forces from the "
        "last command): lift and put them down to release them",
        f"release strained legs: {what}",
    )


def _offer_lift(ctx: RunContext, ftok: int, legs: tuple[int, ...], why: str, note: str) -> None:
    """Offer the operator a ``Recalibrate`` of ``legs`` (``why``), and send it if approved."""
    rc = cmd.Recalibrate(legs=legs)
    d = ctx.review(Suggestion([rc], [why], level="cspace"))
    if d.action is Action.REJECT:
        return
    ctx.replan("cspace", "state_changed", note)
    send(ctx, rc, ftok)


def put_down(ctx: RunContext, ftok: int, keep: tuple[int, ...] = ()) -> tuple[int, ...]:
    """Put down the feet in the air (but ``keep``) before a leg is lifted; the legs sent.

    A stance with feet in the air (a roll with legs lifted, an aborted step) spares a leg far
    less than the same stance with every foot down: base camp seed 4 was refused a
    recalibration of leg 0 on four feet (legs 1 and 3 a few cm above the ground), where the
    rigid model needs 2.85 x an effort limit without leg 0 and the simulator, placed in that
    stance, saturates leg 5's knee and aborts the lift; with legs 1 and 3 down the model
    needs 0.97 x. ``Recalibrate`` of a leg in the air lowers it until it touches (and
    re-zeroes its sensor on the way); a drifted sensor refuses every other command, so this
    is the only way to a better stance before the lift. Legs in ``keep`` (the ones about to
    be recalibrated) are left to their own recalibration.
    """
    contacts = np.asarray(ctx.state().contacts, dtype=bool)
    legs = tuple(int(i) for i in np.flatnonzero(~contacts) if int(i) not in keep)
    if not legs:
        return ()
    ctx.replan("cspace", "refused", f"put down legs {list(legs)} before lifting legs {list(keep)}")
    send(ctx, cmd.Recalibrate(legs=legs), ftok)
    return legs


def drifted_legs(ctx: RunContext) -> list[tuple[int, float]]:
    """Legs of a six-foot stance whose sensors drifted past ``recalibrate_drift``, worst first.

    The drift is the sensed force less the vertical force the leg's joint torques hold
    (:func:`athlete_opt.executive.drift.estimated_drift`); empty when the setting is off, the
    robot reports no sensed forces or a foot is in the air.
    """
    limit = ctx.settings.recalibrate_drift
    state = ctx.state()
    sensed = getattr(state, "sensed_forces", None)
    if limit is None or sensed is None or not np.all(state.contacts):
        return []
    drift = estimated_drift(ctx.robot, state.q, state.tau, sensed)
    # a sensor re-zeroed a few commands ago has not drifted that far since: the estimate is
    # off on this stance (a wheel touching far off its foot frame), do not lift it again
    recent = {
        leg
        for c in ctx.executed[-RECENT_COMMANDS:]
        if isinstance(c, cmd.Recalibrate)
        for leg in c.legs
    }
    out = [(int(i), float(drift[i])) for i in range(6) if abs(drift[i]) > limit and i not in recent]
    return sorted(out, key=lambda t: -abs(t[1]))


def maintain(ctx: RunContext, ftok: int) -> str:
    """Recalibrate the drifted legs (:func:`drifted_legs`), unloading them first if need be.

    The motors refuse every command once a sensor has drifted past their threshold, wherever
    the robot then stands: on four feet, with a neighbour's knee at its limit, the drifted leg
    cannot be lifted (base camp seed 4); and once they refuse, no chassis shift can be sent
    either. Re-zeroing it earlier, after a command that leaves six feet down and the stance
    able to spare the leg (:func:`cannot_spare` at :data:`SPARE_UTILIZATION`), keeps that
    refusal from coming. A drifted leg the stance cannot spare (a rough stretch where every
    stance needs more than the motors give to lift it: base camp seeds 2, 7, 9) is unloaded
    first by a chassis shift (:func:`unload`), while the motors still obey.

    Returns:
        '' when the plan goes on from the stance it planned; else why the next plan must
        start from the stance the robot now stands in (a shift it could not shift back).
    """
    due = drifted_legs(ctx)
    drifted = [(i, f) for i, f in due if not cannot_spare(ctx, (i,))]
    if drifted:
        what = ", ".join(f"leg {i} by {f:+.0f} N" for i, f in drifted)
        _offer_lift(
            ctx,
            ftok,
            tuple(i for i, _ in drifted),
            f"force sensors drifting ({what}, from the joint torques): recalibrate them while "
            "the stance can spare them, before the motors refuse commands",
            f"recalibrate drifting sensors: {what}",
        )
    spared = {i for i, _ in drifted}
    unspared = [(i, f) for i, f in due if i not in spared and not _recently_unloaded(ctx, i)]
    if not unspared or not np.all(ctx.state().contacts):
        return ""
    return unload(ctx, ftok, *unspared[0])


def _recently_unloaded(ctx: RunContext, leg: int) -> bool:
    """Whether an unloading shift of ``leg`` was sent within the last ``RECENT_COMMANDS``."""
    n = len(ctx.executed)
    return any(
        t.params.get("leg") == leg
        and t.params.get("sent")
        and n - t.params["at"] <= RECENT_COMMANDS
        for t in ctx.db.tokens(timeline="commands", predicate="unload")
    )


def unload(ctx: RunContext, ftok: int, leg: int, drift: float = math.nan) -> str:
    """Shift the chassis so that ``leg`` can be lifted, recalibrate it, and shift back.

    The shift is :func:`athlete_opt.executive.drift.unloading_shift` on the measured stance
    and the camera map (the due leg lifted within :data:`SPARE_UTILIZATION` of the effort
    limits in the best force distribution, aiming at
    :data:`~athlete_opt.executive.drift.UNLOAD_UTILIZATION`; the path the robot flies checked
    as the planner checks it). The
    operator is offered the shift, the ``Recalibrate`` and the shift back; each result is on
    the plan log (``commands``/``unload``). After the shift the measured stance must spare
    the leg (:func:`cannot_spare` at :data:`SPARE_UTILIZATION`) before it is lifted. The
    shift back is sent when its path checks from the stance the robot then stands in.

    Returns:
        '' when the robot is back where the plan has it (or never left); else why the next
        plan must start from the stance it now stands in.
    """
    terrain = ctx.local
    if terrain is None:
        return ""
    with ctx.timed("cspace"):
        found = unloading_shift(
            ctx.robot,
            ctx.stance(),
            leg,
            terrain,
            limit=SPARE_UTILIZATION,
            margin=ctx.settings.margin,
            aim=UNLOAD_UTILIZATION,
        )
    log = {"leg": int(leg), "drift": float(drift), "found": found.summary()}
    log.update(at=len(ctx.executed), sent=False, shift=found.shift.tolist())
    if not found.success:
        ctx.db.post(
            "commands", "unload", log, owner="cspace", parent=ftok, status=TokenStatus.FAILED
        )
        return ""
    go = cmd.ShiftChassis(*map(float, found.shift))
    rc = cmd.Recalibrate(legs=(int(leg),))
    back = cmd.ShiftChassis(*map(float, -found.shift))
    d = ctx.review(
        Suggestion(
            [go, rc, back],
            [
                f"force sensor of leg {leg} drifting ({drift:+.0f} N, from the joint torques) "
                f"and the stance cannot spare it: {found.summary()}; recalibrate it there, "
                "before the motors refuse commands, and shift back"
            ],
            level="cspace",
        )
    )
    if d.action is Action.REJECT:
        log["result"] = f"operator rejected: {d.reason}"
        ctx.db.post(
            "commands", "unload", log, owner="cspace", parent=ftok, status=TokenStatus.FAILED
        )
        return ""
    ctx.replan("cspace", "state_changed", f"unload leg {leg} to recalibrate it: {found.summary()}")
    log["sent"] = True
    return _fly_unload(ctx, ftok, leg, (go, rc, back), log)


def _fly_unload(
    ctx: RunContext, ftok: int, leg: int, commands: tuple[cmd.Command, ...], log: dict
) -> str:
    """Send the unloading shift, the lift and the shift back (:func:`unload`); log each."""
    from athlete_opt.moves.shift_path import check_shift_path

    go, rc, back = commands
    res = send(ctx, go, ftok)
    if isinstance(res, str) or not res.status.success:
        why = res if isinstance(res, str) else f"{res.status.value} {getattr(res, 'message', '')}"
        log["result"] = f"{go.describe()} failed: {why}"
        ctx.db.post(
            "commands", "unload", log, owner="cspace", parent=ftok, status=TokenStatus.FAILED
        )
        if not isinstance(res, str) and res.status in _ABORTS:
            relax(ctx, ftok, getattr(res, "message", ""))
        return "" if isinstance(res, str) else f"the unloading shift failed: {why}"
    why_not = cannot_spare(ctx, (leg,))
    if why_not:
        log["result"] = f"shifted, not lifted: the measured stance still cannot spare it: {why_not}"
    else:
        lift = send(ctx, rc, ftok)
        ok = not isinstance(lift, str) and lift.status.success
        if ok:
            log["result"] = f"shifted and recalibrated leg {leg}"
        else:
            why = lift if isinstance(lift, str) else f"{lift.status.value} {lift.message}"
            log["result"] = f"shifted, {rc.describe()} failed: {why}"
            if not isinstance(lift, str) and lift.status in _ABORTS:
                relax(ctx, ftok, lift.message)
    path = check_shift_path(ctx.robot, ctx.stance(), back.delta)
    ret = send(ctx, back, ftok) if path.ok else path.message
    home = not isinstance(ret, str) and ret.status.success
    log["back"] = (
        "shifted back"
        if home
        else f"not shifted back: {ret if isinstance(ret, str) else ret.status.value}"
    )
    ctx.db.post(
        "commands",
        "unload",
        log,
        owner="cspace",
        parent=ftok,
        status=TokenStatus.ACHIEVED
        if log["result"].startswith("shifted and")
        else TokenStatus.FAILED,
    )
    if home:
        return ""
    return f"unloaded leg {leg} to recalibrate it and could not shift back: replan from here"


def recalibrate(ctx: RunContext, ftok: int, legs: tuple[int, ...] = ()) -> bool:
    """Offer a ``Recalibrate`` of the drifted ``legs`` (all six if the refusal named none).

    Only the named legs are lifted: lifting a sound leg on a stance that can barely spare one
    is a needless risk. When ``max_retries + 1`` recalibrations in a row have failed, the run
    stops (:class:`~athlete_opt.executive.signals.Stuck`): every command would be refused, and
    retrying shakes the robot until it tips. Feet in the air are put down first
    (:func:`put_down`); it stops at once when the stance then cannot spare a drifted leg at
    all (:func:`cannot_spare` past :data:`RECALIBRATE_UTILIZATION`): the lift would saturate
    the other legs' joints.
    """
    rc = cmd.Recalibrate(legs) if legs else cmd.Recalibrate()
    put_down(ctx, ftok, keep=rc.legs)
    why_not = cannot_spare(ctx, rc.legs, limit=RECALIBRATE_UTILIZATION)
    if why_not:
        # lifting the leg would saturate the others (and shake the robot) whatever the
        # distribution: stop at once rather than after max_retries failed lifts
        raise Stuck(
            f"the motors refuse every command (force-sensor drift on legs "
            f"{', '.join(map(str, rc.legs))}) and the stance cannot spare them for "
            f"{rc.describe()}: {why_not}; recalibrate by hand or move the robot by hand to "
            "easier ground"
        )
    d = ctx.review(
        Suggestion(
            [rc],
            ["motors refused the command: force sensors drifted; recalibrate and retry"],
            level="cspace",
        )
    )
    if d.action is Action.REJECT:
        return False
    ctx.replan("cspace", "refused", f"recalibrate and retry: {rc.describe()}")
    res = send(ctx, rc, ftok)
    if not isinstance(res, str) and res.status.success:
        ctx.recal_failures = 0
        return True
    ctx.recal_failures += 1
    why = (
        f"refused: {res}"
        if isinstance(res, str)
        else f"{res.status.value}: {getattr(res, 'message', '')}"
    )
    if ctx.recal_failures > ctx.settings.max_retries:
        raise Stuck(
            f"the motors refuse every command (force-sensor drift) and {rc.describe()} "
            f"failed {ctx.recal_failures} times in a row ({why}); the stance cannot spare the "
            "leg: recalibrate it by hand or move the robot by hand to easier ground"
        )
    if not isinstance(res, str) and res.status in _ABORTS:
        relax(ctx, ftok, getattr(res, "message", ""))
    return False


def inconsistent(
    ctx: RunContext, planned: Stance, nxt: cmd.Command, mplan: MovePlan, k: int
) -> str:
    """Why ``nxt`` can no longer be achieved from the actual state ('' if it can).

    A step: its target within the leg's reach from the measured chassis, the stance with the
    leg lifted statically stable. A chassis shift: the path the robot's shift controller flies
    from the measured stance (every planted leg keeping its foot and fork, within reach and
    the joint limits: :func:`~athlete_opt.moves.shift_path.check_shift_path`), which a plan
    checked from its predicted stance a few centimetres away may not be. Anything else: the
    chassis within 0.3 m of where the plan has it.
    """
    actual = ctx.stance()
    drift = float(np.linalg.norm(actual.chassis.translation - planned.chassis.translation))
    if isinstance(nxt, (cmd.Step, cmd.JointMove)):
        leg = nxt.leg if isinstance(nxt, cmd.Step) else nxt.legs[0]
        target = np.asarray(nxt.target) if isinstance(nxt, cmd.Step) else mplan.stances[k].feet[leg]
        try:
            ctx.robot.leg_ik(leg, actual.chassis, target)
        except SolveError as exc:
            return f"after drifting {drift:.2f} m the next step is out of reach: {exc}"
        lifted = actual.with_contacts([c and i != leg for i, c in enumerate(actual.contacts)])
        if ctx.margin(lifted) < 0.0:
            return f"after drifting {drift:.2f} m leg {leg} can no longer be lifted"
        if isinstance(nxt, cmd.JointMove) and drift > 0.05:
            return f"chassis drifted {drift:.2f} m: the joint trajectory is stale"
        return ""
    if drift > 0.3:
        return f"chassis drifted {drift:.2f} m from the plan"
    if isinstance(nxt, cmd.ShiftChassis):
        from athlete_opt.moves.shift_path import check_shift_path

        # at the limits (no hip-yaw margin): the margin covers the drift this check measures
        path = check_shift_path(ctx.robot, actual, nxt.delta, joint_margin=0.0)
        if not path.ok:
            return (
                f"after drifting {drift:.2f} m the next {nxt.describe()} cannot be flown from "
                f"the measured stance: {path.message}"
            )
    return ""
