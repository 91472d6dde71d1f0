"""Elevation grids: the terrain the robot walks and rolls on.

:class:`Terrain` (``terrain.py``) is the grid and its layers; its bases answer point queries
(``queries.py``), compute per-cell fields (``analysis.py``), derive new terrains
(``derived.py``), read and write files (``files.py``) and build the reference scenarios
(``generators.py``).
"""

from athlete_opt.terrain._common import _EDGE_TOL, FloatArray, Outside, PathLike
from athlete_opt.terrain.terrain import DEFAULT_FRICTION, Terrain, _rebuild

__all__ = ["Terrain"]
