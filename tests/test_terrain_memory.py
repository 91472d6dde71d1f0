"""Terrain memory: inverse-variance fusion, an edge-keeping median, blind spots, lines of sight."""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.executive import TerrainMemory, nan_median_filter
from athlete_opt.executive.terrain_memory import line_of_sight_bounds


def window(z, x0=-2.0, y0=-2.0, res=0.1):
    return ao.Terrain(np.asarray(z, dtype=float), res, origin=(x0, y0), name="observed")


def test_fusion_is_the_inverse_variance_mean():
    rng = np.random.default_rng(0)
    a, b = 0.005, 0.0005
    mem = TerrainMemory(noise=(a, b), median=1, fill_radius=0.0)
    z1 = 0.3 + 0.01 * rng.normal(size=(41, 41))
    z2 = 0.3 + 0.01 * rng.normal(size=(41, 41))
    t1, t2 = window(z1), window(z2)
    v1, v2 = np.array([0.0, 0.0, 1.5]), np.array([3.0, 1.0, 1.5])
    mem.add(t1, v1)
    mem.add(t2, v2)
    xx, yy = np.meshgrid(t1.x, t1.y)
    # heights differ from 0.3 by ~1 cm, so the vertical distance uses each sample's own z:
    d1 = (xx - v1[0]) ** 2 + (yy - v1[1]) ** 2 + (z1 - v1[2]) ** 2
    d2 = (xx - v2[0]) ** 2 + (yy - v2[1]) ** 2 + (z2 - v2[2]) ** 2
    w1, w2 = 1.0 / (a + b * d1) ** 2, 1.0 / (a + b * d2) ** 2
    np.testing.assert_allclose(mem.fused(t1), (w1 * z1 + w2 * z2) / (w1 + w2), atol=1e-12)
    np.testing.assert_allclose(mem.sigma(t1), 1.0 / np.sqrt(w1 + w2), rtol=1e-12)
    assert mem.observations == 2


def test_partial_windows_grow_the_grid_and_unseen_cells_stay_unknown():
    mem = TerrainMemory(median=1, fill_radius=0.0)
    z = np.full((21, 21), 0.5)
    z[:, :10] = np.nan  # the left half unseen
    mem.add(window(z, 0.0, 0.0), (1.0, 1.0))
    mem.add(window(np.full((21, 21), 0.2), 1.5, 0.0), (2.5, 1.0))  # overlaps x in [1.5, 2]
    big = window(np.zeros((21, 41)), 0.0, 0.0)
    f = mem.fused(big)
    assert np.all(np.isnan(f[:, :10]))  # never seen
    np.testing.assert_allclose(f[:, 10:15], 0.5)  # seen once, at 0.5
    assert np.all(f[:, 16:21] < 0.5) and np.all(f[:, 16:21] > 0.2)  # seen twice: between
    np.testing.assert_allclose(f[:, 21:36], 0.2)


def test_median_removes_spikes_and_keeps_a_ledge_edge():
    z = np.zeros((30, 30))
    z[:, 15:] = 0.5  # a ledge
    z[7, 5] = 0.3  # a single-cell spike
    z[20, 22] = np.nan
    m = nan_median_filter(z, 3)
    assert m[7, 5] == 0.0
    np.testing.assert_array_equal(m[:, :15][~np.isnan(m[:, :15])], 0.0)
    np.testing.assert_array_equal(m[:, 15:][~np.isnan(m[:, 15:])], 0.5)
    assert np.isnan(m[20, 22])
    with pytest.raises(ao.errors.InvalidInput):
        nan_median_filter(z, 2)


def test_local_fills_blind_spots_near_known_ground_only():
    mem = TerrainMemory(fill_radius=0.5)
    z = np.full((41, 41), 0.1)
    z[18:23, 18:23] = np.nan  # a 0.5 m hole under the chassis: filled
    z[:, 35:] = np.nan  # a band 0.6 m wide at the edge: only its first 0.5 m filled
    t = window(z)
    local = mem.update(t, (0.0, 0.0, 1.5))
    lz = np.asarray(local.elevation)
    np.testing.assert_allclose(lz[18:23, 18:23], 0.1)
    assert np.all(np.isfinite(lz[:, 35:40])) and np.all(np.isnan(lz[:, 40]))


def test_bad_input():
    with pytest.raises(ao.errors.InvalidInput):
        TerrainMemory(noise=(0.0, 0.1))
    with pytest.raises(ao.errors.InvalidInput):
        TerrainMemory(median=4)
    mem = TerrainMemory()
    with pytest.raises(ao.errors.InvalidInput):
        mem.fused(window(np.zeros((5, 5))))  # empty memory
    with pytest.raises(ao.errors.InvalidInput):
        mem.add(window(np.zeros((5, 5))), (np.nan, 0.0))
    mem.add(window(np.zeros((5, 5))), (0.0, 0.0))
    with pytest.raises(ao.errors.InvalidInput):
        mem.add(window(np.zeros((5, 5)), res=0.2), (0.0, 0.0))  # another resolution
    with pytest.raises(ao.errors.InvalidInput):
        mem.add(window(np.zeros((5, 5)), x0=0.05), (0.0, 0.0))  # grid not aligned


def test_line_of_sight_bounds_by_hand():
    # flat ground at 0 seen from a camera 2 m up at the origin, a band x in [4, 5) unseen: a
    # cell of the band lies below the lowest line of sight to the ground beyond it (the
    # nearest seen cell, at x = 5, raised by 3 sigma of its noise)
    a, b = 0.005, 0.0005
    z = np.zeros((41, 121))
    t = window(z, x0=-2.0, y0=-2.0)
    band = (t.x >= 4.0 - 1e-9) & (t.x < 5.0 - 1e-9)
    z[:, band] = np.nan
    bound = line_of_sight_bounds(window(z, x0=-2.0, y0=-2.0), (0.0, 0.0, 2.0), (a, b))
    row, col = 20, int(np.argmin(np.abs(t.x - 4.5)))
    r_y = 5.0
    sigma = a + b * (r_y**2 + 4.0)
    expected = 2.0 + 4.5 * (3.0 * sigma - 2.0) / r_y
    assert abs(bound[row, col] - expected) < 0.03
    assert np.all(np.isinf(bound[np.isfinite(z)]))  # seen cells have no bound
    # a 0.5 m rock at x in [3, 3.5) and nothing seen past it: the cells behind lie below
    # the grazing line over its top (raised by one sigma); the ground in front is flat, so
    # the rock is a crest
    z = np.zeros((41, 121))
    z[:, (t.x >= 3.0 - 1e-9) & (t.x < 3.5 - 1e-9)] = 0.5
    z[:, t.x >= 3.5 - 1e-9] = np.nan
    seen = ao.Terrain(z, 0.1, origin=(-2.0, -2.0), features={"max_range": 10.0})
    bound = line_of_sight_bounds(seen, (0.0, 0.0, 2.0), (a, b))
    col = int(np.argmin(np.abs(t.x - 5.0)))
    r_p = 3.4
    sigma = a + b * (r_p**2 + 1.5**2)
    expected = 2.0 + 5.0 * (0.5 + sigma - 2.0) / r_p
    assert abs(bound[row, col] - expected) < 0.05
    # within 0.3 m of the seen rock top no bound below it is trusted
    assert np.all(np.isinf(bound[row, (t.x > 3.45) & (t.x < 3.75)]))
    # flat ground then nothing seen (a wall too high for the cameras, a leg's shadow): no
    # crest, no bound past the last seen cell
    z = np.zeros((41, 121))
    z[:, t.x >= 3.5 - 1e-9] = np.nan
    seen = ao.Terrain(z, 0.1, origin=(-2.0, -2.0), features={"max_range": 10.0})
    bound = line_of_sight_bounds(seen, (0.0, 0.0, 2.0), (a, b))
    assert np.all(np.isinf(bound[:, t.x > 3.6]))


def test_a_viewpoint_without_height_gives_the_nearest_fill():
    z = np.zeros((41, 41))
    z[:, 25:30] = np.nan
    z[:, 20:25] = 0.8
    t = window(z)
    flat = TerrainMemory(camera_height=None)
    mem = TerrainMemory()
    flat.add(t, (0.0, 0.0, 1.5))
    mem.add(t, (0.0, 0.0))  # no z: no line-of-sight bounds
    assert np.all(np.isinf(mem.bound(t)))
    np.testing.assert_allclose(mem.local(t).elevation, flat.local(t).elevation, atol=1e-12)
    assert mem.filled(t)[:, 25:30].all() and not mem.filled(t)[:, :25].any()


def test_bad_camera_settings():
    with pytest.raises(ao.errors.InvalidInput):
        TerrainMemory(camera_height=float("nan"))
    with pytest.raises(ao.errors.InvalidInput):
        TerrainMemory(camera_radius=-1.0)
