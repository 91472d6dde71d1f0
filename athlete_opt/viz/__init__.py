"""Matplotlib figures of every layer. Each function returns the ``Axes`` (or ``Figure``) it drew.

Imported lazily by ``athlete_opt`` (``ao.viz``) so that matplotlib is not loaded at import time.
"""

from __future__ import annotations

from athlete_opt.viz.chassis import plot_chassis_plan
from athlete_opt.viz.footholds import (
    plot_contact_forces,
    plot_foothold,
    plot_shift,
    plot_utilization,
)
from athlete_opt.viz.moves import animate_move_plan, plot_move_plan
from athlete_opt.viz.route import plot_cost_grid, plot_route, plot_route_history
from athlete_opt.viz.sim import animate_side, plot_telemetry
from athlete_opt.viz.stance import plot_stance, plot_stance_side, plot_stance_top
from athlete_opt.viz.terrain import plot_terrain
from athlete_opt.viz.trajectory import (
    plot_joint_trajectory,
    plot_step,
    plot_step_clearance,
    plot_step_side,
)

__all__ = sorted(
    [
        "animate_move_plan",
        "animate_side",
        "plot_chassis_plan",
        "plot_contact_forces",
        "plot_cost_grid",
        "plot_foothold",
        "plot_joint_trajectory",
        "plot_move_plan",
        "plot_route",
        "plot_route_history",
        "plot_shift",
        "plot_stance",
        "plot_stance_side",
        "plot_stance_top",
        "plot_step",
        "plot_step_clearance",
        "plot_step_side",
        "plot_telemetry",
        "plot_terrain",
        "plot_utilization",
    ]
)
