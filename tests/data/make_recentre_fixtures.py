"""Capture the move planner's stuck states in base camp closed loops as small fixtures.

``python tests/data/make_recentre_fixtures.py SEED [CALL]`` runs ``scenarios.base_camp(seed=
SEED)`` closed loop through the executive (AutoApprove operator, no C-space refinement, as
``benchmarks/bench_basecamp.py`` does; minutes of wall time) and records every
:meth:`MovePlanner.plan` call of the move reactor that ends stuck (no command, or no progress
made). The first such call (or call number ``CALL``) is written as ``recentre_seedSEED.json``
(the stance's arrays, the chassis path, the excluded commands, the planner's arguments) and
``recentre_seedSEED_terrain.npz`` (the local terrain the call was given, whole: a cropped map
changes the plan; compressed). ``tests/test_moves_recentre.py`` replays them: one plan call
in seconds instead of a closed loop in minutes.
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


class _Captured(BaseException):
    """Raised through the executive to stop the closed loop once the call is recorded."""


def _record(stance, poses, terrain, exclude, margin, mplan) -> dict:
    """The plan call as plain data (and its terrain)."""
    return {
        "terrain": terrain,
        "data": {
            "chassis": stance.chassis.homogeneous.tolist(),
            "feet": stance.feet.tolist(),
            "contacts": [bool(c) for c in stance.contacts],
            "q": stance.q.tolist(),
            "com": stance.com.tolist(),
            "normals": stance.normals.tolist(),
            "poses": [[p.x, p.y, p.yaw] for p in poses],
            "exclude": json.loads(_to_json(exclude)),
            "margin": float(margin),
            "captured_status": mplan.status.value,
            "captured_failed_goal": mplan.failed_goal,
        },
    }


def stance_of(data: dict, robot):
    """The recorded stance of a fixture's ``data`` (what :func:`_record` wrote), on ``robot``."""
    import pinocchio as pin

    import athlete_opt as ao

    return ao.Stance(
        chassis=pin.SE3(np.array(data["chassis"])),
        feet=np.array(data["feet"]),
        contacts=np.array(data["contacts"]),
        q=np.array(data["q"]),
        com=np.array(data["com"]),
        normals=np.array(data["normals"]),
        robot=robot,
    )


def _to_json(commands) -> str:
    from athlete_opt import commands as cmd

    return cmd.to_json(list(commands))


def run_until(seed: int, pick) -> dict | None:
    """Run the closed loop of ``seed`` until ``pick`` records a move-plan call.

    ``pick(ctx, goal, stance, poses, mplan, k)`` sees every move-plan call (``k``: its 0-based
    number) and returns its record (which stops the closed loop there) or None.
    """
    import athlete_opt as ao
    from athlete_opt import scenarios
    from athlete_opt.executive import AutoApprove, Executive
    from athlete_opt.executive.reactors import move as mv

    original = mv.plan_moves
    out: list[dict] = []

    def recording(ctx, goal, stance, poses):
        mplan = original(ctx, goal, stance, poses)
        rec = pick(ctx, goal, stance, poses, mplan, recording.k)
        recording.k += 1
        if rec is not None:
            out.append(rec)
            raise _Captured  # enough: stop the closed loop here
        return mplan

    recording.k = 0
    mv.plan_moves = recording
    robot = ao.robot.AthleteModel.load()
    scene = scenarios.base_camp(seed=seed)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    ex = Executive(robot, sim, operator=AutoApprove(), log_path=None, plan_trajectories=False)
    try:
        ex.run(scene.goal_xy, satellite=scene.satellite)
    except _Captured:
        pass
    finally:
        mv.plan_moves = original
    return out[0] if out else None


def capture(seed: int, call: int | None = None) -> Path:
    """Run the closed loop of ``seed`` and write its stuck plan call; the JSON's path.

    ``call``: the 1-based move-plan call to record (None: the first that makes no progress).
    """

    def pick(ctx, goal, stance, poses, mplan, k):
        no_progress = not mplan.progress or mplan.progress[-1] <= 0.05
        if (call is None and no_progress and not mplan.commands) or k + 1 == call:
            return _record(stance, poses, goal.terrain, ctx.failed, ctx.settings.margin, mplan)
        return None

    rec = run_until(seed, pick)
    if rec is None:
        raise SystemExit(f"seed {seed}: no stuck move plan call")
    return write(seed, rec)


def write(seed: int, rec: dict) -> Path:
    """Write a recorded call as the fixture of ``seed``; the JSON's path."""
    rec["data"]["seed"] = seed
    out = HERE / f"recentre_seed{seed}.json"
    buf = io.BytesIO()
    rec["terrain"].save(buf)  # Terrain.save's fields, compressed (Terrain.load reads both)
    buf.seek(0)
    with np.load(buf) as fields:
        np.savez_compressed(HERE / f"recentre_seed{seed}_terrain.npz", **dict(fields))
    out.write_text(json.dumps(rec["data"], indent=1) + "\n")
    return out


if __name__ == "__main__":
    print(capture(int(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else None))
