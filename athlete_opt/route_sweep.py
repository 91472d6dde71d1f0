"""Old home of the swept route corridors: the code lives in :mod:`athlete_opt.route.sweep`.

Kept so that ``athlete_opt.route_sweep`` imports still work; new code imports from the
``athlete_opt.route`` package (:mod:`~athlete_opt.route.corridors`,
:mod:`~athlete_opt.route.layers`, :mod:`~athlete_opt.route.free_space`,
:mod:`~athlete_opt.route.bent`, :mod:`~athlete_opt.route.sweep`,
:mod:`~athlete_opt.route.polyline`).
"""

from athlete_opt.route.bent import _grid_path, _pull
from athlete_opt.route.bent import bent_corridor as _bent
from athlete_opt.route.corridors import DIR_OF as _DIR_OF
from athlete_opt.route.corridors import EIGHT as _EIGHT
from athlete_opt.route.corridors import FINE_RESOLUTION as _FINE_RESOLUTION
from athlete_opt.route.corridors import HALF_DIRS as _HALF_DIRS
from athlete_opt.route.corridors import Corridors as _Corridors
from athlete_opt.route.free_space import CellWindows as _CellWindows
from athlete_opt.route.free_space import cell_exits as _exits
from athlete_opt.route.free_space import cell_windows as _cell_windows
from athlete_opt.route.layers import _RISE_RADIUS
from athlete_opt.route.layers import fine_layers as _fine_layers
from athlete_opt.route.polyline import corridor_points
from athlete_opt.route.sweep import sweep_corridors as _corridors

__all__ = ["corridor_points"]

# the old private names, kept importable from here (named so no linter calls them unused)
_OLD_NAMES = (
    _DIR_OF,
    _EIGHT,
    _FINE_RESOLUTION,
    _HALF_DIRS,
    _RISE_RADIUS,
    _CellWindows,
    _Corridors,
    _bent,
    _cell_windows,
    _corridors,
    _exits,
    _fine_layers,
    _grid_path,
    _pull,
)
