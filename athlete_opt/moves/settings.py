"""The move planner's settings and per-call budget, validated once, up front.

Every number is checked here (finite, in range, the right type) so that the planner's parts
can trust them; a bad value raises :class:`~athlete_opt.errors.InvalidInput` (or
:class:`~athlete_opt.errors.UnknownName` for a QP backend that is not installed) whose message
says what to change.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import qpsolvers

from athlete_opt.commands import Command
from athlete_opt.errors import InvalidInput, UnknownName

__all__ = ["MoveBudget", "MoveSettings"]


def _real(
    name: str,
    v: Any,
    lo: float = -math.inf,
    lo_open: bool = False,
    hi: float = math.inf,
    unit: str = "",
) -> float:
    """``v`` as a finite float with ``lo <= v`` (``lo < v`` if ``lo_open``) and ``v <= hi``."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise InvalidInput(f"{name} must be a number{unit}, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise InvalidInput(f"{name} must be finite{unit}, got {x}")
    if x < lo or (lo_open and x <= lo) or x > hi:
        lo_s = f"> {lo:g}" if lo_open else f">= {lo:g}"
        rng = lo_s if hi == math.inf else f"{lo_s} and <= {hi:g}"
        raise InvalidInput(f"{name} must be {rng}{unit}, got {x:g}")
    return x


def _count(name: str, v: Any, lo: int = 1, hi: int | None = None) -> int:
    """``v`` as an int in ``[lo, hi]`` (bools and floats refused)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise InvalidInput(f"{name} must be an integer >= {lo}, got {v!r}")
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise InvalidInput(f"{name} must be an integer {rng}, got {v}")
    return int(v)


@dataclass(frozen=True)
class MoveSettings:
    """What the move planner may do (see :class:`~athlete_opt.moves.MovePlanner` for each).

    Raises:
        InvalidInput: a number not finite or out of range, a count not a positive integer.
        UnknownName: ``solver`` is not an installed qpsolvers backend.
    """

    margin: float = 0.1
    p: int = 3
    branch: int = 6
    mu: float = 0.5
    ds: float = 0.05
    max_step: float = 0.0  # 0: the planner fills in 0.4 x wheel radius
    max_slope: float = math.radians(25.0)
    lift_clearance: float = 0.15
    max_lifted: int = 2
    belly_clearance: float = 0.15
    max_torque_ratio: float = 0.7
    lookahead: float = 0.5
    max_shift: float = 1.0
    step_pull: float = 2.0
    shift_joint_margin: float = 0.035
    solver: str = "proxqp"

    def __post_init__(self) -> None:
        m = " [m]"
        checks: dict[str, float | int | str] = {
            "margin": _real("margin", self.margin, 0.0, unit=m),
            "p": _count("p (foothold candidates per leg)", self.p),
            "branch": _count("branch (moves tried per node)", self.branch),
            "mu": _real("mu (friction coefficient)", self.mu, 0.0, lo_open=True),
            "ds": _real("ds (roll increment)", self.ds, 0.0, lo_open=True, hi=1.0, unit=m),
            "max_step": _real("max_step", self.max_step, 0.0, unit=m),
            "max_slope": _real(
                "max_slope", self.max_slope, 0.0, lo_open=True, hi=math.pi / 2, unit=" [rad]"
            ),
            "lift_clearance": _real("lift_clearance", self.lift_clearance, 0.0, unit=m),
            "max_lifted": _count("max_lifted (legs lifted at once)", self.max_lifted, 1, 3),
            "belly_clearance": _real("belly_clearance", self.belly_clearance, 0.0, unit=m),
            "max_torque_ratio": _real(
                "max_torque_ratio", self.max_torque_ratio, 0.0, lo_open=True, hi=1.0
            ),
            "lookahead": _real("lookahead", self.lookahead, 0.0, unit=m),
            "max_shift": _real("max_shift", self.max_shift, 0.0, lo_open=True, unit=m),
            "step_pull": _real("step_pull", self.step_pull, 0.0, lo_open=True, unit=" [1/m]"),
            "shift_joint_margin": _real(
                "shift_joint_margin", self.shift_joint_margin, 0.0, hi=0.5, unit=" [rad]"
            ),
        }
        if not isinstance(self.solver, str) or self.solver not in qpsolvers.available_solvers:
            raise UnknownName("solver", self.solver, sorted(qpsolvers.available_solvers))
        checks["solver"] = self.solver
        for k, v in checks.items():
            object.__setattr__(self, k, v)


@dataclass(frozen=True)
class MoveBudget:
    """One :meth:`~athlete_opt.moves.MovePlanner.plan` call's budget and goal test.

    The default budget counts (moves deep, nodes expanded), so the same input gives the same
    plan on any machine under any load; ``timeout`` [s] adds a wall-clock limit only when set.

    Raises:
        InvalidInput: a count not a positive integer, a number not finite or negative, an
            ``exclude`` entry that is not a command.
    """

    max_moves: int = 10
    max_nodes: int = 100
    timeout: float | None = None
    goal_tolerance: float = 0.05
    backtrack: bool = True
    exclude: tuple[Command, ...] = field(default_factory=tuple)
    settle_tolerance: float | None = 0.6

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_moves", _count("max_moves (search depth)", self.max_moves))
        object.__setattr__(self, "max_nodes", _count("max_nodes (expansions)", self.max_nodes))
        if self.timeout is not None:
            t = _real("timeout", self.timeout, 0.0, lo_open=True, unit=" [s] (or None)")
            object.__setattr__(self, "timeout", t)
        object.__setattr__(
            self, "goal_tolerance", _real("goal_tolerance", self.goal_tolerance, 0.0, unit=" [m]")
        )
        if not isinstance(self.backtrack, bool):
            raise InvalidInput(f"backtrack must be True or False, got {self.backtrack!r}")
        ex = self.exclude
        if isinstance(ex, (str, bytes, Command)) or not isinstance(ex, Sequence):
            raise InvalidInput(f"exclude must be a sequence of commands, got {ex!r}")
        ex = tuple(ex)
        for i, c in enumerate(ex):
            if not isinstance(c, Command):
                raise InvalidInput(f"exclude[{i}] must be a Command, got {c!r}")
        object.__setattr__(self, "exclude", ex)
        if self.settle_tolerance is not None:
            st = _real("settle_tolerance", self.settle_tolerance, 0.0, unit=" [m] (or None)")
            object.__setattr__(self, "settle_tolerance", st)
