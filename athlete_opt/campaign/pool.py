"""Warm workers: long-lived Ray actors that import athlete-opt and load the robot once.

A closed-loop run of a short scenario takes seconds; a fresh Ray worker process pays its own
start, the imports of athlete-opt, Pinocchio and CasADi and the URDF load before it, and the
planners' per-robot caches (collision tables, compiled trajectory solvers) start empty. A
:class:`WarmWorker` pays that once and then serves run after run, one at a time, with the same
robot (robot models are immutable; every run builds its own scenario, simulator and executive
from its seed, so a row does not depend on the runs the worker did before).

:func:`stream_warm` keeps one worker per CPU busy: it hands the next run to whichever worker
finishes, and passes each row on as it arrives. A worker that dies (segfault, out of memory,
node lost) is replaced by a new one and its run is tried once more; if that dies too, the run
gets a ``worker_died`` row and the campaign goes on. A worker whose constructor raised (an
import or the robot load failed) dies the same way; its row's error then names the
constructor's own exception (:func:`creation_error`), not only Ray's "the actor died". The
workers are killed at the end (and on an interruption), so that they hold no CPUs of the
cluster after the campaign.
"""

from __future__ import annotations

import os
import re
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from athlete_opt.campaign.run import error_row, execute_run
from athlete_opt.campaign.spec import RunSpec

__all__ = ["DIED", "WarmWorker", "creation_error", "first_line", "pool_size", "stream_warm"]

#: the error of a run whose worker died on both tries
DIED = "the worker died twice (retried once)"


def first_line(exc: BaseException) -> str:
    """``Type: first line of the message`` of an exception."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def creation_error(exc: BaseException) -> str | None:
    """``Type: first line`` of the exception a Ray actor's constructor raised, or None.

    Ray reports an actor whose ``__init__`` raised as an ``ActorDiedError`` with
    ``actor_init_failed`` set, whose message holds the creation task's traceback; the
    constructor's exception is the first unindented line after the traceback's last frame.
    None when ``exc`` is not such an error (the process crashed, the node was lost) or the
    message holds no traceback.
    """
    if not getattr(exc, "actor_init_failed", False):
        return None
    lines = _ANSI.sub("", str(exc)).splitlines()
    frames = [i for i, line in enumerate(lines) if line.startswith("  File ")]
    if not frames:
        return None
    for line in lines[frames[-1] + 1 :]:
        if line.strip() and not line[0].isspace():
            return line.strip()
    return None


class WarmWorker:
    """One worker process (a Ray actor) that runs campaign runs one after another.

    Args:
        fn: the run function, called as ``fn(run, terrain, satellite, robot)`` (default
            :func:`~athlete_opt.campaign.run.execute_run`).

    Attributes:
        robot: the robot, loaded once (:meth:`AthleteModel.load`).
        setup_time: wall time [s] of the imports and the robot load.
        runs: runs served so far.
    """

    def __init__(self, fn: Callable[..., dict[str, Any]] | None = None) -> None:
        t0 = time.perf_counter()
        import athlete_opt.executive  # noqa: F401 - the imports are the point
        import athlete_opt.sim  # noqa: F401
        from athlete_opt.robot import AthleteModel

        self.robot = AthleteModel.load()
        self.fn = fn or execute_run
        self.setup_time = time.perf_counter() - t0
        self.runs = 0

    def run(self, run: RunSpec, terrain: Any = None, satellite: Any = None) -> dict[str, Any]:
        """The row of ``run`` (see :func:`~athlete_opt.campaign.run.execute_run`)."""
        self.runs += 1
        return self.fn(run, terrain, satellite, self.robot)

    def info(self) -> dict[str, Any]:
        """``pid``, ``setup_time_s`` and ``runs`` of this worker."""
        return {"pid": os.getpid(), "setup_time_s": self.setup_time, "runs": self.runs}


def pool_size(ray: Any, n_runs: int) -> int:
    """Workers to start: one per CPU of the (local or joined) Ray, at most one per run."""
    cpus = int(ray.cluster_resources().get("CPU", 1))
    return max(1, min(cpus, n_runs))


def stream_warm(
    ray: Any,
    todo: list[RunSpec],
    on_row: Callable[[dict[str, Any]], None],
    terrains: dict[str, tuple[Any, Any]],
    fn: Callable[..., dict[str, Any]] | None = None,
    size: int | None = None,
    worker: type[WarmWorker] = WarmWorker,
) -> None:
    """Run ``todo`` on a pool of warm workers, handing each row to ``on_row`` as it finishes.

    Args:
        ray: the ``ray`` module (initialised).
        todo: the runs.
        on_row: called with every row, in the order the runs finish.
        terrains: ``scenario key -> (terrain ref, satellite ref)`` of ``terrain`` scenarios.
        fn: the run function of the workers (default ``execute_run``).
        size: number of workers (default :func:`pool_size`).
        worker: the worker class (:class:`WarmWorker` or a subclass), built as
            ``worker(fn)`` in each worker process.
    """
    actor = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(worker)
    queue = deque(todo)
    retried: set[str] = set()
    workers: list[Any] = []
    pending: dict[Any, tuple[Any, RunSpec]] = {}

    def spawn() -> Any:
        w = actor.remote(fn)
        workers.append(w)
        return w

    def submit(w: Any) -> None:
        run = queue.popleft()
        args = terrains.get(run.scenario.key, (None, None))
        pending[w.run.remote(run, *args)] = (w, run)

    for _ in range(size or pool_size(ray, len(queue))):
        if queue:
            submit(spawn())
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            w, run = pending.pop(ready[0])
            row = None
            try:
                row = ray.get(ready[0])
            except ray.exceptions.RayTaskError as exc:  # the run function raised, worker alive
                row = error_row(run, "crashed", first_line(getattr(exc, "cause", None) or exc))
            except ray.exceptions.RayError as exc:  # the worker died (crash, OOM kill, node lost)
                workers.remove(w)
                ray.kill(w)
                w = None
                if run.run_id not in retried:
                    retried.add(run.run_id)
                    queue.appendleft(run)
                else:
                    init = creation_error(exc)
                    why = f"its constructor raised {init}" if init else first_line(exc)
                    row = error_row(run, "worker_died", f"{DIED}: {why}")
            if row is not None:
                on_row(row)
            if queue:
                submit(w if w is not None else spawn())
    finally:
        for w in workers:
            ray.kill(w)
