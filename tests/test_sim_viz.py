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


def test_telemetry_command_labels_are_readable(results, robot, tmp_path):
    fig = plot_telemetry(results, robot=robot)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    page = fig.bbox
    labels = [t for t in fig.axes[0].texts if t.get_text().strip().isdigit()]
    assert [t.get_text() for t in labels] == ["1", "2"]  # numbered, one per command
    for t in labels:
        assert t.get_rotation() == 0 and t.get_fontsize() >= 7  # horizontal, not tiny
        box = t.get_window_extent(renderer)
        assert page.x0 <= box.x0 and box.x1 <= page.x1 and box.y1 <= page.y1  # not cut off
    for t in fig.texts:  # the key is on the page too
        box = t.get_window_extent(renderer)
        assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0
    key = "\n".join(t.get_text() for t in fig.texts)
    assert "1: HOLD" in key and "2: SHIFT chassis" in key  # the key says what each number is
    fig.savefig(tmp_path / "telemetry.png")


def test_animation_ends_on_the_outcome_with_a_leg_legend(results, robot, flat, tmp_path):
    anim = animate_side(
        results,
        robot,
        terrain=flat,
        path=tmp_path / "a.gif",
        fps=5,
        speed=2.0,
        outcome="goal reached",
    )
    ax = anim._fig.axes[0]
    assert ax.get_title().endswith("goal reached")  # the last frame drawn
    (key,) = anim._fig.legends
    legend = [t.get_text() for t in key.get_texts()]
    assert legend == [f"leg {i}" for i in range(6)]
    anim2 = animate_side(results, robot, terrain=flat, fps=5, speed=2.0)
    anim2._func(list(anim2.new_frame_seq())[-1])  # the last frame: the end of the shift
    assert "[2/2] SHIFT chassis" in anim2._fig.axes[0].get_title()
    import matplotlib.pyplot as plt

    plt.close(anim._fig)
    plt.close(anim2._fig)
