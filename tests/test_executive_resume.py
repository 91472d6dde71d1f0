"""Resume after a crash: kill the executive with SIGKILL mid-run, resume it to the goal.

The robot must outlive the executive (as a real robot does), so the simulator runs in its own
process behind a robot link (a socket): this file is also that server (``serve``) and the
executive that gets killed (``drive``), started with ``python tests/test_executive_resume.py``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from multiprocessing.connection import Client, Listener
from pathlib import Path
from typing import Any

import numpy as np

AUTH = b"athlete-opt resume test"
GOAL = (3.0, 0.0)
#: small frame goals: the 3 m run takes several commands, so the kill lands part-way
EXEC_ARGS = {"plan_trajectories": False, "move_horizon": 1.0, "horizon": 3.0}
ROOT = Path(__file__).resolve().parents[1]


def scene():
    import athlete_opt as ao

    return ao.Terrain.flat(size=(12.0, 8.0), center=(1.5, 0.0), resolution=0.05)


# ---------------------------------------------------------------------- the robot's process
def _state_dict(st: Any) -> dict[str, Any]:
    return {
        "t": float(st.t),
        "q": np.asarray(st.q),
        "contacts": np.asarray(st.contacts),
        "tau": np.asarray(st.tau),
        "feet": np.asarray(st.feet),
    }


def serve(address: str) -> None:
    """Run the simulator behind a socket until told to quit; survive a client's death."""
    import athlete_opt as ao
    from athlete_opt.commands import from_dict

    robot = ao.AthleteModel.load()
    terrain = scene()
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain))
    with Listener(address, authkey=AUTH) as listener:
        print("ready", flush=True)
        while True:
            conn = listener.accept()
            try:
                while True:
                    name, arg = conn.recv()
                    if name == "quit":
                        return
                    if name == "state":
                        conn.send(_state_dict(sim.state()))
                    elif name == "execute":
                        res = sim.execute(from_dict(arg))
                        conn.send(
                            {
                                "status": res.status.value,
                                "message": res.message,
                                "legs": tuple(res.legs),
                                "state": _state_dict(res.state),
                            }
                        )
                    elif name == "observe_terrain":
                        conn.send(sim.observe_terrain())
                    elif name == "satellite_map":
                        conn.send(sim.satellite_map())
            except (EOFError, OSError):  # the executive died: wait for the next one
                conn.close()


@dataclass
class LinkState:
    t: float
    q: np.ndarray
    contacts: np.ndarray
    tau: np.ndarray
    feet: np.ndarray


@dataclass
class LinkResult:
    status: Any
    message: str
    legs: tuple[int, ...]
    state: LinkState


class RemoteLink:
    """A :class:`athlete_opt.executive.RobotLink` to the robot in the server process."""

    def __init__(self, address: str) -> None:
        self.conn = Client(address, authkey=AUTH)

    def _call(self, name: str, arg: Any = None) -> Any:
        self.conn.send((name, arg))
        return self.conn.recv()

    def state(self) -> LinkState:
        return LinkState(**self._call("state"))

    def execute(self, command: Any) -> LinkResult:
        from athlete_opt.status import Status

        d = self._call("execute", command.to_dict())
        return LinkResult(Status(d["status"]), d["message"], d["legs"], LinkState(**d["state"]))

    def observe_terrain(self) -> Any:
        return self._call("observe_terrain")

    def satellite_map(self) -> Any:
        return self._call("satellite_map")

    def close(self, stop_server: bool = False) -> None:
        if stop_server:
            self.conn.send(("quit", None))
        self.conn.close()


def drive(address: str, log: str) -> None:
    """The executive that gets killed."""
    import athlete_opt as ao

    robot = ao.AthleteModel.load()
    ex = ao.executive.Executive(robot, RemoteLink(address), log_path=log, **EXEC_ARGS)
    ex.run(GOAL)


# ---------------------------------------------------------------------- the test
def _spawn(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, __file__, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=ROOT,
    )


def _executed(log: Path) -> int:
    if not log.exists():
        return 0
    return log.read_text().count('"reason":"executed"')


def test_a_killed_run_resumes_to_the_goal(robot, tmp_path):
    import athlete_opt as ao
    from athlete_opt.executive import Executive, TokenStatus, replay

    address = str(tmp_path / "robot.sock")
    log = tmp_path / "plan_log.jsonl"
    server = _spawn("serve", address)
    driver = None
    link = None
    try:
        assert server.stdout.readline().strip() == "ready", server.stderr.read()[-2000:]
        driver = _spawn("drive", address, str(log))
        deadline = time.time() + 600
        while _executed(log) < 1 and time.time() < deadline:
            assert driver.poll() is None, driver.stderr.read()[-3000:]
            time.sleep(0.05)
        os.kill(driver.pid, signal.SIGKILL)  # mid-run: one command done, the next planned
        driver.wait()
        assert driver.returncode == -signal.SIGKILL
        before = replay(log)
        goal_token = before.tokens(timeline="route", predicate="goto")[0]
        assert not goal_token.final  # the killed run never finished
        done_before = len(before.tokens(timeline="commands", status=TokenStatus.ACHIEVED))

        # the restarted executive refuses to overwrite the log, then resumes it
        link = RemoteLink(address)
        size = log.stat().st_size
        try:
            Executive(robot, link, log_path=log, **EXEC_ARGS)
            raise AssertionError("an existing log was opened without resume=True")
        except ao.executive.PlanLogExists:
            pass
        assert log.stat().st_size == size
        ex = Executive(robot, link, log_path=log, resume=True, **EXEC_ARGS)
        out = ex.run(GOAL)
        assert out.status is ao.Status.OK, out.message
        assert out.resumed and ("route", "resumed") in [(r.level, r.cause) for r in out.replans]
        # the robot (read from its own process) is at the goal on six wheels
        st = link.state()
        assert np.linalg.norm(st.q[:2] - np.asarray(GOAL)) <= ex.goal_tolerance
        assert st.contacts.all()
        # the log is one audit trail: the same goal token, the interruption, the resume
        db = replay(log)
        assert db.snapshot() == out.db.snapshot()
        assert [e["op"] for e in db.events].count("resume") == 1
        goto = db.tokens(timeline="route", predicate="goto")
        assert [t.id for t in goto] == [goal_token.id]
        assert goto[0].status is TokenStatus.ACHIEVED
        # every token the crash left open was closed on resume
        left_open = [t.id for t in before.tokens() if not t.final]
        assert left_open and all(db.get(i).final for i in left_open)
        interrupted = [t for t in db.tokens() if "interrupted" in t.reason]
        assert interrupted and all(t.status is TokenStatus.FAILED for t in interrupted)
        assert db.tokens(timeline="telemetry", predicate="resume")
        done_after = len(db.tokens(timeline="commands", status=TokenStatus.ACHIEVED))
        assert done_before >= 1 and len(out.commands) >= 1
        assert done_after >= done_before + len([c for c in out.results if c.status.success])
    finally:
        if link is not None:
            link.close(stop_server=True)
        for p in (driver, server):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()


if __name__ == "__main__":
    if sys.argv[1] == "serve":
        serve(sys.argv[2])
    elif sys.argv[1] == "drive":
        drive(sys.argv[2], sys.argv[3])
