"""Move planner: the rolls, steps, chassis shifts and rotations that follow a chassis plan.

One concept per module:

- :mod:`.path`: the chassis plan as a path parameterized by progress ``s`` [m];
- :mod:`.settings`: the planner's settings and one call's counted budget, validated once;
- :mod:`.feasibility`: stability, torque, foothold and shift checks, memoised per stance;
- :mod:`.ground`: what the terrain lets a wheel do (roll on, be put down);
- :mod:`.roll`: the paper's maximum rollable distance with its lift / put-down schedule;
- :mod:`.generate`: Algorithm 1 (SELECT-GOOD-MOVES) at one search node;
- :mod:`.search`: depth-first chronological backtracking;
- :mod:`.plan`: the results (:class:`MovePlan`, :class:`RollOutcome`);
- :mod:`.planner`: :class:`MovePlanner`, which ties them together.
"""

from athlete_opt.moves.feasibility import Feasibility, margin_of
from athlete_opt.moves.generate import Move, MoveGenerator
from athlete_opt.moves.ground import GroundModel
from athlete_opt.moves.path import ROTATION_RADIUS, ChassisPath
from athlete_opt.moves.plan import MovePlan, RollOutcome
from athlete_opt.moves.planner import MovePlanner
from athlete_opt.moves.roll import RollModel
from athlete_opt.moves.settings import MoveBudget, MoveSettings

__all__ = sorted(
    [
        "ROTATION_RADIUS",
        "ChassisPath",
        "Feasibility",
        "GroundModel",
        "Move",
        "MoveBudget",
        "MoveGenerator",
        "MovePlan",
        "MovePlanner",
        "MoveSettings",
        "RollModel",
        "RollOutcome",
        "margin_of",
    ]
)
