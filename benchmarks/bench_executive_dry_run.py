"""How many aborted commands the executive's dry run saves (``Executive(dry_run=True)``).

Each scene runs closed loop twice on the same simulator seed: without and with the dry run
(every suggestion first run in :func:`athlete_opt.sim.dry_run` on the executive's own terrain
map; one that fails there is replanned without being executed). Figures per scene: commands
executed, aborted commands (an execution that ended ``TORQUE_LIMIT``, ``TRACKING_ERROR``,
``SLIPPED``, ``UNREACHABLE``, ``FAILED`` or ``TIPPED``), suggestions dry-run and how many of
them failed there, success, and the wall time (the reference is the run without the dry run,
measured in the same process). Scenes: the ledge climb and the boulder field of the demos, and
a denser boulder field (seed 3, 0.06 rocks/m^2, 10 m). The planners run on their counted
budgets (the executive's default): a busy machine does not decide. Pass scene names;
``--quick`` skips C-space trajectories (faster, fewer steps as joint trajectories).
"""

from __future__ import annotations

import json
import sys
import time

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.executive import Executive
from athlete_opt.status import Status

ABORTS = {
    Status.TORQUE_LIMIT,
    Status.TRACKING_ERROR,
    Status.SLIPPED,
    Status.UNREACHABLE,
    Status.FAILED,
    Status.TIPPED,
}
SCENES = {
    "ledge": lambda: scenarios.ledge(height=0.5, distance=3.0),
    "boulders": lambda: scenarios.boulder_field(seed=0),
    "dense_boulders": lambda: scenarios.boulder_field(seed=3, density=0.06, length=10.0),
}


def run(robot, scene, dry_run: bool, trajectories: bool) -> dict:
    sim = ao.sim.Simulator(robot, scene.terrain, seed=0)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    ex = Executive(
        robot,
        sim,
        dry_run=dry_run,
        plan_trajectories=trajectories,
    )
    t0 = time.perf_counter()
    out = ex.run(scene.goal_xy, satellite=scene.satellite)
    wall = time.perf_counter() - t0
    aborted = [r for r in out.results if r.status in ABORTS]
    return {
        "success": out.success,
        "commands": len(out.commands),
        "aborted": len(aborted),
        "aborted_kinds": sorted({f"{r.command.kind}:{r.status.value}" for r in aborted}),
        "dry_runs": out.dry_runs,
        "wall_s": round(wall, 1),
    }


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    names = [a for a in argv if not a.startswith("--")] or list(SCENES)
    robot = ao.AthleteModel.load()
    out: dict = {"trajectories": not quick}
    for name in names:
        scene = SCENES[name]()
        base = run(robot, scene, False, not quick)
        dry = run(robot, scene, True, not quick)
        out[name] = {
            "without": base,
            "with_dry_run": dry,
            "aborted_saved": base["aborted"] - dry["aborted"],
            "wall_ratio": round(dry["wall_s"] / max(base["wall_s"], 1e-9), 2),
        }
        print(f"[bench] {name}: {json.dumps(out[name])}", file=sys.stderr, flush=True)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
