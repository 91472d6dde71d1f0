"""A planned step (JointMove) under the weight-distribution controller: lift, release, load.

What is asserted is physics read from the simulator's own contact forces, checked against
the best force distribution of the stance the robot ends in (``ao.stability.contact_forces``
on the measured stance, solved here, not by the controller): a JointMove that puts a foot
down leaves that foot carrying its share of the weight, also when the plan ends the foot a
few centimetres above the ground (a map or a chassis height that is off) and when its force
sensor has drifted (low: the foot must press harder before the sensor says "touch-down";
high: the airborne foot reads more than the release force). While the foot is in the air it
gets no commanded force, whatever its drifted sensor reads, and the other feet's commanded
forces carry the robot's weight: the step controller's facts
(``tests/test_sim_load_distributor.py``, imported and run here on the JointMove).
"""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import JointMove
from tests.test_sim_load_distributor import (  # the step's facts, asserted on a JointMove too
    run_step,
    test_airborne_foot_gets_no_force_and_ground_carries_weight,  # noqa: F401
    test_feedforward_continuous_when_mark_cleared,  # noqa: F401
    test_ground_correction_moves_nothing,  # noqa: F401
    test_step_completes,  # noqa: F401
)


def planned_step(robot, stance, leg, target, lift=0.25, end_above=0.0, n=12, start_off=None):
    """A step as a C-space planner gives it: lift, swing, descend to ``end_above`` over target.

    ``start_off`` [m]: the plan's foot starts that far from where the stance has it (a plan
    made from the planner's stance, the robot standing where it measured).
    """
    p0 = np.asarray(stance.feet[leg], dtype=float)
    if start_off is not None:
        p0 = p0 + np.asarray(start_off, dtype=float)
    top = max(p0[2], target[2]) + lift
    end = target + np.array([0.0, 0.0, end_above])
    way = [p0, [p0[0], p0[1], top], [target[0], target[1], top], end]
    pts = np.concatenate([np.linspace(way[k], way[k + 1], n) for k in range(3)])
    q, _, ok = robot.leg_ik_batch(leg, stance.chassis, pts)
    assert ok.all()
    t = np.concatenate([k * 3.0 + 3.0 * np.linspace(0.0, 1.0, n) for k in range(3)])
    keep = np.concatenate([[True], np.diff(t) > 1e-9])
    return JointMove((leg,), t[keep], q[keep], label=f"step leg {leg}")


def run(robot, bias: float, end_above: float):
    """Step leg 0 0.3 m forward on flat ground with a JointMove; leg 0's sensor biased."""
    return run_step(robot, bias, lambda st, p: planned_step(robot, st, 0, p, 0.25, end_above))


CASES = {
    "drift-low-150N-ends-3cm-up": (-150.0, 0.03),
    "drift-high-150N": (150.0, 0.0),
}


@pytest.fixture(scope="module", params=list(CASES), ids=list(CASES))
def step_run(request, robot):
    """The JointMove step (the name the load distributor's imported tests use)."""
    return run(robot, *CASES[request.param])


def test_released_in_the_air(step_run):
    """The leg's mark is cleared (released) with its foot off the ground."""
    _, log, _ = step_run
    k = next(i for i, r in enumerate(log) if i > 0 and log[i - 1]["unload"] and not r["unload"])
    assert log[k]["fn"][0] == 0.0


def test_placed_foot_carries_its_share(step_run, robot):
    """At the end the stepped foot carries >= 80 % of its force in the best distribution.

    The reference is solved independently on the stance the robot ends in with all six feet
    on the ground (measured joints); the foot's true normal force is the simulator's contact
    force. Before the load phase a plan ending the foot 3 cm up left it in the air (0 N):
    the next command's stance then stood on five feet.
    """
    res, _, sim = step_run
    assert res.status is ao.Status.OK, res.message
    st = res.state
    best = ao.stability.contact_forces(robot, robot.stance_from_q(st.q, np.ones(6, dtype=bool)))
    assert best.status is ao.Status.OK
    share = float(best.forces[0][2])
    true = float(st.contact_forces[0, 2])
    assert share > 0.1 * sim.weight  # a real share, not a foot the optimum leaves idle
    assert true >= 0.8 * share, (true, share)
    assert sim.loads.contact[0]


def test_start_offset_joined_in_the_air(robot):
    """A plan that starts the foot 4 cm from where it stands lifts it from where it stands.

    The foot lifts straight up and joins the plan in the air: on the ground (true normal force >
    0) the foot moves less than 1 cm horizontally -- a transition to the first sample
    dragged it the 4 cm on the ground (a slip past the 0.03 m limit) -- and it still ends on
    the target.
    """
    off = np.array([0.04, 0.0, 0.0])
    res, log, sim = run_step(
        robot,
        0.0,
        lambda st, p: planned_step(robot, st, 0, p, 0.25, 0.0, start_off=off),
    )
    assert res.status is ao.Status.OK, res.message
    tel = res.telemetry
    on = tel.contact_forces[:, 0, 2] > 0.0
    lifted = int(np.argmin(on))  # the first sample with the foot off the ground
    assert lifted > 0 and not on[lifted]
    feet = tel.feet[: lifted + 1, 0, :2]
    assert np.linalg.norm(feet - feet[0], axis=1).max() < 0.01
    target = sim.robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), sim.terrain).feet[0] + [0.3, 0, 0]
    assert np.linalg.norm(res.state.feet[0, :2] - target[:2]) < 0.015
