"""The controllers' boundary: they see the onboard computer, never the simulator's internals.

Checked on the source (imports, attribute reads) and on the running simulator (it provides every
member of the :class:`~athlete_opt.sim.onboard.Onboard` protocol).
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np

import athlete_opt.sim.controllers as controllers
from athlete_opt.sim import Simulator
from athlete_opt.sim.onboard import Onboard

PKG = Path(controllers.__file__).parent


def _trees():
    for path in sorted(PKG.glob("*.py")):
        yield path.name, ast.parse(path.read_text())


def test_controllers_do_not_import_the_simulator():
    for name, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                assert node.module != "athlete_opt.sim.simulator", name
                assert not (node.module or "").startswith("athlete_opt.sim.sensing"), name


def test_controllers_read_no_private_state_nor_ground_truth():
    # ``sim.<attr>`` reads in the controllers: only the Onboard protocol's members
    allowed = {n for n in dir(Onboard) if not n.startswith("_")} | set(
        inspect.get_annotations(Onboard)
    )
    for name, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                if node.value.id == "sim":
                    assert node.attr in allowed, f"{name}: sim.{node.attr}"
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute):
                inner = node.value
                if isinstance(inner.value, ast.Name) and inner.value.id == "self":
                    if inner.attr == "sim":
                        assert node.attr in allowed, f"{name}: self.sim.{node.attr}"


def test_the_simulator_is_an_onboard_computer(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    sim.reset(nominal)
    members = {n for n in dir(Onboard) if not n.startswith("_")} | set(
        inspect.get_annotations(Onboard)
    )
    for name in members:
        assert hasattr(sim, name), name
    # what the sensors read: the true loads plus the drift (zero after a reset), m g in all
    assert sim.sensed_forces().sum() == np.float64(sim.state().contact_forces[:, 2].sum())
    assert sim.tau_measured().shape == (42,)
    assert sim.q.shape == (robot.model.nq,)


def test_the_one_target_ik_picks_the_wrist_as_the_batch_does(robot, flat, nominal):
    # leg_ik has a float path for one target (the controllers' case); the batch path of the
    # same target must give the same joints, reach and verdict, whatever ``near`` is
    from athlete_opt.sim.controllers import leg_ik

    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    rng = np.random.default_rng(5)
    for _ in range(30):
        leg = int(rng.integers(6))
        tgt = nominal.feet[leg] + rng.normal(0.0, 0.15, 3)
        near = nominal.q[7 + 6 * leg : 13 + 6 * leg] + rng.normal(0.0, 0.3, 6)
        near[3:] += rng.choice([0.0, np.pi, -np.pi], 3)  # either wrist solution, wrapped
        heading = float(rng.uniform(-np.pi, np.pi))
        jump = float(rng.choice([0.5, 10.0]))
        one = leg_ik(sim, leg, nominal.chassis, tgt, heading, near, max_jump=jump)
        two = leg_ik(sim, leg, nominal.chassis, np.array([tgt, tgt]), heading, near, jump)
        np.testing.assert_allclose(one[0][0], two[0][0], rtol=0.0, atol=1e-12)
        assert one[1][0] == two[1][0] and bool(one[2][0]) == bool(two[2][0])
