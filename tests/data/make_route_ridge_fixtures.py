"""Capture the route maps a base camp closed loop builds from its cameras, up to a route failure.

``python tests/data/make_route_ridge_fixtures.py SEED OUT.npz [X_STOP]`` runs
``scenarios.base_camp(seed=SEED)`` closed loop through the executive (AutoApprove operator, no
C-space refinement, as ``benchmarks/bench_basecamp.py`` does) and records every camera map the
route map is refined with (:meth:`RoutePlanner.refine`: the terrain memory's local map and the
robot's place) and every route the route reactor asks for (start, goal, waypoints, keep-out
discs, the plan's status). It stops at the first route that is not found, or once the robot is
past ``x = X_STOP`` [m], and writes them all to ``OUT.npz`` (compressed): replaying the
refinements on ``RoutePlanner(scenarios.base_camp(seed=SEED).satellite)`` rebuilds the route
map the reactor planned on, in seconds instead of a closed loop in minutes. :func:`compact`
writes the maps one route request saw as a small fixture (``basecamp_seed7_route_maps.npz``:
seed 7's request 44 on the session-9 corridors, ``x_min = 49.95``), read by
:func:`load_compact` (``tests/test_route_camera_map.py``).
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_recentre_fixtures import _Captured, run_until  # noqa: E402


def capture(seed: int, out: str, x_stop: float = np.inf) -> dict:
    """Run the closed loop of ``seed``; the record (also written to ``out``)."""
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
    try:  # the closed loop of make_recentre_fixtures, stopped by the route requests above
        run_until(seed, lambda *_: None)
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


def compact(path: str, out: str, plan: int, x_min: float) -> None:
    """Write the refinements route request ``plan`` of a capture saw, small, as a fixture.

    Only the camera maps reaching past ``x_min`` [m] (the others never touch the ridge's
    cells), clipped to ``x >= x_min``; heights in centimetres (int16, unseen: -32768), the
    friction and slippery layers as their values on the known samples (one per map when
    uniform).
    """
    import json

    terrains, heres, plans, seed = load(path)
    req = plans[plan]
    keep = [i for i in range(req["n_refines"]) if terrains[i].bounds[1] > x_min]
    fields: dict[str, np.ndarray] = {}
    for j, i in enumerate(keep):
        t = terrains[i]
        t = t.clip((max(x_min, t.bounds[0]), t.bounds[1], t.bounds[2], t.bounds[3]))
        z = np.asarray(t.elevation, dtype=float)
        q = np.where(np.isfinite(z), np.rint(z * 100.0), -32768).astype(np.int16)
        fields[f"z_{j}"] = q
        fields[f"origin_{j}"] = np.array(t.origin)
        fields[f"friction_{j}"] = np.unique(np.asarray(t.friction))
        fields[f"slippery_{j}"] = np.packbits(np.asarray(t.slippery))
        fields[f"here_{j}"] = heres[i]
    fields["resolution"] = np.array(terrains[0].resolution)
    fields["request"] = np.frombuffer(json.dumps(req).encode(), dtype=np.uint8)
    fields["seed"] = np.array(seed)
    np.savez_compressed(out, **fields)


def load_compact(path):
    """``(maps, heres, request, seed)`` of a :func:`compact` fixture."""
    import json

    from athlete_opt.terrain import Terrain

    with np.load(path) as f:
        res = float(f["resolution"])
        n = sum(1 for k in f.files if k.startswith("z_"))
        maps, heres = [], []
        for j in range(n):
            q = f[f"z_{j}"]
            fr = f[f"friction_{j}"]
            if fr.size != 1:
                raise ValueError("a fixture map with non-uniform friction")
            slip = np.unpackbits(f[f"slippery_{j}"], count=q.size).reshape(q.shape).astype(bool)
            z = np.where(q == -32768, np.nan, q / 100.0)
            maps.append(
                Terrain(
                    z,
                    res,
                    tuple(f[f"origin_{j}"].tolist()),
                    friction=np.full(q.shape, float(fr[0])),
                    slippery=slip,
                    name="observed",
                )
            )
            heres.append(f[f"here_{j}"])
        return maps, heres, json.loads(f["request"].tobytes()), int(f["seed"])


if __name__ == "__main__":
    x = float(sys.argv[3]) if len(sys.argv) > 3 else np.inf
    rec = capture(int(sys.argv[1]), sys.argv[2], x)
    print(rec["n_refines"], rec["plans"][-1])
