"""Static stability of a stance: support polygon, stability margin and contact forces.

- :func:`support_polygon` / :func:`support_margin`: geometry only (CoM over the hull of the
  feet in contact).
- :func:`contact_forces`: a QP over the contact forces with whole-body static equilibrium,
  friction cones and the joint torque limits; its :class:`ForceResult` says ``OK``,
  ``TORQUE_LIMIT`` or ``UNSTABLE``.
"""

from __future__ import annotations

from athlete_opt.qp import QPOutcome, solve_qp_problem
from athlete_opt.stability import qp  # noqa: F401  (alias of athlete_opt.qp)
from athlete_opt.stability.forces import (
    DEFAULT_MU,
    ForceResult,
    contact_forces,
    friction_pyramid,
    solve_contact_forces,
)
from athlete_opt.stability.problem import MAX_FACETS, ContactForceProblem
from athlete_opt.stability.support import hull_margin, support_margin, support_polygon

__all__ = sorted(
    [
        "DEFAULT_MU",
        "MAX_FACETS",
        "ContactForceProblem",
        "ForceResult",
        "QPOutcome",
        "contact_forces",
        "friction_pyramid",
        "hull_margin",
        "solve_contact_forces",
        "solve_qp_problem",
        "support_margin",
        "support_polygon",
    ]
)
