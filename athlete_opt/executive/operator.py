"""The human operator in the loop: every suggested command is reviewed before it runs.

:class:`Operator.review` takes a :class:`Suggestion` (the commands the planners propose, their
rationale and the alternatives considered) and returns a :class:`Decision`: approve, approve a
modified list, reject with a reason, or change a goal (the route goal or waypoints).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from athlete_opt.commands import Command, from_dict
from athlete_opt.errors import AthleteOptError, InvalidInput

__all__ = [
    "Action",
    "AutoApprove",
    "CallbackOperator",
    "ConsoleOperator",
    "Decision",
    "Operator",
    "ScriptedOperator",
    "Suggestion",
]


class Action(StrEnum):
    """What the operator decided."""

    APPROVE = "approve"
    MODIFY = "modify"
    REJECT = "reject"
    CHANGE_GOAL = "change_goal"


@dataclass
class Suggestion:
    """What the planners propose for the next execution.

    Attributes:
        commands: the commands, in order (each with ``describe()``).
        rationale: one line per command.
        level: the planner that produced them (``"move"``).
        context: anything else worth showing (the chassis goal, margins, alternatives: e.g.
            ``context["configurations"]`` the C-space planner considered).
    """

    commands: list[Command]
    rationale: list[str]
    level: str = "move"
    context: dict[str, Any] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """Human-readable lines: one per command with its rationale."""
        out = []
        for k, c in enumerate(self.commands):
            why = self.rationale[k] if k < len(self.rationale) else ""
            out.append(f"{k + 1:2d}. {c.describe()}" + (f"   # {why}" if why else ""))
        return out


@dataclass
class Decision:
    """The operator's answer.

    Attributes:
        action: approve / modify / reject / change_goal.
        commands: the commands to run (for ``MODIFY``; ``APPROVE`` runs the suggestion).
        reason: free text recorded in the plan database.
        goal: for ``CHANGE_GOAL``: ``{"goal_xy": (x, y)}`` and/or ``{"waypoints": [...]}``.
    """

    action: Action
    commands: list[Command] | None = None
    reason: str = ""
    goal: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        self.action = Action(self.action)
        if self.action is Action.MODIFY and not self.commands:
            raise InvalidInput("a MODIFY decision needs the modified commands")
        if self.action is Action.CHANGE_GOAL and not self.goal:
            raise InvalidInput("a CHANGE_GOAL decision needs goal={'goal_xy': ...}")

    @classmethod
    def approve(cls, reason: str = "") -> Decision:
        """Approve the suggestion as it is."""
        return cls(Action.APPROVE, reason=reason)

    @classmethod
    def reject(cls, reason: str) -> Decision:
        """Reject the suggestion; ``reason`` is recorded and the planners replan."""
        return cls(Action.REJECT, reason=reason)

    @classmethod
    def modify(cls, commands: Sequence[Command], reason: str = "") -> Decision:
        """Run ``commands`` instead of the suggestion."""
        return cls(Action.MODIFY, commands=list(commands), reason=reason)

    @classmethod
    def change_goal(cls, reason: str = "", **goal: Any) -> Decision:
        """Change the route goal (``goal_xy=(x, y)``) and/or ``waypoints=[...]``."""
        return cls(Action.CHANGE_GOAL, reason=reason, goal=goal)


class Operator:
    """Base class: override :meth:`review`."""

    def review(self, suggestion: Suggestion) -> Decision:  # pragma: no cover - interface
        """Decide on ``suggestion``."""
        raise NotImplementedError


class AutoApprove(Operator):
    """Approves everything (closed-loop demos and tests)."""

    def review(self, suggestion: Suggestion) -> Decision:
        """Decide on ``suggestion``."""
        return Decision.approve("auto-approved")


class CallbackOperator(Operator):
    """Calls ``fn(suggestion) -> Decision`` (notebooks, scripted tests)."""

    def __init__(self, fn: Callable[[Suggestion], Decision]) -> None:
        self.fn = fn

    def review(self, suggestion: Suggestion) -> Decision:
        """Decide on ``suggestion``."""
        d = self.fn(suggestion)
        if not isinstance(d, Decision):
            raise InvalidInput(f"the operator callback must return a Decision, got {d!r}")
        return d


class ScriptedOperator(Operator):
    """Answers from a list of decisions in turn, then approves (for tests and replays)."""

    def __init__(self, decisions: Sequence[Decision]) -> None:
        self.decisions = list(decisions)
        self.seen: list[Suggestion] = []

    def review(self, suggestion: Suggestion) -> Decision:
        """Decide on ``suggestion``."""
        self.seen.append(suggestion)
        if self.decisions:
            return self.decisions.pop(0)
        return Decision.approve("script exhausted: approve")


class ConsoleOperator(Operator):
    """Terminal review: shows each command and its rationale, asks ``y / n / e``.

    ``y`` approves, ``n`` rejects (asks for a reason), ``e`` edits: paste the commands as JSON
    (a list of command dicts), ``g X Y`` changes the route goal. ``input_fn``/``print_fn`` can be
    replaced (tests drive it with scripted answers).
    """

    def __init__(
        self,
        input_fn: Callable[[str], str] = input,
        print_fn: Callable[[str], None] = print,
    ) -> None:
        self.input = input_fn
        self.print = print_fn

    def review(self, suggestion: Suggestion) -> Decision:
        """Decide on ``suggestion``."""
        self.print(
            f"--- {suggestion.level} planner suggests {len(suggestion.commands)} command(s):"
        )
        for line in suggestion.lines():
            self.print(line)
        while True:
            ans = self.input("approve? [y]es / [n]o / [e]dit / [g]oal X Y: ").strip()
            if ans in ("", "y", "yes"):
                return Decision.approve("operator approved")
            if ans in ("n", "no"):
                return Decision.reject(self.input("reason: ").strip() or "operator rejected")
            if ans.startswith("g"):
                parts = ans.split()
                try:
                    x, y = float(parts[1]), float(parts[2])
                except (IndexError, ValueError):
                    self.print("usage: g X Y   (new route goal in metres)")
                    continue
                return Decision.change_goal("operator changed the goal", goal_xy=(x, y))
            if ans in ("e", "edit"):
                text = self.input("commands as JSON list: ")
                try:
                    cmds = [from_dict(d) for d in json.loads(text)]
                except (json.JSONDecodeError, TypeError, AthleteOptError) as exc:
                    self.print(f"could not read the commands: {exc}")
                    continue
                return Decision.modify(cmds, "operator edited the commands")
            self.print("answer y, n, e or g X Y")
