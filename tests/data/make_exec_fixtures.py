"""Capture the open-loop execution fixtures of ``tests/test_moves_exec_shift.py``.

Run from a tree of main af2ede0 (the planner before the shift-duration and shift-margin
checks): ``PYTHONPATH=<tree> python tests/data/make_exec_fixtures.py``. Each fixture is an
atlas case (``benchmarks/bench_moves.py``'s terrain and budget) planned there, with the
stance before one ``ShiftChassis`` the planner of that tree chose, the shift, and the stance
the simulator measured (seed 0, the plan executed open loop up to that command):

* ``exec_shift_ledge0.5_square.json``: the 0.5 m ledge 5.7 m ahead, square; command 9, a
  0.78 m shift whose planted front wheel's wrist passes near its singularity (467 s on the
  robot, a wheel creeping 0.068 m);
* ``exec_shift_ledge0.1_30deg.json``: the 0.1 m ledge 4.1 m ahead at 30 deg; command 14, a
  1.09 m shift that ends with leg 5's hip yaw 0.020 rad inside its limit, which the robot
  refuses from the chassis it reached (2 cm off the plan).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "benchmarks"))

import bench_moves  # noqa: E402

import athlete_opt as ao  # noqa: E402


def _stance(st) -> dict:
    return {
        "chassis": st.chassis.homogeneous.tolist(),
        "feet": st.feet.tolist(),
        "contacts": [bool(c) for c in st.contacts],
        "q": st.q.tolist(),
        "com": st.com.tolist(),
        "normals": st.normals.tolist(),
    }


def capture(robot, case, index: int, name: str) -> None:
    """Plan ``case``, execute it up to command ``index`` and write the fixture."""
    _, terrain, plan = bench_moves.plan_case(robot, *case)
    cmd = plan.commands[index]
    assert isinstance(cmd, ao.commands.ShiftChassis), cmd.describe()
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(plan.start)
    for c in plan.commands[:index]:
        assert sim.execute(c).status is ao.Status.OK
    data = {
        "case": list(case),
        "index": index,
        "delta": [float(v) for v in cmd.delta],
        "planned": _stance(plan.stances[index - 1]),
        "measured": _stance(sim.state().to_stance()),
    }
    (HERE / name).write_text(json.dumps(data))
    print(name, cmd.describe())


if __name__ == "__main__":
    model = ao.AthleteModel.load()
    capture(model, (0.5, 5.7, 0.0), 9, "exec_shift_ledge0.5_square.json")
    capture(model, (0.1, 4.1, 30.0), 14, "exec_shift_ledge0.1_30deg.json")
