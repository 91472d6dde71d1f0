"""Alias of :mod:`athlete_opt.qp` (the QP backend wrapper moved there; not a stability concept)."""

from __future__ import annotations

from athlete_opt.qp import (
    DEFAULT_SETTINGS,
    QPOutcome,
    check_solver,
    constraint_violation,
    solve_qp_problem,
)

__all__ = [
    "DEFAULT_SETTINGS",
    "QPOutcome",
    "check_solver",
    "constraint_violation",
    "solve_qp_problem",
]
