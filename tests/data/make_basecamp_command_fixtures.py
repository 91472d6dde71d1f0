"""Capture the robot's state before a command that fails in a base camp closed loop.

``python tests/data/make_basecamp_command_fixtures.py SEED MODE`` runs ``scenarios.base_camp(
seed=SEED)`` closed loop through the executive (AutoApprove operator, no C-space refinement, as
``benchmarks/bench_basecamp.py`` does; minutes of wall time) and stops at the first command
that fails as ``MODE`` says:

- ``jump``: a command the robot refuses (before moving, or ``UNREACHABLE`` from its
  controller's start) because its joint path jumps ~2 pi between two samples (a +-pi wrist
  joint taken past its limit);
- ``roll_torque``: a roll that aborts on a joint torque limit.

It writes ``basecamp_seedSEED_MODE.json`` (the command, the measured configuration ``q`` and
contacts, the servo references, the steering encoders' error, the mission time, the robot's
message) and ``basecamp_seedSEED_MODE_terrain.npz`` (the true terrain within 9 m of the
chassis, compressed): a test rebuilds the simulator there (``Simulator.reset`` keeps the
joint angles of ``q``) and replays the command's controller in seconds instead of minutes.
``tests/test_basecamp_seed8.py`` and ``tests/test_basecamp_seed6.py`` replay the ones captured
on main af2ede0.
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


class _Captured(BaseException):
    """Raised through the executive to stop the closed loop once the state is recorded."""


def capture(seed: int, mode: str) -> Path:
    """Run the closed loop of ``seed`` until a command fails as ``mode`` says; the JSON's path."""
    import athlete_opt as ao
    from athlete_opt import commands as cmd
    from athlete_opt import scenarios
    from athlete_opt.errors import InvalidInput
    from athlete_opt.executive import AutoApprove, Executive

    if mode not in ("jump", "roll_torque"):
        raise SystemExit(f"MODE must be jump or roll_torque, got {mode!r}")
    robot = ao.robot.AthleteModel.load()
    scene = scenarios.base_camp(seed=seed)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    execute = sim.execute
    stem = HERE / f"basecamp_seed{seed}_{mode}"

    def dump(c, st, why: str) -> None:
        q = np.asarray(st.q, dtype=float)
        rec = {
            "seed": seed,
            "command": json.loads(cmd.to_json([c]))[0],
            "q": q.tolist(),
            "contacts": [bool(b) for b in st.contacts],
            "q_ref": np.asarray(sim.q_ref, dtype=float).tolist(),
            "steering_error": np.asarray(sim.steering_error, dtype=float).tolist(),
            "t": float(st.t),
            "why": why,
        }
        buf = io.BytesIO()
        scene.terrain.crop(q[:2], 9.0).save(buf)
        buf.seek(0)
        with np.load(buf) as fields:
            np.savez_compressed(f"{stem}_terrain.npz", **dict(fields))
        Path(f"{stem}.json").write_text(json.dumps(rec, indent=1) + "\n")

    def recording(c, *args, **kwargs):
        st = sim.state()
        try:
            res = execute(c, *args, **kwargs)
        except InvalidInput as exc:
            if mode == "jump" and "jump between two samples" in str(exc):
                dump(c, st, str(exc))
                raise _Captured from None
            raise
        if mode == "jump" and "jump between two samples" in str(getattr(res, "message", "")):
            dump(c, st, res.message)
            raise _Captured
        if mode == "roll_torque" and isinstance(c, cmd.Roll) and res.status.value == "torque_limit":
            dump(c, st, res.message)
            raise _Captured
        return res

    sim.execute = recording
    ex = Executive(robot, sim, operator=AutoApprove(), log_path=None, plan_trajectories=False)
    try:
        ex.run(scene.goal_xy, satellite=scene.satellite)
    except _Captured:
        return Path(f"{stem}.json")
    raise SystemExit(f"seed {seed}: no command failed as {mode!r} says")


if __name__ == "__main__":
    print(capture(int(sys.argv[1]), sys.argv[2]))
