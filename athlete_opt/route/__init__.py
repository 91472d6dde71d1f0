"""Route layer: A* over a coarse cost grid, the robot modelled as one point.

The top layer of the planning stack (paper, "Route Planner"). :class:`RoutePlanner` reads a
terrain (satellite or finer), cuts it into route cells about the robot's size, prices each
cell and each edge between neighbours by the expected crossing time (or distance, or energy)
and plans with A*; :class:`RoutePlan` is the result. One concept per module, imports running
down this list:

* :mod:`~athlete_opt.route.planner`: :class:`RoutePlanner` (construction, ``refine``,
  ``optimistic``, ``plan``);
* :mod:`~athlete_opt.route.plan`: :class:`RoutePlan`;
* :mod:`~athlete_opt.route.keep_out`: what keep-out discs close, which discs block;
* :mod:`~athlete_opt.route.cost_grid`: cost grids and directed edge costs per objective;
* :mod:`~athlete_opt.route.classes`: :class:`CellClass` and the cell classification;
* :mod:`~athlete_opt.route.cost_model`: :class:`RouteCostModel`, :class:`RouteThresholds`
  and the corridor prices;
* :mod:`~athlete_opt.route.cells`: the cell features (plane and quadratic fits);
* on fine (camera) terrain, the footprint's swept corridors:
  :mod:`~athlete_opt.route.sweep` (the sweep), :mod:`~athlete_opt.route.bent` (bent
  corridors), :mod:`~athlete_opt.route.free_space` (the cells' free parts),
  :mod:`~athlete_opt.route.layers` (per-sample rises, obstacles, bowls),
  :mod:`~athlete_opt.route.corridors` (the corridors as data),
  :mod:`~athlete_opt.route.polyline` (the route's points along them) and
  :mod:`~athlete_opt.route.clearance` (route points kept off the obstacles seen).
"""

from athlete_opt.route.cells import cell_features as _cell_features
from athlete_opt.route.classes import CellClass
from athlete_opt.route.cost_model import RouteCostModel, RouteThresholds
from athlete_opt.route.plan import RoutePlan
from athlete_opt.route.planner import AUTO_PYTHON_MAX_CELLS, DEFAULT_CELL_SIZE, RoutePlanner

__all__ = [
    "AUTO_PYTHON_MAX_CELLS",
    "DEFAULT_CELL_SIZE",
    "CellClass",
    "RouteCostModel",
    "RoutePlan",
    "RoutePlanner",
    "RouteThresholds",
]
