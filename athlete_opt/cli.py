"""The ``athlete-opt`` command line.

Examples::

    athlete-opt demo ledge --out out/ledge          # closed loop in the simulator
    athlete-opt route map.npz --start 0 0 --goal 100 20
    athlete-opt plan local.npz --start 0 0 0 --goal 6 0
    athlete-opt simulate local.npz commands.json --start 0 0 0
    athlete-opt replay out/ledge/plan_log.json
    athlete-opt bench route chassis
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["main", "run_demo"]


def _progress(quiet: bool):
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not quiet:
            print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", file=sys.stderr, flush=True)

    return say


def run_demo(
    name: str,
    out: str | Path,
    seed: int = 0,
    quiet: bool = False,
    trajectories: bool = True,
    figures: bool = True,
    **scenario_args: Any,
) -> dict[str, Any]:
    """Run a scenario closed-loop with :class:`AutoApprove` and write its outputs.

    Writes ``summary.json``, ``plan_log.json`` (the plan database), ``commands.json`` (what was
    executed) and, with ``figures``, PNG figures and a GIF into ``out``. Returns the summary.
    """
    import athlete_opt as ao
    from athlete_opt import scenarios
    from athlete_opt.executive import AutoApprove, Executive

    builders = {
        "ledge": scenarios.ledge,
        "boulders": scenarios.boulder_field,
        "basecamp": scenarios.base_camp,
    }
    if name not in builders:
        raise ao.errors.UnknownName("demo", name, list(builders))
    say = _progress(quiet)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if name == "ledge":
        scene = builders[name](**scenario_args)
    else:
        scene = builders[name](seed=seed, **scenario_args)
    say(f"scenario: {scene.description}")
    robot = ao.AthleteModel.load()
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    start = robot.nominal_stance(scene.start, scene.terrain)
    sim.reset(start)
    # a demo rewrites its outputs; the plan log refuses to start over an existing log
    (out / "plan_log.json").unlink(missing_ok=True)
    ex = Executive(
        robot,
        sim,
        operator=AutoApprove(),
        log_path=out / "plan_log.json",
        plan_trajectories=trajectories,
        progress=say,
    )
    t0 = time.perf_counter()
    result = ex.run(scene.goal_xy, satellite=scene.satellite)
    wall = time.perf_counter() - t0
    state = sim.state()
    summary = result.summary()
    summary.update(
        {
            "scenario": scene.name,
            "description": scene.description,
            "goal_xy": list(scene.goal_xy),
            "wall_time_s": round(wall, 2),
            "final_base_xyz": [round(float(v), 4) for v in state.q[:3]],
            "final_feet_z": [round(float(v), 4) for v in state.feet[:, 2]],
            "final_contacts": [bool(c) for c in state.contacts],
        }
    )
    ao.commands.save(out / "commands.json", result.commands)
    if figures:
        summary["figures"] = _figures(ao, scene, result, sim, out, ex.route_map)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    say(f"{'success' if result.success else 'FAILED'}: {result.message}; outputs in {out}/")
    return summary


def _figures(
    ao: Any, scene: Any, result: Any, sim: Any, out: Path, route_map: Any = None
) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    if route_map is not None:
        files.append(_route_figure(ao, route_map, result, out))
    fig, ax = plt.subplots(figsize=(9, 6))
    terrain = scene.terrain
    ao.viz.plot_terrain(terrain, ax=ax, contours=10)
    xs = [float(r.state.q[0]) for r in result.results]
    ys = [float(r.state.q[1]) for r in result.results]
    if xs:
        ax.plot(xs, ys, "r.-", lw=1.5, label="chassis (executed)")
    ax.plot(*scene.goal_xy, "k*", ms=14, label="goal")
    ax.legend(loc="upper right")
    fig.savefig(out / "traverse.png", dpi=90)
    plt.close(fig)
    files.append(str(out / "traverse.png"))
    final = sim.state()
    st = sim.robot.stance_from_q(final.q, final.contacts)
    fig = ao.viz.plot_stance(st, terrain)
    fig.savefig(out / "final_stance.png", dpi=90)
    plt.close(fig)
    files.append(str(out / "final_stance.png"))
    if result.results:
        try:
            fig = ao.viz.plot_telemetry(result.results, robot=sim.robot)
            fig.savefig(out / "telemetry.png", dpi=80)
            plt.close(fig)
            files.append(str(out / "telemetry.png"))
        except Exception as exc:  # noqa: BLE001 - a figure must never fail the run
            print(f"telemetry figure skipped: {exc}", file=sys.stderr)
        try:
            speed = max(4.0, result.simulated_time / 40.0)  # at most ~40 s of animation
            anim = ao.viz.animate_side(
                result.results, sim.robot, terrain, out / "execution.gif", fps=5.0, speed=speed
            )
            plt.close(anim._fig)
            files.append(str(out / "execution.gif"))
        except Exception as exc:  # noqa: BLE001
            print(f"animation skipped: {exc}", file=sys.stderr)
    return files


def _route_figure(ao: Any, route_map: Any, result: Any, out: Path) -> str:
    """``route_map.png``: the camera-refined route cost grid, the routes, the executed path."""
    import matplotlib.pyplot as plt
    import numpy as np

    routes = [t.params["xy"] for t in result.db.tokens(timeline="route", predicate="route")]
    tel = [r.telemetry.base_xyz[:, :2] for r in result.results if len(r.telemetry.t)]
    executed = np.vstack(tel) if tel else None
    ax = ao.viz.plot_route_history(route_map, routes, executed)
    path = out / "route_map.png"
    ax.figure.savefig(path, dpi=90)
    plt.close(ax.figure)
    return str(path)


def _load_terrain(path: str) -> Any:
    import athlete_opt as ao

    p = Path(path)
    if p.suffix == ".npz":
        return ao.Terrain.load(p)
    raise ao.errors.InvalidInput(f"{path}: give a terrain saved with Terrain.save (.npz)")


def _cmd_route(args: argparse.Namespace) -> int:
    import athlete_opt as ao

    terrain = _load_terrain(args.terrain)
    kw = {} if args.cell is None else {"cell_size": args.cell}
    rp = ao.RoutePlanner(terrain, **kw)
    plan = rp.plan(tuple(args.start), tuple(args.goal), objective=args.objective)
    print(
        json.dumps(
            {
                "status": plan.status.value,
                "cost": float(plan.cost) if plan.status.success else None,
                "cells": len(plan.cells),
                "xy": [[round(float(a), 2) for a in p] for p in plan.xy],
                "solve_time_s": plan.solve_time,
            },
            indent=2,
        )
    )
    return 0 if plan.status.success else 1


def _cmd_plan(args: argparse.Namespace) -> int:
    import math

    import athlete_opt as ao

    terrain = _load_terrain(args.terrain)
    robot = ao.AthleteModel.load()
    start = ao.Pose2(*args.start)
    stance = robot.nominal_stance(start, terrain)
    cplan = ao.ChassisPlanner(robot, terrain).plan(
        start, ao.Pose2(args.goal[0], args.goal[1], start.yaw), yaw_tolerance=math.pi
    )
    print(f"chassis plan: {cplan.status.value}, {len(cplan.poses)} poses, cost {cplan.cost:.1f}")
    if not cplan.status.success:
        return 1
    mplan = ao.MovePlanner(robot, terrain).plan(stance, cplan, max_moves=args.max_moves)
    print(f"move plan: {mplan.status.value} in {mplan.solve_time:.2f} s")
    for c, why in zip(mplan.commands, mplan.rationale, strict=True):
        print(f"  {c.describe()}\n      # {why}")
    if mplan.failed_goal:
        print(f"failed goal: {mplan.failed_goal}")
    if args.save:
        ao.commands.save(args.save, mplan.commands)
        print(f"commands saved to {args.save}")
    return 0 if mplan.commands else 1


def _cmd_simulate(args: argparse.Namespace) -> int:
    import athlete_opt as ao

    terrain = _load_terrain(args.terrain)
    robot = ao.AthleteModel.load()
    sim = ao.sim.Simulator(robot, terrain, seed=args.seed)
    sim.reset(robot.nominal_stance(ao.Pose2(*args.start), terrain))
    rc = 0
    for c in ao.commands.load(args.commands):
        res = sim.execute(c)
        print(f"{c.describe()}: {res.status.value} ({res.duration:.1f} s simulated)")
        if not res.status.success:
            rc = 1
            break
    return rc


def _cmd_replay(args: argparse.Namespace) -> int:
    from athlete_opt.executive import replay

    db = replay(args.log)
    by: dict[str, dict[str, int]] = {}
    for tok in db.tokens():
        by.setdefault(tok.timeline, {}).setdefault(tok.status.value, 0)
        by[tok.timeline][tok.status.value] += 1
    print(json.dumps({"tokens": len(db), "events": len(db.events), "timelines": by}, indent=2))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    root = Path.cwd() / "benchmarks" / "run_all.py"
    if not root.is_file():
        print("benchmarks/run_all.py not found: run from the athlete-opt checkout", file=sys.stderr)
        return 2
    return subprocess.call([sys.executable, str(root), *args.names])


def _cmd_demo(args: argparse.Namespace) -> int:
    summary = run_demo(
        args.scenario,
        args.out,
        seed=args.seed,
        quiet=args.quiet,
        trajectories=not args.no_trajectories,
        figures=not args.no_figures,
    )
    print(json.dumps(summary, indent=2))
    return 0 if summary["success"] else 1


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (subcommands demo, plan, route, simulate, replay, bench)."""
    p = argparse.ArgumentParser(
        prog="athlete-opt",
        description="Motion planning for ATHLETE-class robots: route, chassis, move and C-space "
        "planners with a Pinocchio simulator in the loop.",
        epilog="Start with:  athlete-opt demo ledge --out out/ledge",
    )
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="closed-loop demo in the simulator (AutoApprove operator)")
    d.add_argument(
        "scenario", nargs="?", default="ledge", choices=["ledge", "boulders", "basecamp"]
    )
    d.add_argument("--out", default="out/demo", help="output folder (summary.json, log, figures)")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--quiet", action="store_true", help="no progress messages")
    d.add_argument(
        "--no-trajectories",
        action="store_true",
        help="skip the C-space refinement of steps (faster)",
    )
    d.add_argument("--no-figures", action="store_true")
    d.set_defaults(fn=_cmd_demo)
    r = sub.add_parser("route", help="route over a low-resolution terrain (.npz)")
    r.add_argument("terrain")
    r.add_argument("--start", nargs=2, type=float, required=True, metavar=("X", "Y"))
    r.add_argument("--goal", nargs=2, type=float, required=True, metavar=("X", "Y"))
    r.add_argument("--cell", type=float, default=None, help="cell size [m]")
    r.add_argument("--objective", default="time", choices=["time", "distance", "energy"])
    r.set_defaults(fn=_cmd_route)
    pl = sub.add_parser("plan", help="chassis + move plan on a local terrain (.npz)")
    pl.add_argument("terrain")
    pl.add_argument(
        "--start", nargs=3, type=float, default=[0.0, 0.0, 0.0], metavar=("X", "Y", "YAW")
    )
    pl.add_argument("--goal", nargs=2, type=float, required=True, metavar=("X", "Y"))
    pl.add_argument("--max-moves", type=int, default=10)
    pl.add_argument("--save", default=None, help="write the commands to this JSON file")
    pl.set_defaults(fn=_cmd_plan)
    s = sub.add_parser("simulate", help="execute a saved command list in the simulator")
    s.add_argument("terrain")
    s.add_argument("commands")
    s.add_argument(
        "--start", nargs=3, type=float, default=[0.0, 0.0, 0.0], metavar=("X", "Y", "YAW")
    )
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(fn=_cmd_simulate)
    rp = sub.add_parser("replay", help="rebuild a plan database from its JSON log")
    rp.add_argument("log")
    rp.set_defaults(fn=_cmd_replay)
    b = sub.add_parser("bench", help="run the benchmarks (from the checkout)")
    b.add_argument("names", nargs="*")
    b.set_defaults(fn=_cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``athlete-opt``."""
    from athlete_opt.errors import AthleteOptError

    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except AthleteOptError as exc:
        print(f"athlete-opt: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
