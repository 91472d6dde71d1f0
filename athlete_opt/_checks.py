"""Argument checkers shared by the feasibility core (one place for each check).

Each returns the checked value in its normal form or raises
:class:`~athlete_opt.errors.InvalidInput` with a message that says what to change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from athlete_opt.errors import InvalidInput

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

#: Largest length [m] a margin, lift, clearance or shift may have (the robot is ~3 m across).
MAX_LENGTH = 100.0
#: Largest weight [1/m] or torque ratio [-] accepted.
MAX_WEIGHT = 1e6
#: Largest friction coefficient accepted [-].
MAX_MU = 100.0

__all__ = [
    "MAX_LENGTH",
    "MAX_MU",
    "MAX_WEIGHT",
    "check_mu",
    "check_stance",
    "finite",
    "positive_int",
    "unit_direction",
]


def finite(
    v: Any, name: str, nonneg: bool = False, positive: bool = False, at_most: float = math.inf
) -> float:
    """``v`` as a float; a real finite number (``>= 0`` / ``> 0`` if asked), ``|v| <= at_most``.

    ``at_most`` rejects absurd sizes (a 1e15 m margin): the QPs would be badly scaled.
    """
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise InvalidInput(f"{name} must be a finite number, got {v!r}")
    if not math.isfinite(v):
        raise InvalidInput(f"{name} must be a finite number, got {v!r}")
    if nonneg and v < 0.0:
        raise InvalidInput(f"{name} must be >= 0, got {v}")
    if positive and v <= 0.0:
        raise InvalidInput(f"{name} must be > 0, got {v}")
    if abs(v) > at_most:
        raise InvalidInput(f"{name} must be at most {at_most:g} in size, got {v}")
    return float(v)


def positive_int(v: Any, name: str) -> int:
    """``v`` as an int >= 1."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise InvalidInput(f"{name} must be an integer >= 1, got {v!r}")
    return int(v)


def unit_direction(direction: Sequence[float] | np.ndarray | None) -> np.ndarray:
    """A direction in the ground plane, ``(2,)`` or ``(3,)`` (z ignored), as a unit ``(2,)``.

    Huge components are scaled before the norm is taken (``(1e308, 1e308)`` is the diagonal,
    not an overflow to zero).
    """
    if direction is None:
        raise InvalidInput("direction must be a (2,) vector, e.g. (1.0, 0.0)")
    try:
        d = np.asarray(direction, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidInput(f"direction must be a finite (2,) vector, got {direction!r}") from None
    if d.shape not in ((2,), (3,)) or not np.all(np.isfinite(d)):
        raise InvalidInput(f"direction must be a finite (2,) vector, got {direction!r}")
    d = d[:2]
    big = float(np.max(np.abs(d)))
    if big > 1.0:  # scale first: the norm of (1e308, 1e308) overflows to inf
        d = d / big
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        raise InvalidInput("direction must be non-zero in the ground plane")
    return d / n


def check_stance(robot: AthleteModel, stance: Stance) -> None:
    """``stance`` must be a :class:`~athlete_opt.stance.Stance` of ``robot``'s model."""
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

    if not isinstance(robot, AthleteModel):
        raise InvalidInput(f"robot must be an AthleteModel, got {type(robot).__name__}")
    if not isinstance(stance, Stance):
        raise InvalidInput(f"stance must be a Stance, got {type(stance).__name__}")
    if stance.robot.model.nq != robot.model.nq:
        raise InvalidInput("the stance belongs to a robot with a different model")


def check_mu(mu: float | np.ndarray | None) -> float | np.ndarray | None:
    """Friction: None (the terrain's), a number >= 0 or a ``(6,)`` array (NaN: no contact)."""
    if mu is None:
        return None
    try:
        m = np.asarray(mu, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"mu must be a number or a (6,) array, got {mu!r}") from None
    if m.ndim == 0:
        return finite(float(m), "mu (friction coefficient) [-]", nonneg=True, at_most=MAX_MU)
    if m.shape != (6,):
        raise InvalidInput(f"mu must be a number or a (6,) array per foot, got shape {m.shape}")
    if np.any(m < 0.0) or np.any(m > MAX_MU):
        raise InvalidInput(f"mu must be >= 0 and finite per foot (NaN: unused), got {m}")
    return m.copy()
