"""C-space layer: collision-free, torque-feasible joint trajectories for steps, shifts and rolls.

Typical use::

    import athlete_opt as ao
    tr = ao.trajectory.plan_step(robot, stance, leg, target_xyz, terrain)
    tr.status, tr.t, tr.q, tr.v        # (N,), (N, nq), (N, nv): full-robot samples
    tr.as_command()                    # the JointMove the simulator executes

Modules: :mod:`.collision` (coal models against the terrain height field and the robot
itself), :mod:`.kinematics` (CasADi FK / Jacobians / gravity / RNEA from the Pinocchio model),
:mod:`.seed` (OMPL seeding of a swing), :mod:`.smooth` (CasADi trajectory optimization),
:mod:`.solver` (its NLP, generated once per leg shape and reused), :mod:`.compiled` and
:mod:`.spline_kernel` (its derivative blocks and terrain look-up as machine code, cached),
:mod:`.step` (:func:`plan_step`), :mod:`.shift` (:func:`plan_shift`), :mod:`.roll`
(:func:`plan_roll`), :mod:`.result` (the trajectory dataclasses).
"""

from __future__ import annotations

from athlete_opt.trajectory.collision import (
    LINKS,
    CollisionChecker,
    CollisionPair,
    CollisionReport,
    fill_unknown,
    terrain_heightfield,
    terrain_mesh,
    verify_configurations,
)
from athlete_opt.trajectory.kinematics import LegKinematics, base_matrix
from athlete_opt.trajectory.result import (
    JointTrajectory,
    RollTrajectory,
    ShiftTrajectory,
    StepTrajectory,
)
from athlete_opt.trajectory.roll import plan_roll
from athlete_opt.trajectory.seed import (
    PLANNERS,
    SeedPath,
    cartesian_line,
    line_collision,
    manipulability,
    plan_seed,
    solve_foot_pose,
    vertical_line,
)
from athlete_opt.trajectory.shift import min_jerk, plan_shift, track_feet
from athlete_opt.trajectory.smooth import (
    SOLVERS,
    ClearancePoint,
    SmoothResult,
    StepNLP,
    build_step_nlp,
    check_smooth_options,
    clearance_points,
    clearance_violations,
    seed_timing,
    smooth_step,
    solve_step_nlp,
)
from athlete_opt.trajectory.solver import StepSolver, TerrainWindow, get_step_solver, terrain_window
from athlete_opt.trajectory.step import (
    check_step_target,
    get_checker,
    get_kinematics,
    plan_step,
    stance_torque_check,
)

__all__ = sorted(
    [
        "LINKS",
        "PLANNERS",
        "SOLVERS",
        "ClearancePoint",
        "CollisionChecker",
        "CollisionPair",
        "CollisionReport",
        "JointTrajectory",
        "LegKinematics",
        "check_step_target",
        "RollTrajectory",
        "SeedPath",
        "ShiftTrajectory",
        "SmoothResult",
        "StepNLP",
        "StepSolver",
        "StepTrajectory",
        "TerrainWindow",
        "base_matrix",
        "build_step_nlp",
        "check_smooth_options",
        "cartesian_line",
        "line_collision",
        "vertical_line",
        "clearance_points",
        "clearance_violations",
        "fill_unknown",
        "get_checker",
        "get_kinematics",
        "get_step_solver",
        "manipulability",
        "min_jerk",
        "plan_roll",
        "plan_seed",
        "plan_shift",
        "plan_step",
        "seed_timing",
        "smooth_step",
        "solve_foot_pose",
        "solve_step_nlp",
        "stance_torque_check",
        "terrain_heightfield",
        "terrain_mesh",
        "terrain_window",
        "track_feet",
        "verify_configurations",
    ]
)
