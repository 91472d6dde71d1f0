"""Figures of every layer (matplotlib) and a 3D viewer in the browser (viser).

Each ``plot_*`` function returns what it drew into: an ``Axes`` for the single-panel figures
(``plot_terrain``, ``plot_route``, ``plot_route_history``, ``plot_cost_grid``,
``plot_chassis_plan``, ``plot_foothold``, ``plot_shift``, ``plot_stance_top``,
``plot_stance_side``, ``plot_step_side``, ...; its figure is ``ax.figure``) and a ``Figure``
for the multi-panel ones (``plot_stance``, ``plot_telemetry``, ``plot_move_plan``,
``plot_contact_forces``, ...); each docstring's ``Returns`` says which. ``animate_*`` return a
``matplotlib.animation.FuncAnimation`` and write a GIF when given a path. :class:`Viewer`
(``ao.viz.Viewer(robot, terrain)``) serves a 3D scene; it needs the ``viser`` package (the
``viewer`` extra) and is imported on first use.

Imported lazily by ``athlete_opt`` (``ao.viz``) so that matplotlib is not loaded at import time.
``dir(ao.viz)`` lists the public names only (the submodules stay importable).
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
        "Viewer",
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


def __getattr__(name: str):
    if name == "Viewer":  # viser is imported only when the viewer is used
        from athlete_opt.viz.viewer import Viewer

        return Viewer
    raise AttributeError(f"module 'athlete_opt.viz' has no attribute {name!r}")


def __dir__() -> list[str]:
    return list(__all__)
