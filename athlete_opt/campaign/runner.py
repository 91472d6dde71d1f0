"""Running a campaign on Ray: runs spread over warm workers, rows streamed back as they finish.

Local Ray by default (``ray.init(num_cpus=...)``, no dashboard); ``address`` joins a running
cluster (``"auto"`` or ``"ray://head:10001"``), and the same code then spreads the runs over its
nodes. By default the runs go to one warm worker per CPU (:mod:`athlete_opt.campaign.pool`: a
long-lived Ray actor that imports athlete-opt and loads the robot once and then serves run after
run, each with its own seed). ``fresh_workers=True`` runs every run as a Ray task in a new worker
process instead (``max_calls=1``), for isolation, at the price of the process start and imports
per run. Either way a worker that dies (segfault, out of memory, node lost) is retried once;
if it dies again the run gets a row saying so, and the other runs go on. Rows are appended to
``out/results.jsonl`` as they arrive; a rerun with the same ``out`` skips the runs that already
have a row.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from athlete_opt.campaign.pool import DIED, first_line, stream_warm
from athlete_opt.campaign.progress import ProgressBar
from athlete_opt.campaign.result import (
    FIGURE,
    RESULTS,
    SPEC,
    SUMMARY,
    CampaignResult,
    append_row,
    latest_rows,
    read_rows,
)
from athlete_opt.campaign.run import error_row, execute_run
from athlete_opt.campaign.spec import TERRAIN, CampaignSpec, RunSpec, load_spec
from athlete_opt.errors import AthleteOptError, InvalidInput

__all__ = ["RayNotInstalled", "RayStartFailed", "import_ray", "run_campaign", "start_ray"]

INSTALL_HINT = "pip install 'athlete-opt[campaign]'  (or: pip install 'ray[default]')"


class RayNotInstalled(AthleteOptError, ImportError):
    """Ray, the campaign engine, is not installed (the message says how to install it)."""


class RayStartFailed(AthleteOptError, RuntimeError):
    """Ray could not be started or joined (the message says what Ray said and what to try)."""


def import_ray() -> Any:
    """The ``ray`` module.

    Raises:
        RayNotInstalled: when Ray is missing.
    """
    try:
        import ray
    except ImportError:
        raise RayNotInstalled(
            f"campaigns run on Ray, which is not installed: {INSTALL_HINT}"
        ) from None
    return ray


def _as_spec(spec: Any) -> CampaignSpec:
    if isinstance(spec, CampaignSpec):
        return spec
    if isinstance(spec, (str, os.PathLike)):
        return load_spec(spec)
    return CampaignSpec.from_dict(spec)


def _prepare_out(spec: CampaignSpec, out: Path) -> list[dict[str, Any]]:
    """Create ``out``, check it holds this campaign (or none) and return its finished rows."""
    out.mkdir(parents=True, exist_ok=True)
    spec_path = out / SPEC
    if spec_path.is_file():
        try:
            old = json.loads(spec_path.read_text())
        except json.JSONDecodeError:
            raise InvalidInput(f"{spec_path} is not a campaign spec: give another --out") from None
        for key in ("executive", "sim"):
            if old.get(key, {}) != getattr(spec, key):
                raise InvalidInput(
                    f"{out} holds a campaign run with {key} options {old.get(key, {})}, "
                    f"not {getattr(spec, key)}: give another --out (or the same options)"
                )
    spec_path.write_text(json.dumps(spec.to_dict(), indent=2) + "\n")
    return read_rows(out / RESULTS)


def start_ray(num_cpus: int | None = None, address: str | None = None, attempts: int = 2) -> bool:
    """Start a local Ray (or join ``address``) unless this process already has one.

    Local: ``ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)``. On a
    busy machine Ray's node can miss its fixed 30 s start-up deadline; it is tried
    ``attempts`` times.

    Returns:
        True when this call started (or joined) Ray, so the caller shuts it down.

    Raises:
        InvalidInput: ``num_cpus`` < 1, or given together with ``address``.
        RayNotInstalled: Ray is missing.
        RayStartFailed: Ray did not start (or the cluster could not be joined).
    """
    if address is not None and num_cpus is not None:
        raise InvalidInput("num_cpus applies to a local Ray; a cluster (address) has its own CPUs")
    if num_cpus is not None and (
        isinstance(num_cpus, bool) or not isinstance(num_cpus, int) or num_cpus < 1
    ):
        raise InvalidInput(f"num_cpus must be an integer >= 1, got {num_cpus!r}")
    ray = import_ray()
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"log_to_driver": False}
    if address is None:
        kwargs.update(num_cpus=num_cpus, include_dashboard=False)
    else:
        kwargs["address"] = address
    why = ""
    for _ in range(max(1, attempts)):
        try:
            ray.init(**kwargs)
            return True
        except Exception as exc:  # noqa: BLE001 - Ray raises bare Exception/ConnectionError
            why = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
            ray.shutdown()
    where = f"join the cluster at {address!r}" if address else "start a local Ray"
    raise RayStartFailed(
        f"could not {where} ({why}); on a busy machine start one with `ray start --head "
        "--num-cpus N` and pass --address auto"
    )


def _terrain_refs(ray: Any, runs: list[RunSpec]) -> dict[str, tuple[Any, Any]]:
    """The terrains of ``terrain`` scenarios, loaded once and put in Ray's object store."""
    from athlete_opt.terrain import Terrain

    refs: dict[str, tuple[Any, Any]] = {}
    for run in runs:
        s = run.scenario
        if s.name != TERRAIN or s.key in refs:
            continue
        sat = s.params.get("satellite")
        refs[s.key] = (
            ray.put(Terrain.load(s.params["path"])),
            ray.put(Terrain.load(sat)) if sat else None,
        )
    return refs


def _stream(
    ray: Any,
    todo: list[RunSpec],
    on_row: Any,
    fn: Any = execute_run,
    fresh_workers: bool = False,
) -> None:
    """Run ``todo`` and hand each row to ``on_row`` as it finishes.

    ``fresh_workers``: one Ray task per run, each in a new worker process (``max_calls=1``);
    otherwise a pool of warm workers (:func:`~athlete_opt.campaign.pool.stream_warm`).
    """
    terrains = _terrain_refs(ray, todo)
    if not fresh_workers:
        stream_warm(ray, todo, on_row, terrains, fn=fn)
        return
    remote = ray.remote(num_cpus=1, max_retries=1, max_calls=1)(fn)
    pending = {}
    for run in todo:
        args = terrains.get(run.scenario.key, (None, None))
        pending[remote.remote(run, *args)] = run
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                run = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:  # the run function raised
                    row = error_row(run, "crashed", first_line(getattr(exc, "cause", None) or exc))
                except ray.exceptions.RayError as exc:  # the worker process died (twice)
                    row = error_row(run, "worker_died", f"{DIED}: {first_line(exc)}")
                on_row(row)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def run_campaign(
    spec: Any,
    out: str | Path | None = None,
    num_cpus: int | None = None,
    address: str | None = None,
    progress: bool | TextIO = True,
    figure: bool = True,
    fresh_workers: bool = False,
) -> CampaignResult:
    """Run every (scenario, seed) of ``spec`` closed loop on Ray and collect the rows.

    Args:
        spec: a :class:`CampaignSpec`, a spec dict, or the path of a spec JSON file.
        out: folder for ``spec.json``, ``results.jsonl`` (one row per run, appended as each
            ends), ``summary.json`` and ``summary.png``. Rerunning with the same ``out`` skips
            the runs that already have a row. None keeps the rows in memory only.
        num_cpus: CPUs of the local Ray (default: all); runs in parallel = CPUs.
        address: a Ray cluster to join instead (``"auto"``, ``"ray://host:10001"``).
        progress: show a progress bar on stderr (or on the given stream); False for none.
        figure: write ``summary.png`` into ``out``.
        fresh_workers: every run in a new worker process (isolation: nothing of an earlier
            run can survive in the process) instead of the default warm workers, one per CPU,
            that import athlete-opt and load the robot once and serve run after run (which
            saves a process start, the imports and the planners' caches per run).

    Returns:
        The :class:`CampaignResult` (its ``rows`` cover every run of the spec with a row in
        ``out``, this invocation's and earlier ones').

    Raises:
        InvalidInput: the spec is invalid (nothing ran), or ``out`` holds a campaign with
            other executive / simulator options.
        RayNotInstalled: Ray is missing (the message says how to install it).
        RayStartFailed: Ray could not be started or joined.
    """
    spec = _as_spec(spec)
    ray = import_ray()
    t0 = time.perf_counter()
    out_dir = Path(out) if out is not None else None
    runs = spec.runs()
    wanted = {r.run_id: i for i, r in enumerate(runs)}
    keys = {r.run_id: r.scenario.key for r in runs}
    old = _prepare_out(spec, out_dir) if out_dir is not None else []
    done = {r["run_id"]: {**r, "scenario": keys[r["run_id"]]} for r in latest_rows(old, wanted)}
    todo = [r for r in runs if r.run_id not in done]
    stream = sys.stderr if progress is True else (progress or None)
    bar = ProgressBar(len(todo), skipped=len(done), stream=stream)
    new: list[dict[str, Any]] = []

    def on_row(row: dict[str, Any]) -> None:
        new.append(row)
        if out_dir is not None:
            append_row(out_dir / RESULTS, row)
        bar.update(row)

    if todo:
        started = start_ray(num_cpus, address)
        try:
            _stream(ray, todo, on_row, fresh_workers=fresh_workers)
        finally:
            if started:
                ray.shutdown()
    rows = latest_rows([*done.values(), *new], wanted)
    result = CampaignResult(
        spec=spec,
        rows=rows,
        out=out_dir,
        wall_time=time.perf_counter() - t0,
        ran=len(new),
        skipped=len(done),
        run_wall_time=sum(float(r["wall_time_s"]) for r in new),
    )
    if out_dir is not None:
        (out_dir / SUMMARY).write_text(json.dumps(result.summary(), indent=2) + "\n")
        if figure and rows:
            from athlete_opt.campaign.figure import plot_campaign

            fig = plot_campaign(result.summary())
            fig.savefig(out_dir / FIGURE, dpi=90)
            import matplotlib.pyplot as plt

            plt.close(fig)
            result.figures.append(str(out_dir / FIGURE))
    return result
