"""Capture the route maps a base camp closed loop builds from its cameras, up to a route failure.

``python tests/data/make_route_ridge_fixtures.py SEED OUT.npz [X_STOP]`` runs
``scenarios.base_camp(seed=SEED)`` closed loop through the executive (AutoApprove operator, no
C-space refinement, as ``benchmarks/bench_basecamp.py`` does) and records every camera map the
route map is refined with (:meth:`RoutePlanner.refine`: the terrain memory's local map and the
robot's place) and every route the route reactor asks for (start, goal, waypoints, keep-out
discs, the plan's status). It stops at the first route that is not found, or once the robot is
past ``x = X_STOP`` [m], and writes them all to ``OUT.npz`` (compressed): replaying the
refinements on ``RoutePlanner(scenarios.base_camp(seed=SEED).satellite)`` rebuilds the route
map the reactor planned on, in seconds instead of a closed loop in minutes.
"""

from __future__ import annotations

import io
import sys

import numpy as np


class _Captured(BaseException):
    """Raised through the executive to stop the closed loop."""


def capture(seed: int, out: str, x_stop: float = np.inf) -> dict:
    """Run the closed loop of ``seed``; the record (also written to ``out``)."""
    import athlete_opt as ao
    from athlete_opt import scenarios
    from athlete_opt.executive import AutoApprove, Executive
    from athlete_opt.executive import context as ctx_mod
    from athlete_opt.executive.reactors import route as rr

    locals_: list[tuple[bytes, np.ndarray]] = []
    plans: list[dict] = []
    orig_refine = ctx_mod.RunContext._refine_route_map
    orig_plan = rr.plan_route_relaxed

    def refine(self, local, here):
        buf = io.BytesIO()
        local.save(buf)
        locals_.append((buf.getvalue(), np.asarray(here, dtype=float).copy()))
        orig_refine(self, local, here)

    def plan(ctx, start, goal):
        discs = [tuple(map(float, d)) for d in ctx.blocked]
        got, dropped = orig_plan(ctx, start, goal)
        plans.append(
            {
                "start": np.asarray(start, dtype=float).tolist(),
                "goal": np.asarray(goal, dtype=float).tolist(),
                "waypoints": [list(map(float, w)) for w in ctx.waypoints[ctx.wp_done :]],
                "discs": discs,
                "n_refines": len(locals_),
                "status": got.status.value,
            }
        )
        print(f"[capture] route {len(plans)}: {got.status.value} from {start}", flush=True)
        if not got.status.success or float(start[0]) > x_stop:
            raise _Captured
        return got, dropped

    ctx_mod.RunContext._refine_route_map = refine
    rr.plan_route_relaxed = plan
    try:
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
        ctx_mod.RunContext._refine_route_map = orig_refine
        rr.plan_route_relaxed = orig_plan
    import json

    fields = {f"local_{i}": np.frombuffer(b, dtype=np.uint8) for i, (b, _) in enumerate(locals_)}
    fields["here"] = np.array([h for _, h in locals_]).reshape(-1, 2)
    fields["plans"] = np.frombuffer(json.dumps(plans).encode(), dtype=np.uint8)
    fields["seed"] = np.array(seed)
    np.savez_compressed(out, **fields)
    return {"plans": plans, "n_refines": len(locals_)}


def load(path: str):
    """``(locals, heres, plans, seed)`` of a capture: the Terrains, places, route requests."""
    import json

    from athlete_opt.terrain import Terrain

    with np.load(path) as f:
        n = sum(1 for k in f.files if k.startswith("local_"))
        terrains = [Terrain.load(io.BytesIO(f[f"local_{i}"].tobytes())) for i in range(n)]
        return terrains, f["here"], json.loads(f["plans"].tobytes()), int(f["seed"])


if __name__ == "__main__":
    x = float(sys.argv[3]) if len(sys.argv) > 3 else np.inf
    rec = capture(int(sys.argv[1]), sys.argv[2], x)
    print(rec["n_refines"], rec["plans"][-1])
