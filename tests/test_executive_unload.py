"""Executive: a chassis shift that unloads a drifted leg the stance cannot spare, then its lift.

The stances are base camp closed-loop states (fixtures in ``tests/data``): where the executive
found a leg's force sensor drifting and every force distribution of the stance with that leg
lifted needs more than ``SPARE_UTILIZATION`` of some joint's effort limit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt import scenarios
from athlete_opt.executive import Executive
from athlete_opt.executive.drift import UNLOAD_UTILIZATION, unloading_shift
from athlete_opt.executive.plandb import TokenStatus
from athlete_opt.executive.reactors import cspace
from athlete_opt.moves.shift_path import check_shift_path, planted_shift
from athlete_opt.stability import contact_forces, support_margin

DATA = Path(__file__).resolve().parent / "data"
SPARE = cspace.SPARE_UTILIZATION
sys.path.insert(0, str(DATA))

from make_recentre_fixtures import stance_of  # noqa: E402

#: (fixture, base camp seed, the leg that cannot be spared). Seed 3's is the move planner's
#: stuck call (session 9) where lifting leg 4 needs 0.92 x an effort limit at best; seed 2's
#: the closed loop (session-9 code) when leg 2's sensor came due (-236 N of the motors' 250)
#: where lifting it needs 1.00 x: 13 commands later the motors refused and the run stopped.
CASES = [("basecamp_seed3_stuck", 3, 4), ("unload_seed2", 2, 2)]


def _case(robot, name: str) -> tuple[ao.Stance, ao.Terrain]:
    data = json.loads((DATA / f"{name}.json").read_text())
    if "chassis" in data:
        stance = stance_of(data, robot)
    else:  # make_unload_fixtures: the measured joint angles and contacts
        q = np.array(data["q"])
        stance = robot.stance_from_q(q, data["contacts"])
    return stance, ao.Terrain.load(DATA / f"{name}_terrain.npz")


def _lifted(stance: ao.Stance, leg: int) -> ao.Stance:
    return stance.with_contacts([bool(c) and i != leg for i, c in enumerate(stance.contacts)])


@pytest.fixture(scope="module")
def truths():
    return {seed: scenarios.base_camp(seed=seed).terrain for _, seed, _ in CASES}


@pytest.mark.parametrize(("name", "seed", "leg"), CASES)
def test_the_unloading_shift_brings_the_lift_within_the_margin(robot, name, seed, leg):
    # independently of the search: the robot's path check from the measured joints, the
    # stance it then stands in, and the contact-force QP of that stance with the leg lifted
    stance, local = _case(robot, name)
    now = contact_forces(robot, _lifted(stance, leg), q=stance.q)
    assert now.max_utilization > cspace.SPARE_UTILIZATION  # the verdict that stops the lift
    found = unloading_shift(robot, stance, leg, local, limit=SPARE, aim=UNLOAD_UTILIZATION)
    assert found.success, found.message
    assert found.before == pytest.approx(now.max_utilization, abs=1e-6)
    path = check_shift_path(robot, stance, found.shift)
    assert path.ok, path.message
    after = planted_shift(robot, stance, path)
    np.testing.assert_allclose(after.feet[stance.contacts], stance.feet[stance.contacts], atol=1e-6)
    fr = contact_forces(robot, _lifted(after, leg), q=after.q)
    assert fr.status is ao.Status.OK
    assert fr.max_utilization <= SPARE + 1e-6
    assert support_margin(_lifted(after, leg)) >= 0.1 - 1e-9
    assert float(np.linalg.norm(found.shift[:2])) <= 0.5 + 1e-9 and abs(found.shift[2]) <= 0.2
    again = unloading_shift(robot, stance, leg, local, limit=SPARE, aim=UNLOAD_UTILIZATION)
    # a counted search: the same answer
    np.testing.assert_array_equal(again.shift, found.shift)


@pytest.mark.parametrize(("name", "seed", "leg"), CASES)
def test_in_the_simulator_the_lift_aborts_without_the_shift_and_runs_after_it(
    robot, truths, name, seed, leg
):
    stance, local = _case(robot, name)
    found = unloading_shift(robot, stance, leg, local, limit=SPARE, aim=UNLOAD_UTILIZATION)

    def placed():
        sim = ao.sim.Simulator(robot, truths[seed], seed=seed, faults=ao.sim.Faults.none())
        assert sim.reset(robot.stance_from_q(stance.q, stance.contacts)).contacts.all()
        return sim

    sim = placed()
    plain = sim.execute(cmd.Recalibrate(legs=(leg,)))
    assert plain.status is ao.Status.TORQUE_LIMIT, plain.message  # the motors give out
    sim = placed()
    shifted = sim.execute(cmd.ShiftChassis(*found.shift))
    assert shifted.status.success, shifted.message
    lift = sim.execute(cmd.Recalibrate(legs=(leg,)))
    assert lift.status.success, lift.message
    assert lift.state.contacts.all()


@pytest.mark.parametrize(("name", "seed", "leg"), CASES)
def test_maintain_unloads_recalibrates_and_shifts_back(robot, truths, name, seed, leg):
    stance, local = _case(robot, name)
    sim = ao.sim.Simulator(robot, truths[seed], seed=seed, faults=ao.sim.Faults(0.0))
    sim.reset(robot.stance_from_q(stance.q, stance.contacts))
    ex = Executive(robot, sim, log_path=None, plan_trajectories=False)
    ctx = ex.context
    ctx.local = local
    tok = ex.db.post("route", "goto", {}, owner="operator")
    sim.faults.bias[leg] = 220.0  # drifting; the motors refuse past 250 N
    ctx.forget_state()
    assert [i for i, _ in cspace.drifted_legs(ctx)] == [leg]
    assert cspace.cannot_spare(ctx, (leg,))  # no stance-as-is lift: main stopped here
    c0 = sim.state().q[:3].copy()
    assert cspace.maintain(ctx, tok.id) == ""  # back where the plan has the robot
    kinds = [type(c).__name__ for c in ctx.executed]
    assert kinds == ["ShiftChassis", "Recalibrate", "ShiftChassis"]
    assert ctx.executed[1] == cmd.Recalibrate(legs=(leg,))
    np.testing.assert_allclose(ctx.executed[2].delta, -ctx.executed[0].delta)
    assert sim.faults.bias[leg] == 0.0 and not sim.faults.refusing
    assert sim.state().contacts.all()
    assert np.linalg.norm(sim.state().q[:2] - c0[:2]) < 0.03
    (logged,) = ex.db.tokens(timeline="commands", predicate="unload")
    assert logged.status is TokenStatus.ACHIEVED
    assert logged.params["result"] == f"shifted and recalibrated leg {leg}"
    assert logged.params["back"] == "shifted back"


def test_no_unloading_shift_says_why(robot):
    # base camp seed 7's stuck stance (session 9): leg 2 folded at its hip yaw limit follows
    # few shifts, and lifting leg 1 needs 1.13 x an effort limit; no shift within the bounds
    # brings it to half the limits (checked here with the same force QP on a few of them)
    stance, local = _case(robot, "recentre_seed7")
    found = unloading_shift(robot, stance, 1, local, limit=0.5)
    assert not found.success and found.before > 1.0
    assert found.status is ao.Status.TORQUE_LIMIT
    assert "planted leg 2 cannot follow the shift" in found.message
    assert found.stance is None and not found.shift.any()
    assert "no chassis shift unloads leg 1" in found.summary()
    for d in ([0.1, 0.0, 0.0], [0.0, -0.1, 0.05], [-0.05, 0.0, 0.1]):
        path = check_shift_path(robot, stance, np.array(d))
        if path.ok:
            after = planted_shift(robot, stance, path)
            fr = contact_forces(robot, _lifted(after, 1), q=after.q)
            assert fr.max_utilization > 0.5
