"""The ``athlete-opt`` command line.

Examples::

    athlete-opt demo ledge --out out/ledge          # closed loop in the simulator
    athlete-opt view out/ledge                      # the run in 3D, in the browser
    athlete-opt terrain ledge ledge.npz             # a terrain file for route/plan/simulate
    athlete-opt route map.npz --start 0 0 --goal 100 20
    athlete-opt plan local.npz --start 0 0 0 --goal 6 0
    athlete-opt simulate local.npz commands.json --start 0 0 0
    athlete-opt replay out/ledge/plan_log.json
    athlete-opt bench route chassis

Every error is one line on stderr saying what to change, with exit code 2 for bad input (a
missing or damaged file, an unknown name) and 1 for a plan or run that did not succeed.

Subcommands of other modules join with one line: add the module's name to :data:`PLUGINS`; the
module defines ``register(subparsers)`` (adds its parser) and ``main(args) -> int``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["PLUGINS", "benchmarks_dir", "build_parser", "main", "run_demo", "run_scenario"]

#: Modules that add subcommands: each has ``register(subparsers)`` and ``main(args) -> int``.
PLUGINS: tuple[str, ...] = ("athlete_opt.campaign.cli",)

#: the demo scenarios (``athlete-opt demo NAME``, ``athlete-opt terrain NAME``)
SCENARIOS = ("ledge", "boulders", "basecamp")

_TERRAIN_HINT = (
    "a .npz written by Terrain.save; make one with 'athlete-opt terrain ledge FILE.npz' "
    "(format: README)"
)


def _progress(quiet: bool):
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not quiet:
            print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", file=sys.stderr, flush=True)

    return say


def _scenario(name: str, seed: int = 0, **scenario_args: Any) -> Any:
    import athlete_opt as ao
    from athlete_opt import scenarios

    builders = {
        "ledge": scenarios.ledge,
        "boulders": scenarios.boulder_field,
        "basecamp": scenarios.base_camp,
    }
    if name not in builders:
        raise ao.errors.UnknownName("demo", name, list(builders))
    if name == "ledge":
        return builders[name](**scenario_args)
    return builders[name](seed=seed, **scenario_args)


def run_demo(
    name: str,
    out: str | Path,
    seed: int = 0,
    quiet: bool = False,
    trajectories: bool = True,
    figures: bool = True,
    **scenario_args: Any,
) -> dict[str, Any]:
    """Run the named scenario (``ledge``, ``boulders``, ``basecamp``): see :func:`run_scenario`.

    ``scenario_args`` go to the scenario's builder in :mod:`athlete_opt.scenarios`.

    Raises:
        UnknownName: an unknown scenario.
    """
    scene = _scenario(name, seed, **scenario_args)
    return run_scenario(
        scene, out, seed=seed, quiet=quiet, trajectories=trajectories, figures=figures
    )


def run_scenario(
    scene: Any,
    out: str | Path,
    seed: int = 0,
    quiet: bool = False,
    trajectories: bool = True,
    figures: bool = True,
) -> dict[str, Any]:
    """Run a :class:`~athlete_opt.scenarios.Scenario` closed-loop and write its outputs.

    The operator is :class:`~athlete_opt.executive.AutoApprove`. Writes into ``out``:
    ``summary.json``, ``plan_log.json`` (the plan database),
    ``commands.json`` (what was executed), ``terrain.npz`` (the true terrain, and
    ``satellite.npz`` when the scenario has one), ``telemetry.npz`` (the executed telemetry,
    for ``athlete-opt view``) and, with ``figures``, PNG figures and a GIF. Returns the summary;
    its ``run_time_s`` is the closed loop, ``figures_time_s`` the figures and ``wall_time_s``
    both.
    """
    import athlete_opt as ao
    from athlete_opt.executive import AutoApprove, Executive
    from athlete_opt.viz.run import save_run_telemetry

    t_start = time.perf_counter()
    say = _progress(quiet)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say(f"scenario: {scene.description}")
    robot = ao.AthleteModel.load()
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    start = robot.nominal_stance(scene.start, scene.terrain)
    sim.reset(start)
    # a demo rewrites its outputs; the plan log refuses to start over an existing log
    (out / "plan_log.json").unlink(missing_ok=True)
    scene.terrain.save(out / "terrain.npz")
    if scene.satellite is not None:
        scene.satellite.save(out / "satellite.npz")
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
    run_time = time.perf_counter() - t0
    state = sim.state()
    summary = result.summary()
    summary.update(
        {
            "scenario": scene.name,
            "description": scene.description,
            "goal_xy": list(scene.goal_xy),
            "run_time_s": round(run_time, 2),
            "final_base_xyz": [round(float(v), 4) for v in state.q[:3]],
            "final_feet_z": [round(float(v), 4) for v in state.feet[:, 2]],
            "final_contacts": [bool(c) for c in state.contacts],
        }
    )
    ao.commands.save(out / "commands.json", result.commands)
    save_run_telemetry(out / "telemetry.npz", result.results, result.commands)
    say(f"{'success' if result.success else 'FAILED'}: {result.message}")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))  # kept if a figure fails
    if figures:
        from athlete_opt.viz.run import write_run_figures

        t0 = time.perf_counter()
        summary["figures"] = write_run_figures(
            scene, result, sim, out, route_map=ex.route_map, progress=say
        )
        summary["figures_time_s"] = round(time.perf_counter() - t0, 2)
    summary["wall_time_s"] = round(time.perf_counter() - t_start, 2)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    say(f"outputs in {out}/ (view them in 3D: athlete-opt view {out})")
    return summary


# ---------------------------------------------------------------------------------------------
# inputs: every failure is an InvalidInput whose message says what to do
# ---------------------------------------------------------------------------------------------


def _one_line(exc: BaseException) -> str:
    text = " ".join([str(exc), *getattr(exc, "__notes__", [])])
    return " ".join(text.split()) or type(exc).__name__


def _existing_file(path: str, what: str, hint: str) -> Path:
    from athlete_opt.errors import InvalidInput

    p = Path(path)
    if not p.exists():
        raise InvalidInput(f"{path}: no such file; give {what}: {hint}")
    if not p.is_file():
        raise InvalidInput(f"{path} is a folder, not a file; give {what}: {hint}")
    return p


def _load_terrain(path: str) -> Any:
    import athlete_opt as ao

    p = _existing_file(path, "a terrain file", _TERRAIN_HINT)
    if p.suffix != ".npz":
        raise ao.errors.InvalidInput(
            f"{path}: not a .npz file; give a terrain file: {_TERRAIN_HINT}"
        )
    try:
        return ao.Terrain.load(p)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise ao.errors.InvalidInput(
            f"{path} is damaged or not a terrain file ({_one_line(exc)}); give {_TERRAIN_HINT}"
        ) from None


def _load_commands(path: str) -> list[Any]:
    import athlete_opt as ao

    hint = "a JSON list written by 'athlete-opt plan ... --save FILE' or ao.commands.save"
    p = _existing_file(path, "a command file", hint)
    try:
        return ao.commands.load(p)
    except (OSError, ValueError) as exc:  # InvalidInput, UnknownName, UnicodeDecodeError
        raise ao.errors.InvalidInput(
            f"{path}: not a command list ({_one_line(exc)}); {hint}"
        ) from None


def _load_log(path: str) -> Any:
    from athlete_opt.errors import InvalidInput
    from athlete_opt.executive import replay

    hint = "the plan_log.json an 'athlete-opt demo' run writes"
    p = _existing_file(path, "a plan log", hint)
    try:
        return replay(p)
    except (ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
        raise InvalidInput(
            f"{path} is damaged or not a plan log ({_one_line(exc)}); {hint}"
        ) from None


# ---------------------------------------------------------------------------------------------
# subcommands
# ---------------------------------------------------------------------------------------------


def _cmd_route(args: argparse.Namespace) -> int:
    import athlete_opt as ao

    terrain = _load_terrain(args.terrain)
    kw = {} if args.cell is None else {"cell_size": args.cell}
    say = _progress(args.quiet)
    say(f"route over {terrain.shape[1]} x {terrain.shape[0]} samples, objective {args.objective}")
    rp = ao.RoutePlanner(terrain, **kw)
    plan = rp.plan(tuple(args.start), tuple(args.goal), objective=args.objective)
    say(f"route: {plan.status.value}")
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
    say = _progress(args.quiet)
    say("loading the robot")
    robot = ao.AthleteModel.load()
    start = ao.Pose2(*args.start)
    stance = robot.nominal_stance(start, terrain)
    say(f"chassis plan from ({start.x:.2f}, {start.y:.2f}) to ({args.goal[0]}, {args.goal[1]})")
    cplan = ao.ChassisPlanner(robot, terrain).plan(
        start, ao.Pose2(args.goal[0], args.goal[1], start.yaw), yaw_tolerance=math.pi
    )
    print(f"chassis plan: {cplan.status.value}, {len(cplan.poses)} poses, cost {cplan.cost:.1f}")
    if not cplan.status.success:
        return 1
    say(f"move plan over {len(cplan.poses)} chassis poses (at most {args.max_moves} moves)")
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
    commands = _load_commands(args.commands)
    say = _progress(args.quiet)
    say("loading the robot")
    robot = ao.AthleteModel.load()
    sim = ao.sim.Simulator(robot, terrain, seed=args.seed)
    sim.reset(robot.nominal_stance(ao.Pose2(*args.start), terrain))
    rc = 0
    for k, c in enumerate(commands):
        say(f"[{k + 1}/{len(commands)}] {c.describe()}")
        res = sim.execute(c)
        print(f"{c.describe()}: {res.status.value} ({res.duration:.1f} s simulated)")
        if not res.status.success:
            rc = 1
            break
    return rc


def _cmd_replay(args: argparse.Namespace) -> int:
    db = _load_log(args.log)
    by: dict[str, dict[str, int]] = {}
    for tok in db.tokens():
        by.setdefault(tok.timeline, {}).setdefault(tok.status.value, 0)
        by[tok.timeline][tok.status.value] += 1
    print(json.dumps({"tokens": len(db), "events": len(db.events), "timelines": by}, indent=2))
    return 0


def benchmarks_dir() -> Path:
    """The ``benchmarks/`` folder of the checkout this ``athlete_opt`` package was installed from.

    Raises:
        InvalidInput: the package is not installed from a checkout (a wheel has no benchmarks).
    """
    import athlete_opt
    from athlete_opt.errors import InvalidInput

    pkg = Path(athlete_opt.__file__).resolve().parent
    root = pkg.parent
    here = root / "benchmarks"
    project = root / "pyproject.toml"
    ours = project.is_file() and 'name = "athlete-opt"' in project.read_text(encoding="utf-8")
    if not (ours and (here / "run_all.py").is_file()):
        raise InvalidInput(
            f"the benchmarks ship with the source checkout, not with the installed package "
            f"({pkg}): clone athlete-opt, 'pip install -e .' there, and run athlete-opt bench"
        )
    return here


def _cmd_bench(args: argparse.Namespace) -> int:
    import athlete_opt as ao

    here = benchmarks_dir()
    valid = sorted(s.stem.removeprefix("bench_") for s in here.glob("bench_*.py"))
    if args.list:
        print(f"benchmarks in {here}: {' '.join(valid)}")
        return 0
    for name in args.names:
        if name not in valid:
            raise ao.errors.UnknownName("benchmark", name, valid)
    env = dict(os.environ)
    # the benchmarks import this very package, whatever the current directory holds
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(here.parent), env.get("PYTHONPATH")) if p)
    env.setdefault("MPLBACKEND", "Agg")
    return subprocess.call([sys.executable, str(here / "run_all.py"), *args.names], env=env)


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


def _cmd_terrain(args: argparse.Namespace) -> int:
    from athlete_opt.errors import InvalidInput

    scene = _scenario(args.scenario, args.seed)
    terrain = scene.terrain
    if args.satellite:
        if scene.satellite is None:
            raise InvalidInput(
                f"scenario {args.scenario!r} has no satellite map; --satellite works for basecamp"
            )
        terrain = scene.satellite
    out = Path(args.out)
    if out.suffix != ".npz":
        raise InvalidInput(f"{args.out}: give a file name ending in .npz")
    if not out.parent.is_dir():
        raise InvalidInput(f"{out.parent}: no such folder; create it first")
    terrain.save(out)
    x0, x1, y0, y1 = terrain.bounds
    print(
        f"{out}: {terrain.name or args.scenario}, {terrain.shape[1]} x {terrain.shape[0]} "
        f"samples at {terrain.resolution} m, x {x0:.1f}..{x1:.1f} m, y {y0:.1f}..{y1:.1f} m; "
        f"start ({scene.start.x}, {scene.start.y}), goal {tuple(scene.goal_xy)}"
    )
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from athlete_opt.viz.viewer import Viewer, load_run

    say = _progress(args.quiet)
    run = load_run(args.run)
    say(f"loaded {run.describe()}")
    import athlete_opt as ao

    robot = ao.AthleteModel.load()
    viewer = Viewer(robot, run.terrain, port=args.port, host=args.host, environment=args.lighting)
    viewer.show_run(run)
    print(f"athlete-opt view: open http://{args.host}:{viewer.port} (Ctrl-C stops)", flush=True)
    try:
        while True:
            time.sleep(3600 if args.seconds is None else min(args.seconds, 3600))
            if args.seconds is not None:
                break
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return 0


# ---------------------------------------------------------------------------------------------
# the parser
# ---------------------------------------------------------------------------------------------


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Help with defaults (when there is one to show), descriptions kept as written."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.required or action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line saying where to look."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _start_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--start",
        nargs=3,
        type=float,
        default=[0.0, 0.0, 0.0],
        metavar=("X", "Y", "YAW"),
        help="start chassis pose: x, y [m] and yaw [rad] in the terrain's frame",
    )


def _quiet_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def _add_plugins(sub: Any) -> None:
    import importlib

    for name in PLUGINS:
        mod = importlib.import_module(name)
        before = set(sub.choices)
        mod.register(sub)
        for cmd in set(sub.choices) - before:
            if sub.choices[cmd].get_default("fn") is None and hasattr(mod, "main"):
                sub.choices[cmd].set_defaults(fn=mod.main)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser.

    Subcommands demo, view, terrain, route, plan, simulate, replay, bench, and those of
    :data:`PLUGINS`.
    """
    p = _Parser(
        prog="athlete-opt",
        description="Motion planning for ATHLETE-class robots: route, chassis, move and C-space "
        "planners with a Pinocchio simulator in the loop.",
        epilog="Start with:  athlete-opt demo ledge --out out/ledge && athlete-opt view out/ledge",
        formatter_class=_Formatter,
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
        return sub.add_parser(
            name, help=help, description=description or help, formatter_class=_Formatter
        )

    d = add(
        "demo",
        "closed-loop demo in the simulator (AutoApprove operator)",
        "Run a scenario closed-loop in the simulator: route, chassis, move and C-space planning, "
        "execution, replanning. Writes summary.json, plan_log.json, commands.json, terrain.npz, "
        "telemetry.npz and figures into --out; progress goes to stderr, the summary to stdout.",
    )
    d.add_argument("scenario", nargs="?", default="ledge", choices=SCENARIOS, help="scenario")
    d.add_argument("--out", default="out/demo", help="output folder")
    d.add_argument("--seed", type=int, default=0, help="seed of the scenario and the simulator")
    _quiet_arg(d)
    d.add_argument(
        "--no-trajectories",
        action="store_true",
        help="skip the C-space refinement of steps (faster)",
    )
    d.add_argument("--no-figures", action="store_true", help="write no PNG/GIF figures")
    d.set_defaults(fn=_cmd_demo)

    v = add(
        "view",
        "show a run in 3D in the browser (viser)",
        "Serve a 3D view of a run: the terrain, the robot, the route, the chassis plan, the "
        "executed path; a time slider plays the telemetry and a list of the executed commands "
        "shows each one's stance. Give a folder written by 'athlete-opt demo' or its "
        "plan_log.json.",
    )
    v.add_argument("run", metavar="RUN_DIR_OR_LOG", help="a demo output folder or its plan log")
    v.add_argument("--port", type=int, default=8080, help="HTTP port of the viewer")
    v.add_argument("--host", default="127.0.0.1", help="address to serve on (0.0.0.0: all)")
    v.add_argument(
        "--seconds", type=float, default=None, help="stop after this long (default: until Ctrl-C)"
    )
    v.add_argument(
        "--lighting",
        default=None,
        choices=["warehouse", "city", "studio", "sunset"],
        help="an environment map for image-based lighting (best with a GPU; default: a sky "
        "light, quick with software WebGL)",
    )
    _quiet_arg(v)
    v.set_defaults(fn=_cmd_view)

    t = add(
        "terrain",
        "write a scenario's terrain to a .npz file (for route, plan, simulate)",
        "Write the terrain of a demo scenario with Terrain.save, the format route, plan and "
        "simulate read (see the README). From Python: ao.Terrain.from_array(z, resolution=...)"
        ".save('map.npz').",
    )
    t.add_argument("scenario", choices=SCENARIOS, help="scenario whose terrain to write")
    t.add_argument("out", metavar="OUT.npz", help="file to write")
    t.add_argument("--seed", type=int, default=0, help="seed of the scenario (boulders, basecamp)")
    t.add_argument(
        "--satellite",
        action="store_true",
        help="write the scenario's low-resolution satellite map instead (basecamp)",
    )
    t.set_defaults(fn=_cmd_terrain)

    r = add("route", "route over a low-resolution terrain (.npz); prints JSON")
    r.add_argument("terrain", help=f"terrain file: {_TERRAIN_HINT}")
    r.add_argument("--start", nargs=2, type=float, required=True, metavar=("X", "Y"), help="[m]")
    r.add_argument("--goal", nargs=2, type=float, required=True, metavar=("X", "Y"), help="[m]")
    r.add_argument("--cell", type=float, default=None, help="cell size [m] (default: planner's)")
    r.add_argument(
        "--objective",
        default="time",
        choices=["time", "distance", "energy"],
        help="what the route minimises",
    )
    _quiet_arg(r)
    r.set_defaults(fn=_cmd_route)

    pl = add("plan", "chassis + move plan on a local terrain (.npz)")
    pl.add_argument("terrain", help=f"terrain file: {_TERRAIN_HINT}")
    _start_arg(pl)
    pl.add_argument(
        "--goal", nargs=2, type=float, required=True, metavar=("X", "Y"), help="goal [m]"
    )
    pl.add_argument("--max-moves", type=int, default=10, help="most moves the planner may use")
    pl.add_argument("--save", default=None, help="write the commands to this JSON file")
    _quiet_arg(pl)
    pl.set_defaults(fn=_cmd_plan)

    s = add("simulate", "execute a saved command list in the simulator")
    s.add_argument("terrain", help=f"terrain file: {_TERRAIN_HINT}")
    s.add_argument("commands", help="JSON command list ('athlete-opt plan ... --save FILE')")
    _start_arg(s)
    s.add_argument("--seed", type=int, default=0, help="seed of the simulator's noise and faults")
    _quiet_arg(s)
    s.set_defaults(fn=_cmd_simulate)

    rp = add("replay", "rebuild a plan database from its JSON log; prints token counts")
    rp.add_argument("log", help="plan_log.json written by a demo run")
    rp.set_defaults(fn=_cmd_replay)

    b = add(
        "bench",
        "run the benchmarks of the installed checkout; prints JSON",
        "Run benchmarks/bench_NAME.py of the checkout this athlete_opt is installed from "
        "(never the current directory's); each prints JSON figures with in-run ratios.",
    )
    b.add_argument("names", nargs="*", metavar="NAME", help="benchmarks to run (default: all)")
    b.add_argument("--list", action="store_true", help="list the benchmark names and stop")
    b.set_defaults(fn=_cmd_bench)
    _add_plugins(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``athlete-opt``: one-line errors, exit 2 for bad input, 1 for failures."""
    from athlete_opt.errors import AthleteOptError, InvalidInput

    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except InvalidInput as exc:
        print(f"athlete-opt {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except AthleteOptError as exc:
        print(f"athlete-opt {args.command}: failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"athlete-opt {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"athlete-opt {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
