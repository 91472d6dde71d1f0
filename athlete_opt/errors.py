"""Exceptions raised by athlete-opt.

Definition errors (bad arguments, unknown names) derive from :class:`InvalidInput`;
solve failures derive from :class:`SolveError`. Every exception derives from
:class:`AthleteOptError`, so ``except ao.errors.AthleteOptError`` catches all of ours.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "AthleteOptError",
    "Infeasible",
    "InvalidInput",
    "NoSolutionFound",
    "OffMap",
    "SolveError",
    "UnknownName",
    "Unreachable",
]


class AthleteOptError(Exception):
    """Base class of every exception raised by athlete-opt."""


class InvalidInput(AthleteOptError, ValueError):
    """An argument has the wrong shape, type, range or is not finite."""


class UnknownName(InvalidInput, KeyError):
    """A leg, joint or frame name (or index) that does not exist.

    Attributes:
        name: the name that was asked for.
        valid: the names that would have been accepted.
    """

    def __init__(self, kind: str, name: object, valid: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(str(v) for v in valid)
        shown = ", ".join(self.valid[:12]) + (" ..." if len(self.valid) > 12 else "")
        super().__init__(f"unknown {kind} {name!r}; valid {kind}s: {shown}")

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return str(self.args[0])


class OffMap(InvalidInput):
    """A query point or goal lies outside the terrain map."""


class SolveError(AthleteOptError):
    """A solver or planner failed to produce an answer."""


class NoSolutionFound(SolveError):
    """A backend returned no solution.

    Attributes:
        problem: the problem that was solved (e.g. a ``qpsolvers.Problem``), if any.
        raw: the backend's raw output, if any.
    """

    def __init__(self, message: str, problem: Any = None, raw: Any = None) -> None:
        super().__init__(message)
        self.problem = problem
        self.raw = raw


class Infeasible(SolveError):
    """The problem has no feasible point (e.g. an empty constraint set)."""


class Unreachable(SolveError):
    """A target is out of a leg's reach.

    Attributes:
        miss: distance [m] by which the target is missed (0 if the failure is a joint limit).
    """

    def __init__(self, message: str, miss: float = 0.0) -> None:
        super().__init__(message)
        self.miss = float(miss)
