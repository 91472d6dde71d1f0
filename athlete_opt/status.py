"""The status every result carries: why a solve or a plan ended (after Drake's SolutionResult).

Iteration limits and timeouts are not "infeasible": a caller may retry with a larger budget.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Status"]


class Status(StrEnum):
    """Outcome of a solve, a plan or an execution. ``Status.OK`` is the only success."""

    OK = "ok"
    INFEASIBLE = "infeasible"  # the constraints admit no point
    ITERATION_LIMIT = "iteration_limit"  # the solver stopped on its iteration budget
    TIMEOUT = "timeout"  # the planner stopped on its time budget
    NODE_LIMIT = "node_limit"  # the search stopped on its expansion budget
    UNREACHABLE = "unreachable"  # a target is out of kinematic reach
    UNSTABLE = "unstable"  # the CoM leaves the support polygon (or no force equilibrium)
    TORQUE_LIMIT = "torque_limit"  # equilibrium needs a joint torque beyond its limit
    NEEDS_SHIFT = "needs_shift"  # the leg cannot be lifted before the chassis shifts
    NO_PATH = "no_path"  # a graph search found no path (start/goal blocked or disconnected)
    NO_REGION = "no_region"  # no acceptable terrain within reach
    COLLISION = "collision"  # every candidate collides
    SOLVER_ERROR = "solver_error"  # a backend failed unexpectedly (see the result's message)
    PARTIAL = "partial"  # a plan reaches part of its goal (see the result's failed goal)
    TIPPED = "tipped"  # execution: the robot tipped over
    SLIPPED = "slipped"  # execution: a foot slipped
    TRACKING_ERROR = "tracking_error"  # execution: joints did not follow the command
    REFUSED = "refused"  # execution: the motors refused the command (sensor drift)
    FAILED = "failed"  # execution: a random command failure
    OFF_MAP = "off_map"  # execution: the command would take (or took) a wheel off the map

    @property
    def success(self) -> bool:
        """True only for :attr:`OK`."""
        return self is Status.OK
