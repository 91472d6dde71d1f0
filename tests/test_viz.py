"""Figures render headless and draw what they claim."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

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


# ---------------------------------------------------------------- figures say what they show
def _refined_route_map():
    fine = ao.Terrain.flat(size=(40.0, 20.0), center=(10.0, 0.0), resolution=0.1)
    rp = ao.RoutePlanner(fine.coarsen(20), cell_size=4.0, edge_margin=0.0)
    xx, yy = np.meshgrid(fine.x, fine.y)
    seen = (np.abs(xx - 14.0) < 10.0) & (np.abs(yy) < 4.0)  # the camera window
    return rp.refine(fine.with_elevation(np.where(seen, 0.0, np.nan)))


def test_route_history_draws_and_counts_the_camera_cells(tmp_path):
    from matplotlib.collections import LineCollection

    rp = _refined_route_map()
    mask = np.asarray(rp.observed_mask)
    n = int(mask.sum())
    assert 0 < n < mask.size
    route = np.array([[-8.0, 0.0], [28.0, 0.0]])
    executed = np.array([[-8.0, 0.0], [0.0, 0.1], [10.0, 0.0]])
    ax = ao.viz.plot_route_history(rp, [route], executed)
    assert ax.get_title() == f"route map: {n} cells from the cameras (cyan), 1 route"
    # the tint image is the mask itself, cell for cell
    tint = ax.images[-1].get_array()
    np.testing.assert_array_equal(np.asarray(tint)[..., 3] > 0, mask)
    # every outline segment separates a camera cell from a satellite cell (or the map edge)
    (outline,) = [c for c in ax.collections if isinstance(c, LineCollection)][-1:]
    segs = np.array(outline.get_segments())
    assert len(segs) > 0
    cs = rp.cell_size
    rows, cols = mask.shape

    def seen(p):
        c = np.floor((p - np.asarray(rp.origin) + 0.5 * cs) / cs).astype(int)  # (col, row)
        return bool(0 <= c[1] < rows and 0 <= c[0] < cols and mask[c[1], c[0]])

    for a, b in segs:
        mid, d = (a + b) / 2, (b - a) / np.linalg.norm(b - a)
        normal = np.array([-d[1], d[0]]) * 0.1 * cs
        assert seen(mid + normal) != seen(mid - normal)
    assert abs(np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1) - cs).max() < 1e-9
    # the last route shows around the executed path: wider, and drawn under it
    lines = {ln.get_label(): ln for ln in ax.lines}
    assert lines["route"].get_linewidth() > 2 * lines["chassis (executed)"].get_linewidth()
    assert lines["route"].get_zorder() < lines["chassis (executed)"].get_zorder()
    ax.figure.savefig(tmp_path / "route_map.png")
    ax2 = ao.viz.plot_route_history(rp, [route, route + [0, 1]], executed)
    assert ax2.get_title().endswith(", 2 routes")


def test_terrain_colour_bar_spans_the_terrain(ledge):
    ax = ao.viz.plot_terrain(ledge)
    cbar = ax.figure.axes[-1]
    lo, hi = cbar.get_ylim()
    assert (lo, hi) == pytest.approx((0.0, 0.5))  # not below the lowest ground


def test_stance_legend_covers_no_foot(robot, ledge):
    st = robot.nominal_stance(ao.Pose2(0.5, 0.0, 0.0), ledge)
    fig = ao.viz.plot_stance(st, ledge)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:2]:
        box = ax.get_legend().get_window_extent(renderer)
        feet = st.feet[:, [0, 1]] if ax is fig.axes[0] else st.feet[:, [0, 2]]  # top, side
        for p in ax.transData.transform(feet):
            assert not box.contains(*p)
        label = ax.xaxis.label.get_window_extent(renderer)
        assert not box.overlaps(label)  # nor the axis label
        assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1  # and it is on the page


def test_viz_lists_functions_not_modules():
    names = dir(ao.viz)
    assert "Viewer" in names and "plot_terrain" in names
    for module in ("sim", "route", "terrain", "stance", "footholds", "_common"):
        assert module not in names
    from athlete_opt.viz.sim import plot_telemetry  # the submodules still import

    assert plot_telemetry is ao.viz.plot_telemetry


def test_plot_foothold_returns_its_axes(robot, ledge):
    from matplotlib.axes import Axes

    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    fh = ao.footholds.solve_foothold(robot, st, 0, ledge, (1.0, 0.0))
    ax = ao.viz.plot_foothold(fh, terrain=ledge)
    assert isinstance(ax, Axes)
    assert "Returns:" in ao.viz.plot_foothold.__doc__ and "Axes" in ao.viz.plot_foothold.__doc__
