"""Figures render headless and draw what they claim."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import athlete_opt as ao  # noqa: E402


def test_plot_terrain_and_stance(tmp_path, robot, ledge):
    st = robot.nominal_stance(ao.Pose2(0.5, 0.0, 0.0), ledge).lifted(0)
    ax = ao.viz.plot_terrain(ledge)
    assert ax.get_xlabel() == "x [m]"
    fig = ao.viz.plot_stance(st, ledge, margin=0.1)
    top = fig.axes[0]
    # the CoM marker is where the stance says
    xs = [ln.get_xdata() for ln in top.lines if ln.get_label() == "CoM"]
    np.testing.assert_allclose(np.ravel(xs[0])[0], st.com[0])
    fig.savefig(tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_plot_terrain_with_unknown(tmp_path):
    z = np.zeros((50, 60))
    z[10:20, 10:30] = np.nan
    t = ao.Terrain.from_array(z, resolution=0.1)
    ax = ao.viz.plot_terrain(t)
    ax.figure.savefig(tmp_path / "t.png")


def test_move_plan_storyboard_and_gif(tmp_path, robot, ledge):
    import athlete_opt as ao

    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    poses = [ao.Pose2(x, 0.0, 0.0) for x in (0.0, 0.5, 1.0)]
    plan = ao.MovePlanner(robot, ledge).plan(st, poses)
    fig = ao.viz.plot_move_plan(plan, ledge)
    assert len(fig.axes) == 2 * (len(plan.commands) + 1)
    fig.savefig(tmp_path / "story.png")
    out = ao.viz.animate_move_plan(plan, ledge, tmp_path / "plan.gif")
    from PIL import Image

    with Image.open(out) as im:
        assert im.n_frames == len(plan.commands) + 1
