"""The physics dry run: per-command outcomes of a command list in a fresh simulator.

Expected values come from geometry and statics (the support polygon of the hexagon stance, the
best static force distribution), never from a run of the simulator itself.
"""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import JointMove, Roll, Rotate, ShiftChassis, Step
from athlete_opt.errors import InvalidInput
from athlete_opt.sim import CommandOutcome, DryRunResult, dry_run
from athlete_opt.stability import contact_forces, support_margin
from athlete_opt.status import Status


@pytest.fixture(scope="module")
def shift_then_unreachable(robot, flat, nominal):
    far = nominal.feet[1] + np.array([4.0, 0.0, 0.0])
    cmds = [ShiftChassis(0.1, 0.0, 0.0), Step(1, far), Roll(1.0, 0.0)]
    return cmds, dry_run(robot, flat, nominal, cmds, seed=0)


def test_dry_run_stops_at_the_first_failing_command(shift_then_unreachable, nominal):
    cmds, res = shift_then_unreachable
    assert isinstance(res, DryRunResult)
    # the step 4 m out is beyond any leg's reach: it fails, and the roll after it is not run
    assert res.status is Status.UNREACHABLE and not res.success
    assert [o.command for o in res.outcomes] == cmds[:2]
    first, second = res.outcomes
    assert isinstance(first, CommandOutcome)
    assert first.success and second.status is Status.UNREACHABLE
    # the shift moved the chassis 10 cm forward, the feet stayed where they were
    moved = first.stance.chassis.translation - nominal.chassis.translation
    assert moved[0] == pytest.approx(0.1, abs=0.01)
    assert abs(moved[1]) < 0.01
    assert np.abs(first.stance.feet - nominal.feet).max() < 0.02
    # the refused step moved nothing: it took no time, the stance is the one the shift left
    assert second.duration == 0.0
    assert np.abs(second.stance.feet - first.stance.feet).max() < 1e-3
    assert np.abs(res.final_stance.feet - first.stance.feet).max() < 1e-3
    assert first.duration >= 1.0  # a 10 cm minimum-jerk shift plus the settle period
    assert res.solve_time > 0.0
    assert "reach" in second.message


def test_dry_run_margin_and_torques_match_the_statics(shift_then_unreachable, robot, nominal):
    _, res = shift_then_unreachable
    first = res.outcomes[0]
    # all six wheels on the ground: the margin is the hexagon's inradius at the start and the
    # CoM moving 10 cm forward can shrink it by at most 10 cm
    m0 = support_margin(nominal)
    assert m0 - 0.1 - 0.02 <= first.min_margin <= m0 + 0.01
    # no force distribution holds the stance with a smaller largest torque utilisation than the
    # best one (friction 1.0, more than the ground's), so the per-leg maxima cannot all be below
    best = contact_forces(robot, nominal, mu=1.0)
    assert best.success
    ratio = first.max_torque_ratio
    assert ratio.shape == (6,) and not ratio.flags.writeable
    assert np.all((ratio > 0.0) & (ratio <= 1.0))
    assert ratio.max() >= 0.95 * best.max_utilization
    assert not first.slip


def test_dry_run_without_commands_is_the_settled_stance(robot, flat, nominal):
    res = dry_run(robot, flat, nominal, [], seed=3, dt=2e-3)
    assert res.success and res.outcomes == []
    # settling on the ground moves the feet by the contact penetration and servo sag only
    assert np.abs(res.final_stance.feet - nominal.feet).max() < 0.02
    assert res.final_stance.contacts.all()


@pytest.mark.parametrize(
    ("kwargs", "what"),
    [
        ({"commands": [Roll(1.0, 0.0), "roll 1 m"]}, r"commands\[1\]"),
        ({"commands": 5}, "iterable"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"dt": 0.01}, "dt"),
    ],
)
def test_dry_run_bad_input_is_a_typed_error(robot, flat, nominal, kwargs, what):
    args = {"commands": [Roll(1.0, 0.0)], **kwargs}
    with pytest.raises(InvalidInput, match=what):
        dry_run(robot, flat, nominal, **args)


def test_dry_run_is_exported():
    assert ao.sim.dry_run is dry_run
    for name in ("dry_run", "DryRunResult", "CommandOutcome"):
        assert name in ao.sim.__all__


def test_dry_run_checks_every_command_before_simulating(robot, flat, nominal):
    # commands[0] would be refused only once simulated (a 200 rad turn, > 600 s at the wheels'
    # speed, needs the stance's geometry); commands[1] is past the URDF limit (hip_yaw 1.4 rad
    # > 1.05): the up-front check reports commands[1], so nothing was run before it
    q0 = nominal.q[robot.v_indices(0) + 1]
    q1 = q0.copy()
    q1[0] = 1.4
    bad = JointMove((0,), [0.0, 2.0], np.stack([q0, q1]))
    with pytest.raises(InvalidInput, match=r"commands\[1\] .*leg0_hip_yaw.*1\.400 rad"):
        dry_run(robot, flat, nominal, [Rotate(200.0), bad, Roll(0.5, 0.0)], seed=0)


def test_dry_run_names_a_command_refused_while_running(robot, flat, nominal):
    with pytest.raises(InvalidInput, match=r"commands\[0\] .*max_duration"):
        dry_run(robot, flat, nominal, [Rotate(200.0)], seed=0)
