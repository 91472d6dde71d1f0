"""The human operator in the loop: every suggested command is reviewed before it runs.

:class:`Operator.review` takes a :class:`Suggestion` (the commands the planners propose, their
rationale and the alternatives considered) and returns a :class:`Decision`: approve, approve a
modified list, reject with a reason, or change a goal (the route goal or waypoints).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from athlete_opt.commands import Command, from_dict
from athlete_opt.errors import AthleteOptError, InvalidInput, UnknownName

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
        physics: with the executive's ``dry_run``, what each command did in the dry-run
            physics (:class:`athlete_opt.sim.CommandOutcome`: status, per-leg torque ratio,
            slip, smallest support margin), one per command; empty otherwise.
    """

    commands: list[Command]
    rationale: list[str]
    level: str = "move"
    context: dict[str, Any] = field(default_factory=dict)
    physics: list[Any] = field(default_factory=list)

    def lines(self) -> list[str]:
        """Human-readable lines: one per command with its rationale and dry-run outcome."""
        out = []
        for k, c in enumerate(self.commands):
            why = self.rationale[k] if k < len(self.rationale) else ""
            out.append(f"{k + 1:2d}. {c.describe()}" + (f"   # {why}" if why else ""))
            if k < len(self.physics):
                out.append(f"      dry run: {physics_line(self.physics[k])}")
        return out


def physics_line(outcome: Any) -> str:
    """One line for a dry-run outcome: status, torque ratio, slip, support margin."""
    ratio = float(max(outcome.max_torque_ratio))
    return (
        f"{outcome.status.value}, max torque {ratio:.2f} of the limit, "
        f"{'SLIP' if outcome.slip else 'no slip'}, min margin {outcome.min_margin:.3f} m"
    )


@dataclass
class Decision:
    """The operator's answer.

    Attributes:
        action: approve / modify / reject / change_goal.
        commands: the commands to run (for ``MODIFY``; ``APPROVE`` runs the suggestion).
        reason: free text recorded in the plan database.
        goal: for ``CHANGE_GOAL``: ``{"goal_xy": (x, y)}`` (finite, metres), optionally with
            ``"waypoints": [(x, y), ...]`` that replace the run's remaining waypoints.
    """

    action: Action
    commands: list[Command] | None = None
    reason: str = ""
    goal: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        try:
            self.action = Action(self.action)
        except ValueError:
            valid = [a.value for a in Action]
            raise UnknownName("action", self.action, valid) from None
        if self.action is Action.MODIFY:
            if not self.commands:
                raise InvalidInput("a MODIFY decision needs the modified commands")
            bad = [c for c in self.commands if not isinstance(c, Command)]
            if bad:
                raise InvalidInput(f"a MODIFY decision lists commands, got {bad[0]!r}")
        if self.action is Action.CHANGE_GOAL:
            if not self.goal or "goal_xy" not in self.goal:
                raise InvalidInput("a CHANGE_GOAL decision needs goal={'goal_xy': (x, y)}")
            self.goal = dict(self.goal)
            self.goal["goal_xy"] = tuple(_finite_xy(self.goal["goal_xy"]))
            if "waypoints" in self.goal:
                try:
                    self.goal["waypoints"] = [_finite_xy(w) for w in self.goal["waypoints"]]
                except TypeError:
                    raise InvalidInput("waypoints must be a list of (x, y) [m]") from None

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
        """Change the route goal (``goal_xy=(x, y)``, optionally ``waypoints=[...]``)."""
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
                    if len(parts) != 3:
                        raise InvalidInput("two numbers")
                    return Decision.change_goal(
                        "operator changed the goal", goal_xy=(parts[1], parts[2])
                    )
                except InvalidInput:
                    self.print("usage: g X Y   (new route goal: two finite numbers in metres)")
                    continue
            if ans in ("e", "edit"):
                text = self.input("commands as JSON list: ")
                try:
                    return Decision.modify(_commands(text), "operator edited the commands")
                except AthleteOptError as exc:
                    self.print(f"could not read the commands: {exc}")
                    continue
            self.print("answer y, n, e or g X Y")


def _finite_xy(value: Any) -> tuple[float, float]:
    """``value`` as two finite floats [m].

    Raises:
        InvalidInput: anything else (NaN, inf, text, not two numbers).
    """
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(f"goal_xy must be two finite numbers [m], got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidInput(f"goal_xy must be two finite numbers [m], got {value!r}")
    return x, y


def _commands(text: str) -> list[Command]:
    """Commands from a JSON list of command dicts (what an operator pastes).

    Raises:
        InvalidInput: not JSON, nested too deeply, numbers too long to read, not a non-empty
            list of command dicts, or a command the dictionary rejects.
    """
    try:
        data = json.loads(text)
    except RecursionError:
        raise InvalidInput("the JSON is nested too deeply") from None
    except ValueError as exc:  # not JSON, or an integer with thousands of digits
        raise InvalidInput(f"not valid JSON: {exc}") from None
    if not isinstance(data, list) or not data or not all(isinstance(d, dict) for d in data):
        raise InvalidInput("give a non-empty JSON list of command objects")
    try:
        return [from_dict(d) for d in data]
    except (TypeError, ValueError, OverflowError, RecursionError) as exc:
        raise InvalidInput(f"not a valid command: {exc}") from None
