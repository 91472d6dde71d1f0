"""Sensing (athlete_opt.sim.sensing): what the cameras can see and what the satellite map keeps.

Checked against the geometry the module docstring states, worked out here on its own: the six
heads on the chassis rim, their 120 deg fields of view, the 60 deg depression limit, the range
limits, a wall's shadow (a line of sight through the wall is blocked), the noise model
``a + b d^2``, and the satellite map's error field of standard deviation ``sigma``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.sim.sensing import Cameras, observe_terrain, satellite_map
from athlete_opt.terrain import Terrain

BASE_Z = 1.0  # chassis height above the ground [m]; the heads are 0.35 m higher
NO_LEGS = np.zeros((0, 4))


def _base(x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> pin.SE3:
    c, s = math.cos(yaw), math.sin(yaw)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, BASE_Z]))


def _heads(cams: Cameras, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Head positions (x, y) [m] and bearings [rad] for a chassis at the origin."""
    bearing = yaw + cams.first_azimuth + np.arange(cams.count) * 2.0 * math.pi / cams.count
    return cams.radius * np.column_stack([np.cos(bearing), np.sin(bearing)]), bearing


def _cells(obs: Terrain) -> np.ndarray:
    xx, yy = np.meshgrid(obs.x, obs.y)
    return np.stack([xx, yy], axis=-1)


@pytest.fixture(scope="module")
def flat() -> Terrain:
    return Terrain.flat(size=(30.0, 30.0), resolution=0.1)


def test_on_flat_ground_the_cameras_see_their_fields_of_view_and_no_more(flat):
    cams = Cameras()
    obs = observe_terrain(flat, cams, _base(), NO_LEGS, np.random.default_rng(0), (0.0, 0.0))
    assert obs.name == "observed" and obs.resolution == pytest.approx(0.1)
    seen = obs.known
    assert np.all(obs.elevation[seen] == 0.0)  # no noise: the true height, exactly
    pts = _cells(obs)
    heads, bearing = _heads(cams)
    z_c = BASE_Z + cams.height
    near = math.tan(cams.max_depression)  # steeper than 60 deg down is out of view
    must, never = np.zeros(seen.shape, bool), np.ones(seen.shape, bool)
    for (hx, hy), b in zip(heads, bearing, strict=True):
        d = np.hypot(pts[..., 0] - hx, pts[..., 1] - hy)
        rel = np.abs(
            np.remainder(np.arctan2(pts[..., 1] - hy, pts[..., 0] - hx) - b + np.pi, 2 * np.pi)
            - np.pi
        )
        in_fov = rel <= 0.5 * cams.fov
        # well inside the view cone and the ranges: seen; clearly outside it: not by this head
        must |= (rel < 0.5 * cams.fov - 0.05) & (d > z_c / near + 0.1) & (d < cams.max_range - 0.1)
        never &= ~in_fov | (d < z_c / near - 0.1) | (d > cams.max_range + 0.1)
    assert must.sum() > 20_000
    assert np.all(seen[must])
    assert not np.any(seen[never])
    # under the chassis the cameras see nothing
    centre = np.hypot(pts[..., 0], pts[..., 1]) < 0.5
    assert not np.any(seen[centre])


def test_a_wall_taller_than_the_heads_hides_the_ground_behind_it():
    z = np.zeros((201, 301))  # x in [-10, 20], y in [-10, 10] at 0.1 m
    x = -10.0 + 0.1 * np.arange(301)
    y = -10.0 + 0.1 * np.arange(201)
    wall = (x >= 4.0) & (x <= 4.3)
    z[np.ix_(np.abs(y) <= 1.5, wall)] = 2.0
    t = Terrain(z, 0.1, (-10.0, -10.0))
    cams = Cameras()
    obs = observe_terrain(t, cams, _base(), NO_LEGS, np.random.default_rng(0), (0.0, 0.0))
    # the two heads looking along +x sit at (1.04, +-0.6) m, 1.35 m up: every line of sight
    # to the ground at x > 4.6, |y| < 0.3 crosses the wall's footprint below 2 m
    heads, _ = _heads(cams)
    for hx, hy in heads[[0, 5]]:
        for gx, gy in [(5.0, 0.0), (7.0, 0.2), (9.0, -0.2)]:
            s = (4.0 - hx) / (gx - hx)  # where the sight line reaches the wall's face
            assert abs(hy + s * (gy - hy)) < 1.5 and (1.0 - s) * (BASE_Z + cams.height) < 2.0
    pts = _cells(obs)
    behind = (pts[..., 0] > 4.6) & (pts[..., 0] < 9.5) & (np.abs(pts[..., 1]) < 0.3)
    before = (pts[..., 0] > 2.0) & (pts[..., 0] < 3.8) & (np.abs(pts[..., 1]) < 0.3)
    assert behind.sum() > 200 and before.sum() > 50
    assert not np.any(obs.known[behind])
    assert np.all(obs.known[before])
    # the same window on open ground is seen
    open_obs = observe_terrain(
        Terrain(np.zeros_like(z), 0.1, (-10.0, -10.0)),
        cams,
        _base(),
        NO_LEGS,
        np.random.default_rng(0),
        (0.0, 0.0),
    )
    assert np.all(open_obs.known[behind])


def test_the_height_noise_grows_with_the_square_of_the_distance(flat):
    cams = Cameras()
    a, b = 0.002, 0.004
    obs = observe_terrain(flat, cams, _base(), NO_LEGS, np.random.default_rng(4), (a, b))
    pts = _cells(obs)
    err = obs.elevation  # the truth is 0
    r = np.hypot(pts[..., 0], pts[..., 1])
    for lo, hi in [(2.5, 3.0), (5.0, 5.5), (8.0, 8.5)]:
        band = obs.known & (r >= lo) & (r < hi)
        # the distance is from the nearer head (radius 1.2 m, 1.35 m up): between these
        d_lo = math.hypot(lo - cams.radius, BASE_Z + cams.height)
        d_hi = math.hypot(hi, BASE_Z + cams.height)
        std = float(np.std(err[band]))
        assert a + b * d_lo**2 < 1.1 * std and std < 1.1 * (a + b * d_hi**2), (lo, std)
        assert abs(float(np.mean(err[band]))) < 4.0 * std / math.sqrt(band.sum())
    # the same generator state gives the same map
    again = observe_terrain(flat, cams, _base(), NO_LEGS, np.random.default_rng(4), (a, b))
    assert np.array_equal(again.elevation, obs.elevation, equal_nan=True)


def test_slippery_cells_look_slippery_and_friction_is_not_measured():
    t = Terrain.flat(size=(24.0, 24.0), resolution=0.1)
    slip = np.zeros(t.shape, bool)
    slip[:, t.x > 3.0] = True
    t = t.with_layers(slippery=slip, friction=0.3)
    obs = observe_terrain(t, Cameras(), _base(), NO_LEGS, np.random.default_rng(0), (0.0, 0.0))
    pts = _cells(obs)
    seen = obs.known
    assert np.array_equal(obs.slippery[seen], pts[..., 0][seen] > 3.0 + 1e-9)
    assert not np.any(obs.slippery[~seen])
    assert np.all(obs.friction == 0.8)  # the default: the cameras cannot tell


def test_observation_arguments_are_checked(flat):
    cams, rng = Cameras(), np.random.default_rng(0)
    with pytest.raises(InvalidInput, match="max_range"):
        observe_terrain(flat, cams, _base(), NO_LEGS, rng, (0.0, 0.0), max_range=12.0)
    with pytest.raises(InvalidInput, match="resolution"):
        observe_terrain(flat, cams, _base(), NO_LEGS, rng, (0.0, 0.0), resolution=5.0)
    with pytest.raises(OffMap):
        observe_terrain(flat, cams, _base(40.0, 0.0), NO_LEGS, rng, (0.0, 0.0))
    for bad in (
        {"count": 0},
        {"fov": 7.0},
        {"min_range": 11.0},
        {"range_step": 0.0},
        {"max_depression": 0.0},
        {"radius": math.nan},
    ):
        with pytest.raises(InvalidInput):
            Cameras(**bad)


def test_the_satellite_map_is_coarse_and_its_error_has_the_asked_deviation():
    t = Terrain.flat(size=(40.0, 30.0), resolution=0.1, height=0.3)
    fric = np.full(t.shape, 0.8)
    fric[:40, :40] = 0.2  # one 4 m x 4 m corner of low friction
    t = t.with_layers(friction=fric)
    sat0 = satellite_map(t, 2.0, np.random.default_rng(0), 0.0)
    assert sat0.name == "satellite" and sat0.resolution == pytest.approx(2.0)
    assert sat0.shape == (t.shape[0] // 20, t.shape[1] // 20)
    assert np.allclose(sat0.elevation, 0.3, atol=1e-12)  # no error: the (flat) truth
    assert sat0.friction[0, 0] == 0.2 and sat0.friction[0, 1] == 0.2 and sat0.friction[2, 2] == 0.8
    sigma = 0.25
    sat = satellite_map(t, 2.0, np.random.default_rng(7), sigma)
    assert float(np.std(sat.elevation)) == pytest.approx(sigma, rel=1e-9)
    same = satellite_map(t, 2.0, np.random.default_rng(7), sigma)
    assert np.array_equal(same.elevation, sat.elevation)
    other = satellite_map(t, 2.0, np.random.default_rng(8), sigma)
    assert not np.array_equal(other.elevation, sat.elevation)
    with pytest.raises(InvalidInput, match="finer"):
        satellite_map(t, 0.04, np.random.default_rng(0), 0.0)
