"""A physics dry run: what a list of commands does to the robot, before anyone approves it.

:func:`dry_run` builds a fresh :class:`~athlete_opt.sim.simulator.Simulator` on the terrain,
resets it in the given stance and executes the commands one by one at the simulator's full
speed, stopping at the first one that does not end ``OK`` (later commands are not run: the
robot would not be where they expect it). Each command gets a :class:`CommandOutcome`: its
status, the largest torque utilisation of each leg, whether a wheel slipped, the smallest
static support margin while it ran and the stance it left the robot in. The executive shows
these to the operator next to a suggestion.

The simulated robot is the default one of the simulator for ``seed`` (its reality gap: wheel
radius and steering errors, sensor drift); the same arguments give the same outcomes, bit for
bit.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from athlete_opt.commands import Command
from athlete_opt.errors import InvalidInput
from athlete_opt.robot import AthleteModel
from athlete_opt.sim.bounds import check_command
from athlete_opt.sim.simulator import Simulator
from athlete_opt.sim.state import ExecutionResult
from athlete_opt.stability import hull_margin
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["CommandOutcome", "DryRunResult", "dry_run"]


@dataclass(frozen=True, eq=False)
class CommandOutcome:
    """What one command did in the dry run.

    Attributes:
        command: the command.
        status: its execution status (``Status.OK`` or why not, see
            :class:`~athlete_opt.sim.state.ExecutionResult`).
        max_torque_ratio: ``(6,)`` largest ``|tau| / limit`` [-] over the joints of each leg
            and every control tick of the command (> 1 is impossible: the servos saturate).
        slip: a wheel slid farther than the simulator's ``limits.slip`` on the ground (or the
            status is ``SLIPPED``).
        min_margin: smallest static support margin [m] over the command: the signed distance
            of the centre of mass (xy) to the support polygon of the wheels in contact (> 0
            inside), sampled at the telemetry rate; ``-inf`` if no wheel touched the ground.
        stance: the measured stance after the command (feet by forward kinematics, contacts
            as sensed by the physics).
        duration: simulated time the command took [s].
        message: what happened, in words with figures (the execution's message).
    """

    command: Command
    status: Status
    max_torque_ratio: np.ndarray
    slip: bool
    min_margin: float
    stance: Stance
    duration: float
    message: str

    def __post_init__(self) -> None:
        r = np.array(self.max_torque_ratio, dtype=float, copy=True)
        r.flags.writeable = False
        object.__setattr__(self, "max_torque_ratio", r)

    @property
    def success(self) -> bool:
        """True only for ``Status.OK``."""
        return self.status is Status.OK

    def __repr__(self) -> str:
        return (
            f"CommandOutcome({self.status.name}, {self.command.describe()}, "
            f"duration={self.duration:.2f} s, max torque {float(self.max_torque_ratio.max()):.2f}, "
            f"min margin {self.min_margin:.3f} m, slip={self.slip})"
        )


@dataclass(frozen=True, eq=False)
class DryRunResult:
    """The outcome of :func:`dry_run`.

    Attributes:
        status: ``Status.OK`` if every command ended OK, else the status of the first one that
            did not (the last of ``outcomes``).
        outcomes: one :class:`CommandOutcome` per command run, in order; shorter than the
            command list when a command failed (the later ones were not run).
        final_stance: the measured stance at the end (after the last command run; the settled
            start stance when there were no commands).
        solve_time: wall-clock time [s] of the whole dry run (simulator set-up and reset
            included).
    """

    status: Status
    outcomes: list[CommandOutcome]
    final_stance: Stance
    solve_time: float

    @property
    def success(self) -> bool:
        """True only for ``Status.OK``."""
        return self.status is Status.OK

    @property
    def duration(self) -> float:
        """Simulated time [s] of the commands run."""
        return float(sum(o.duration for o in self.outcomes))

    def __repr__(self) -> str:
        return (
            f"DryRunResult({self.status.name}, {len(self.outcomes)} command(s) run, "
            f"simulated {self.duration:.1f} s in {self.solve_time:.1f} s)"
        )


def _min_margin(res: ExecutionResult) -> float:
    """Smallest support margin [m] over the telemetry samples of ``res``."""
    tel = res.telemetry
    best = np.inf
    for feet, contacts, com in zip(tel.feet, tel.contacts, tel.com, strict=True):
        best = min(best, hull_margin(feet[contacts], com))
    return float(best)


def dry_run(
    robot: AthleteModel,
    terrain: Terrain,
    stance: Stance,
    commands: Iterable[Command],
    seed: int = 0,
    dt: float | None = None,
) -> DryRunResult:
    """Execute ``commands`` from ``stance`` in a fresh simulator and report what each does.

    Args:
        robot: the robot model.
        terrain: the ground truth to run on.
        stance: where the robot starts (its wheels on ``terrain``).
        commands: the commands, executed in order until the first one that does not end OK.
        seed: the simulator's seed (its reality gap and sensor drift).
        dt: integration step [s] (``None``: the simulator's default, 1 ms).

    Returns:
        The :class:`DryRunResult`.

    Raises:
        InvalidInput: ``commands`` is not an iterable of commands, or any argument the
            simulator refuses (robot, terrain, stance, seed, dt: see
            :class:`~athlete_opt.sim.simulator.Simulator` and ``reset``), or a command the
            simulator refuses (e.g. joint targets beyond the limits), named
            ``commands[i]``; the state-free checks (:func:`~athlete_opt.sim.bounds.check_command`)
            run on every command before anything is simulated.
    """
    wall0 = time.perf_counter()
    try:
        cmds = list(commands)
    except TypeError:
        raise InvalidInput(
            f"commands must be an iterable of Command, got {type(commands).__name__}"
        ) from None
    for i, c in enumerate(cmds):
        if not isinstance(c, Command):
            raise InvalidInput(f"commands[{i}] must be a Command, got {type(c).__name__}")
    sim = (
        Simulator(robot, terrain, seed=seed) if dt is None else Simulator(robot, terrain, dt, seed)
    )
    cap = sim.limits.max_duration
    for i, c in enumerate(cmds):  # every command checked before anything is simulated
        try:
            check_command(robot, c, cap)
        except InvalidInput as e:
            raise InvalidInput(f"commands[{i}] ({c.describe()}): {e}") from None
    final = sim.reset(stance).to_stance()
    outcomes: list[CommandOutcome] = []
    status = Status.OK
    legs = sim.servos.leg_slices
    for i, c in enumerate(cmds):
        try:
            res = sim.execute(c)
        except InvalidInput as e:  # a check that needs the robot's state (a roll's duration)
            raise InvalidInput(f"commands[{i}] ({c.describe()}): {e}") from None
        ratio = sim.last_torque_ratio
        final = res.state.to_stance()
        slipped = res.status is Status.SLIPPED or float(np.max(res.slip)) > sim.limits.slip
        outcomes.append(
            CommandOutcome(
                command=c,
                status=res.status,
                max_torque_ratio=np.array([ratio[legs[i]].max() for i in range(6)]),
                slip=bool(slipped),
                min_margin=_min_margin(res),
                stance=final,
                duration=float(res.duration),
                message=res.message,
            )
        )
        if res.status is not Status.OK:
            status = res.status
            break
    return DryRunResult(
        status=status,
        outcomes=outcomes,
        final_stance=final,
        solve_time=time.perf_counter() - wall0,
    )
