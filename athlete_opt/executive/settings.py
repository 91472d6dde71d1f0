"""The executive's settings, checked once, and the argument checkers it uses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from athlete_opt.errors import InvalidInput

__all__ = ["DEFAULT_MOVE_BUDGET", "Settings", "check_count", "check_number", "check_xy"]

DEFAULT_MOVE_BUDGET = 1500
"""Move-planner search expansions [-] a run may spend by default (``Settings.move_budget``):
ten move plans that exhaust their 150 expansions (an expansion costs up to ~0.35 s of CPU on
rough ground, so about 9 min of move planning at most). A traverse spends far less: the
move planner rolls most of it greedily, without expanding. Measured on base camp seeds 3, 5
and 9 (main 33b9b76): 19, 31 and 90 expansions over 48, 61 and 42 move plans (to x = 113,
62 and 87 m); the 0.5 m ledge closed loop 29 over 3."""


def check_number(
    value: Any,
    name: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a finite float in the interval from ``lo`` to ``hi``.

    Raises:
        InvalidInput: naming ``name`` and the interval, for anything else (NaN, inf, a bool,
            a string, out of range).
    """
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(f"{name} must be a number, got {value!r}") from None
    bad = (
        isinstance(value, (bool, np.bool_))
        or not math.isfinite(v)
        or v < lo
        or v > hi
        or (lo_open and v == lo)
        or (hi_open and v == hi)
    )
    if bad:
        bound = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        unit = f" {unit}" if unit else ""
        raise InvalidInput(f"{name} must be a finite number in {bound}{unit}, got {value!r}")
    return v


def check_count(value: Any, name: str, lo: int = 0) -> int:
    """``value`` as an int ``>= lo``.

    Raises:
        InvalidInput: a bool, a float, a string, or below ``lo``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidInput(f"{name} must be an integer >= {lo}, got {value!r}")
    if value < lo:
        raise InvalidInput(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


def check_xy(value: Any, name: str) -> np.ndarray:
    """``value`` as a finite ``(2,)`` point [m].

    Raises:
        InvalidInput: not two finite numbers (e.g. a place name such as ``"home"``).
    """
    try:
        xy = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(f"{name} must be a finite (x, y) in metres, got {value!r}") from None
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise InvalidInput(f"{name} must be a finite (x, y) in metres, got {value!r}")
    return xy


@dataclass(frozen=True)
class Settings:
    """What the executive was told; see :class:`~athlete_opt.executive.Executive` (checked).

    Attributes:
        horizon: chassis goals ahead along the route [m], > 0.
        move_horizon: chassis-plan length one move plan covers [m], > 0.
        margin: support margin required of every planned stance [m], >= 0.
        max_cycles: chassis goals of a run, or None (derived from the goal's distance).
        max_retries: replans a reactor attempts before failing its goal upward, >= 0.
        goal_tolerance: distance to the goal that counts as arrived [m], > 0.
        plan_trajectories: refine steps with the C-space planner.
        strain_threshold: torque utilisation that counts as strained, in (0, 1].
        reroute_gain: route hysteresis, in [0, 1).
        waypoint_tolerance: slack on an intermediate chassis goal [m], > 0.
        move_timeout: wall-clock limit of one move plan [s], > 0, or None (the default: the
            move planner's counted budget, 150 expansions, alone bounds it, so a run does
            not depend on the machine's load).
        chassis_time_limit: wall-clock limit of one chassis plan [s], > 0, or None (the
            chassis planner's default).
        dry_run: each suggestion is first run in a dry-run simulation.
        recalibrate_drift: force-sensor drift [N] (estimated from the joint torques) past
            which a leg is recalibrated after a command while the stance can spare it, > 0,
            or None (off: legs are recalibrated only when the motors refuse a command).
        move_nodes: search expansions one move plan may spend (the move planner's
            ``max_nodes``), >= 1.
        move_budget: search expansions all the move plans of a run may spend together, >= 1,
            or None (unbounded: only ``max_cycles`` times the reactors' retries bound the
            run). Counted, not timed: the same run stops at the same plan on any machine.
            The last plan gets what is left; once it is spent the run stops with
            ``TIMEOUT``.
    """

    horizon: float
    move_horizon: float = 4.0
    margin: float = 0.1
    max_cycles: int | None = None
    max_retries: int = 3
    goal_tolerance: float = 0.5
    plan_trajectories: bool = True
    strain_threshold: float = 0.6
    reroute_gain: float = 0.1
    waypoint_tolerance: float = 1.5
    move_timeout: float | None = None
    chassis_time_limit: float | None = None
    dry_run: bool = False
    recalibrate_drift: float | None = 150.0
    move_nodes: int = 150
    move_budget: int | None = DEFAULT_MOVE_BUDGET

    def __post_init__(self) -> None:
        pos = {"lo": 0.0, "lo_open": True}
        set_ = object.__setattr__
        set_(self, "horizon", check_number(self.horizon, "horizon", unit="m", **pos))
        set_(self, "move_horizon", check_number(self.move_horizon, "move_horizon", unit="m", **pos))
        set_(self, "margin", check_number(self.margin, "margin", lo=0.0, unit="m"))
        if self.max_cycles is not None:
            set_(self, "max_cycles", check_count(self.max_cycles, "max_cycles", lo=1))
        set_(self, "max_retries", check_count(self.max_retries, "max_retries", lo=0))
        set_(
            self,
            "goal_tolerance",
            check_number(self.goal_tolerance, "goal_tolerance", unit="m", **pos),
        )
        for name in ("plan_trajectories", "dry_run"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise InvalidInput(f"{name} must be True or False, got {getattr(self, name)!r}")
            set_(self, name, bool(getattr(self, name)))
        set_(
            self,
            "strain_threshold",
            check_number(self.strain_threshold, "strain_threshold", 0.0, 1.0, lo_open=True),
        )
        set_(
            self,
            "reroute_gain",
            check_number(self.reroute_gain, "reroute_gain", 0.0, 1.0, hi_open=True),
        )
        set_(
            self,
            "waypoint_tolerance",
            check_number(self.waypoint_tolerance, "waypoint_tolerance", unit="m", **pos),
        )
        if self.move_timeout is not None:
            limit = check_number(self.move_timeout, "move_timeout", unit="s", **pos)
            set_(self, "move_timeout", limit)
        if self.chassis_time_limit is not None:
            limit = check_number(self.chassis_time_limit, "chassis_time_limit", unit="s", **pos)
            set_(self, "chassis_time_limit", limit)
        if self.recalibrate_drift is not None:
            drift = check_number(self.recalibrate_drift, "recalibrate_drift", unit="N", **pos)
            set_(self, "recalibrate_drift", drift)
        set_(self, "move_nodes", check_count(self.move_nodes, "move_nodes", lo=1))
        if self.move_budget is not None:
            set_(self, "move_budget", check_count(self.move_budget, "move_budget", lo=1))
