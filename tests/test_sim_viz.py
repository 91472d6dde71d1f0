"""Simulation figures: they draw what the telemetry says."""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import ShiftChassis
from athlete_opt.errors import InvalidInput
from athlete_opt.sim import Simulator
from athlete_opt.viz.sim import animate_side, plot_telemetry


@pytest.fixture(scope="module")
def results(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0)
    sim.reset(nominal)
    return [sim.hold(0.5), sim.execute(ShiftChassis(0.1, 0.0, -0.05))]


def test_plot_telemetry(results, robot):
    fig = plot_telemetry(results, robot=robot)
    ax = fig.axes
    height = ax[0].lines[0].get_ydata()
    tel = ao.sim.Telemetry.concat([r.telemetry for r in results])
    np.testing.assert_allclose(height, tel.base_xyz[:, 2])
    assert len(ax[2].lines) >= 6
    np.testing.assert_allclose(ax[2].lines[0].get_ydata(), tel.contact_forces[:, 0, 2])
    ratio = np.concatenate([ln.get_ydata() for ln in ax[1].lines[:6]])
    assert 0.0 < ratio.max() < 1.0
    fig2 = plot_telemetry(results[0].telemetry)
    assert len(fig2.axes) >= 3
    with pytest.raises(InvalidInput):
        plot_telemetry("nothing")


def test_animate_side_writes_a_gif(results, robot, flat, tmp_path):
    path = tmp_path / "shift.gif"
    anim = animate_side(results, robot, terrain=flat, path=path, fps=5, speed=2.0)
    assert path.stat().st_size > 1000
    assert anim is not None
    from PIL import Image

    with Image.open(path) as im:
        assert im.n_frames >= 3
    with pytest.raises(InvalidInput):
        animate_side(results, robot, axis="z")
