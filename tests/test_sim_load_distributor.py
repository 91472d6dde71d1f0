"""The onboard weight-distribution controller around a lift: a foot in the air carries nothing.

What is asserted is physics checked from the simulator's own contact forces, not from the
controller: while a stepping leg's foot is off the ground (true normal force zero), the
distribution the controller commands gives it no force, the commanded forces of the feet on
the ground carry the robot's weight, and the internal-force correction of the feet on the
ground is self-equilibrated (no net wrench: it moves nothing while the feet stick). A drifted
force sensor (a bias the motors still accept, above the controller's release force) must not
change that; and the commanded feedforward is continuous when the leg's unload mark is
cleared at the top of its lift.
"""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import Step


def log_loads(sim: ao.sim.Simulator) -> list[dict]:
    """Record the weight-distribution controller's state at each of its updates (50 Hz)."""
    loads = sim.loads
    log: list[dict] = []
    update = loads.update

    def logged() -> None:
        update()
        if loads._tick % loads.period == 0:
            log.append(
                {
                    "fn": sim.contacts.normal_forces.copy(),
                    "contact": loads.contact.copy(),
                    "unload": set(loads.unload),
                    "forces": loads.forces.copy(),
                    "corr": loads.corr.copy(),
                    "jb": loads.jb.copy(),
                    "tau_ff": loads.tau_ff.copy(),
                }
            )

    loads.update = logged
    return log


def run_step(
    robot, bias: float, command=None
) -> tuple[ao.sim.ExecutionResult, list[dict], ao.sim.Simulator]:
    """Step leg 0 forward 0.3 m on flat ground, its force sensor biased by ``bias`` [N].

    ``command(stance)`` builds the step (default: a ``Step`` command) from the start stance.
    """
    terrain = ao.Terrain.flat(size=(12.0, 12.0))
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    sim = ao.sim.Simulator(robot, terrain, seed=0, faults=ao.sim.Faults(sensor_drift_rate=0.0))
    sim.reset(stance)
    sim.faults.bias = np.array([bias, 0.0, 0.0, 0.0, 0.0, 0.0])
    log = log_loads(sim)
    target = stance.feet[0] + np.array([0.3, 0.0, 0.0])
    cmd = Step(0, target) if command is None else command(stance, target)
    res = sim.execute(cmd)
    return res, log, sim


@pytest.fixture(scope="module", params=[0.0, 150.0], ids=["no-drift", "drift-150N"])
def step_run(request, robot):
    return run_step(robot, request.param)


def test_step_completes(step_run):
    """The step completes (a 150 N bias is below the 250 N at which the motors refuse)."""
    res, _, _ = step_run
    assert res.status is ao.Status.OK, res.message


def test_airborne_foot_gets_no_force_and_ground_carries_weight(step_run):
    """After the lift, with foot 0 in the air, the commanded forces of the others carry m g."""
    _, log, sim = step_run
    weight = sim.weight
    up = [r for r in log if r["fn"][0] == 0.0 and not r["unload"] and r["fn"][1:].min() > 0.0]
    assert len(up) > 50  # the swing (several seconds at 50 Hz)
    for r in up:
        assert not r["contact"][0]
        assert abs(r["forces"][0]).max() < 1.0
        total = r["forces"][1:, 2].sum()
        assert abs(total - weight) < 0.05 * weight, (total, weight)


def test_ground_correction_moves_nothing(step_run):
    """The correction of the feet on the ground has no net wrench once foot 0 is up.

    Checked at the first update after the mark is cleared and over the swing: a net wrench
    on the chassis from feet that stick would be held by the servos' position errors (the
    measured distribution then leaves the commanded one).
    """
    _, log, sim = step_run
    weight = sim.weight
    up = [r for r in log if r["fn"][0] == 0.0 and not r["unload"] and r["fn"][1:].min() > 0.0]
    for r in up:
        ground = [i for i in range(1, 6) if r["fn"][i] > 0.0]
        net = np.einsum("kij,ki->j", r["jb"][ground], r["corr"][ground])
        assert np.abs(net[:3]).max() < 0.01 * weight, net
        assert np.abs(net[3:]).max() < 0.01 * weight * 1.0, net  # [N m] over ~1 m levers


def test_feedforward_continuous_when_mark_cleared(step_run):
    """Clearing the unload mark with the leg up changes the feedforward by no more than the
    distribution's own smooth drift: the largest per-update change of the ground legs' big
    joints' feedforward across the release is below 2 % of their effort limit."""
    _, log, sim = step_run
    k = next(i for i, r in enumerate(log) if i > 0 and log[i - 1]["unload"] and not r["unload"])
    big = sim.servos.leg_slices[1:, :3].ravel()  # hip yaw, hip pitch, knee pitch of legs 1-5
    jump = np.abs(log[k]["tau_ff"][big] - log[k - 1]["tau_ff"][big]) / sim.servos.limit[big]
    assert jump.max() < 0.02, jump.max()
