"""Results of the move planner: :class:`MovePlan` (the commands) and :class:`RollOutcome`.

World frame: x forward, y left, z up [m]; progress ``s`` [m] along the chassis plan (see
:class:`~athlete_opt.moves.path.ChassisPath`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from athlete_opt.commands import Command, Roll, Step
from athlete_opt.moves.feasibility import margin_of
from athlete_opt.stance import Stance
from athlete_opt.status import Status

__all__ = ["MovePlan", "RollOutcome"]


@dataclass
class RollOutcome:
    """The maximum roll from a stance along the chassis plan (no search).

    Attributes:
        distance: progress rolled [m] (0 if the first increment is already blocked).
        commands: the Roll / Rotate commands (one per chassis-plan segment crossed).
        stances: the stance after each command.
        s_end: progress reached.
        blocked: why the roll stopped ("" if it reached the requested end).
        lifted_events: (leg, "lift"/"put_down", s) in order.
        impeded_legs: the legs whose impediment stopped the roll.
        margins: the smallest support margin [m] during each command (legs lifted included).
    """

    distance: float
    commands: list[Command]
    stances: list[Stance]
    s_end: float
    blocked: str
    lifted_events: list[tuple[int, str, float]] = field(default_factory=list)
    impeded_legs: tuple[int, ...] = ()
    margins: list[float] = field(default_factory=list)


@dataclass
class MovePlan:
    """A sequence of commands that follows a chassis plan.

    Attributes:
        status: ``OK`` if the end of the chassis plan was reached; ``PARTIAL`` if only part
            (the plan is the best prefix found); ``TIMEOUT`` / ``NODE_LIMIT`` if a budget ran
            out with nothing useful; ``NO_PATH`` if no move makes progress at all.
        commands: the commands, in order.
        stances: ``stances[k]`` is the stance after ``commands[k]``.
        rationale: one line per command saying why it was chosen.
        progress: chassis-plan progress [m] after each command.
        margins: smallest support margin [m] during each command: the five-foot stance of a
            swinging leg, every increment of a roll (lifted legs included).
        goal_progress: progress [m] of the end of the chassis plan.
        failed_goal: when not OK, the goal that failed and why (for the executive).
        nodes_expanded: search nodes whose children were generated.
        solve_time: wall time [s].
        start: the initial stance.
        message: the failed goal again, or "" when OK.
        evaluations: how many force QPs, foothold QPs, shift QPs and C-space step checks the
            plan needed (memoised ones not counted).
    """

    status: Status
    commands: list[Command]
    stances: list[Stance]
    rationale: list[str]
    progress: list[float]
    margins: list[float]
    goal_progress: float
    failed_goal: str | None
    nodes_expanded: int
    solve_time: float
    start: Stance
    message: str = ""
    evaluations: dict[str, int] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the plan reaches the end of the chassis plan."""
        return self.status is Status.OK

    @property
    def final_stance(self) -> Stance:
        """The stance after the last command (the start if there are none)."""
        return self.stances[-1] if self.stances else self.start

    def counts(self) -> dict[str, int]:
        """Number of commands of each kind."""
        out: dict[str, int] = {}
        for c in self.commands:
            out[c.kind] = out.get(c.kind, 0) + 1
        return out

    @property
    def rolled_distance(self) -> float:
        """Metres rolled (translations of Roll commands)."""
        return float(sum(c.distance for c in self.commands if isinstance(c, Roll)))

    @property
    def stepped_distance(self) -> float:
        """Metres stepped (horizontal foot displacement of the Step commands)."""
        total, prev = 0.0, self.start
        for c, st in zip(self.commands, self.stances, strict=True):
            if isinstance(c, Step):
                total += float(np.linalg.norm(st.feet[c.leg, :2] - prev.feet[c.leg, :2]))
            prev = st
        return total

    def min_margin(self) -> float:
        """Smallest support margin [m] over the whole plan (during every command)."""
        return min([margin_of(self.start), *self.margins])
