"""athlete-opt: motion planning for ATHLETE-class six-legged wheel-on-leg robots.

Typical use::

    import athlete_opt as ao
    robot = ao.AthleteModel.load()
    terrain = ao.Terrain.ledge(height=0.5, distance=3.0)
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)

Subpackages (``stability``, ``footholds``, ``trajectory``, ``sim``, ``executive``, ``campaign``,
``viz``) and the planners are imported on first access, so ``import athlete_opt`` stays cheap.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from athlete_opt import commands, errors, geometry, status
from athlete_opt._version import __version__
from athlete_opt.geometry import Pose2
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

_LAZY_MODULES = {
    "campaign",
    "chassis",
    "executive",
    "footholds",
    "moves",
    "qp",
    "route",
    "sim",
    "stability",
    "trajectory",
    "viz",
}
_LAZY_NAMES = {
    "ChassisPlanner": "athlete_opt.chassis",
    "MovePlanner": "athlete_opt.moves",
    "RoutePlanner": "athlete_opt.route",
}


def _available(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


# Lazy names appear in __all__ only once their module has been written.
__all__ = sorted(
    [
        "AthleteModel",
        "Pose2",
        "Stance",
        "Status",
        "Terrain",
        "__version__",
        "commands",
        "errors",
        "geometry",
        "status",
        *(m for m in _LAZY_MODULES if _available(f"athlete_opt.{m}")),
        *(n for n, m in _LAZY_NAMES.items() if _available(m)),
    ]
)


def __getattr__(name: str) -> Any:
    if name in _LAZY_MODULES:
        return importlib.import_module(f"athlete_opt.{name}")
    if name in _LAZY_NAMES:
        return getattr(importlib.import_module(_LAZY_NAMES[name]), name)
    raise AttributeError(f"module 'athlete_opt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
