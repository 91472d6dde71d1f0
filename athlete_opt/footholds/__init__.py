"""Where to put a foot and where to shift the chassis: paper Fig. 8 as small QPs.

- :func:`acceptable_regions` / :class:`RegionMap`: acceptable terrain (X) as convex polygons
  with a fitted plane each, cached per terrain.
- :func:`build_foothold_qp` / :func:`solve_foothold`: one foot's new position (R, S, D, X),
  verified on the terrain, by IK and by the contact-force QP.
- :func:`build_shift_qp` / :func:`solve_shift`: a chassis translation that lets a leg lift.
- :class:`FootholdProblem` / :class:`ShiftProblem`: the inputs, validated once;
  :func:`solve_foothold_problem` / :func:`solve_shift_problem` solve them.
- :class:`FootholdSolver` / :class:`ShiftSolver`: the same with held, warm-started QPs for loops.
"""

from __future__ import annotations

from athlete_opt.footholds.foothold import (
    FootholdAttempt,
    FootholdCandidate,
    FootholdResult,
    build_foothold_qp,
    solve_foothold,
    solve_foothold_problem,
)
from athlete_opt.footholds.problem import FootholdProblem, ShiftProblem
from athlete_opt.footholds.reach import clip_polygon, reach_polygon, reach_polygon_range
from athlete_opt.footholds.regions import Region, RegionMap, acceptable_regions
from athlete_opt.footholds.shift import (
    ShiftLinearization,
    ShiftResult,
    build_shift_qp,
    solve_shift,
    solve_shift_problem,
)
from athlete_opt.footholds.stable import StableSet, stable_set
from athlete_opt.footholds.warm import FootholdSolver, HeldQP, ShiftSolver

__all__ = sorted(
    [
        "FootholdAttempt",
        "FootholdCandidate",
        "FootholdProblem",
        "FootholdResult",
        "FootholdSolver",
        "HeldQP",
        "Region",
        "RegionMap",
        "ShiftLinearization",
        "ShiftProblem",
        "ShiftResult",
        "ShiftSolver",
        "StableSet",
        "acceptable_regions",
        "build_foothold_qp",
        "build_shift_qp",
        "clip_polygon",
        "reach_polygon",
        "reach_polygon_range",
        "solve_foothold",
        "solve_foothold_problem",
        "solve_shift",
        "solve_shift_problem",
        "stable_set",
    ]
)
