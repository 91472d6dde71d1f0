"""Tests of athlete_opt.terrain: geometry facts checked independently of the implementation."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.terrain import Terrain


def plane_terrain(a: float, b: float, c: float, shape=(12, 15), res=0.1, origin=(-0.3, 0.2)):
    rows, cols = shape
    x = origin[0] + np.arange(cols) * res
    y = origin[1] + np.arange(rows) * res
    xx, yy = np.meshgrid(x, y)
    return Terrain.from_array(a * xx + b * yy + c, res, origin)


# -------------------------------------------------------------------------------------------------
# construction, orientation, grid description
# -------------------------------------------------------------------------------------------------


def test_from_array_orientation():
    z = np.zeros((6, 8))
    z[2, 5] = 1.0
    t = Terrain.from_array(z, resolution=0.25, origin=(1.0, -2.0))
    x, y = 1.0 + 5 * 0.25, -2.0 + 2 * 0.25
    assert t.height_at((x, y)) == pytest.approx(1.0)
    assert t.height_at((x + 0.25, y)) == pytest.approx(0.0)
    assert t.height_at((x, y + 0.25)) == pytest.approx(0.0)
    assert t.x[5] == pytest.approx(x) and t.y[2] == pytest.approx(y)
    assert t.shape == (6, 8)
    assert t.bounds == pytest.approx((1.0, 1.0 + 7 * 0.25, -2.0, -2.0 + 5 * 0.25))
    assert tuple(t.cell_of((x, y))) == (2, 5)


def test_arrays_are_readonly_copies():
    z = np.zeros((3, 3))
    t = Terrain.from_array(z)
    z[0, 0] = 5.0
    assert t.elevation[0, 0] == 0.0
    for arr in (t.elevation, t.known, t.friction, t.slippery):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0, 0] = 1
    with pytest.raises(AttributeError):
        t.name = "other"


def test_pickle_and_deepcopy_stay_readonly():
    t = Terrain.boulders(size=(2.0, 2.0), resolution=0.1, density=1.0)
    for u in (pickle.loads(pickle.dumps(t)), copy.deepcopy(t)):
        np.testing.assert_array_equal(u.elevation, t.elevation)
        np.testing.assert_array_equal(u.features["rocks"], t.features["rocks"])
        assert not u.elevation.flags.writeable and not u.features["rocks"].flags.writeable
        assert u.origin == t.origin and u.name == t.name


#: a terrain pickled (protocol 4) by athlete-opt before ``athlete_opt.terrain`` became a package
_OLD_PICKLE = (
    "gASV6wEAAAAAAACME2F0aGxldGVfb3B0LnRlcnJhaW6UjAhfcmVidWlsZJSTlCiMFm51bXB5Ll9jb3JlLm11bHRp"
    "YXJyYXmUjAxfcmVjb25zdHJ1Y3SUk5SMBW51bXB5lIwHbmRhcnJheZSTlEsAhZRDAWKUh5RSlChLAUsCSwOGlGgG"
    "jAVkdHlwZZSTlIwCZjiUiYiHlFKUKEsDjAE8lE5OTkr/////Sv////9LAHSUYolDMAAAAAAAAAAAAAAAAAAA4D8A"
    "AAAAAAD4fwAAAAAAAPA/AAAAAAAA+D8AAAAAAAAAQJR0lGJHP9AAAAAAAABHP/AAAAAAAABHwAAAAAAAAACGlGgF"
    "aAhLAIWUaAqHlFKUKEsBSwJLA4aUaBKJQzCamZmZmZnpPzMzMzMzM9M/mpmZmZmZ6T+amZmZmZnpP5qZmZmZmek/"
    "mpmZmZmZuT+UdJRiaAVoCEsAhZRoCoeUUpQoSwFLAksDhpRoD4wCYjGUiYiHlFKUKEsDjAF8lE5OTkr/////Sv//"
    "//9LAHSUYolDBgABAAAAAJR0lGKMBHRpbnmUfZQojARraW5klIwEdGVzdJSMBXJvY2tzlGgFaAhLAIWUaAqHlFKU"
    "KEsBSwFLAoaUaBKJQxAAAAAAAADwPwAAAAAAAABAlHSUYnV0lFKULg=="
)


def test_a_terrain_pickled_before_the_package_split_loads_and_pickles_alike():
    import base64

    old = base64.b64decode(_OLD_PICKLE)
    t = pickle.loads(old)
    assert isinstance(t, Terrain) and t.name == "tiny"
    assert np.array_equal(t.elevation, [[0.0, 0.5, np.nan], [1.0, 1.5, 2.0]], equal_nan=True)
    assert t.known.tolist() == [[True, True, False], [True, True, True]]
    assert t.friction.tolist() == [[0.8, 0.3, 0.8], [0.8, 0.8, 0.1]]
    assert t.slippery.tolist() == [[False, True, False], [False, False, False]]
    assert (t.resolution, t.origin) == (0.25, (1.0, -2.0))
    assert t.features["kind"] == "test" and t.features["rocks"].tolist() == [[1.0, 2.0]]
    assert not t.elevation.flags.writeable and not t.features["rocks"].flags.writeable
    # the same terrain built today pickles to the same bytes (they name the rebuild function
    # where the old ones do)
    same = Terrain.from_array(
        [[0.0, 0.5, np.nan], [1.0, 1.5, 2.0]],
        0.25,
        (1.0, -2.0),
        friction=[[0.8, 0.3, 0.8], [0.8, 0.8, 0.1]],
        slippery=[[False, True, False], [False, False, False]],
        name="tiny",
        features={"kind": "test", "rocks": np.array([[1.0, 2.0]])},
    )
    fresh = pickle.dumps(same, protocol=4)
    assert b"\x8c\x13athlete_opt.terrain\x94\x8c\x08_rebuild" in fresh
    assert fresh == old


def test_default_layers_and_custom_layers():
    t = Terrain.from_array(np.zeros((3, 4)))
    assert np.all(t.friction == 0.8) and not t.slippery.any()
    mu = np.full((3, 4), 0.5)
    mu[1, 2] = 0.1
    sl = np.zeros((3, 4), bool)
    sl[1, 2] = True
    t = Terrain.from_array(np.zeros((3, 4)), friction=mu, slippery=sl)
    assert t.friction_at((2.0, 1.0)) == pytest.approx(0.1)
    assert t.friction_at((2.4, 0.6)) == pytest.approx(0.1)  # nearest cell
    assert t.friction_at([[0.0, 0.0], [3.0, 2.0]]) == pytest.approx([0.5, 0.5])
    assert t.slippery_at((2.0, 1.0)) is True
    assert list(t.slippery_at([[0.0, 0.0], [2.0, 1.0]])) == [False, True]
    t2 = t.with_layers(friction=0.3)
    assert np.all(t2.friction == 0.3) and t2.slippery[1, 2]


def test_repr_mentions_the_essentials():
    t = Terrain.ledge(size=(2.0, 1.0), resolution=0.5).with_unknown(np.eye(3, 5, dtype=bool))
    text = repr(t)
    for piece in ("ledge", "(3, 5)", "0.5 m", "x=[-1, 1]", "known=80.0%"):
        assert piece in text


# -------------------------------------------------------------------------------------------------
# interpolation and NaN handling
# -------------------------------------------------------------------------------------------------


def test_bilinear_exact_on_plane_random_points():
    rng = np.random.default_rng(1)
    t = plane_terrain(0.7, -1.3, 0.25)
    xmin, xmax, ymin, ymax = t.bounds
    pts = np.column_stack([rng.uniform(xmin, xmax, 500), rng.uniform(ymin, ymax, 500)])
    expected = 0.7 * pts[:, 0] - 1.3 * pts[:, 1] + 0.25
    np.testing.assert_allclose(t.height_at(pts), expected, atol=1e-12)
    # corners of the map are on the map
    corners = [(xmin, ymin), (xmax, ymax), (xmin, ymax), (xmax, ymin)]
    np.testing.assert_allclose(
        t.height_at(corners), [0.7 * x - 1.3 * y + 0.25 for x, y in corners], atol=1e-12
    )


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(-3, 3),
    b=st.floats(-3, 3),
    c=st.floats(-10, 10),
    u=st.floats(0, 1),
    v=st.floats(0, 1),
    res=st.floats(0.01, 2.0),
)
def test_property_plane_interpolation_and_normal(a, b, c, u, v, res):
    t = plane_terrain(a, b, c, shape=(5, 7), res=res, origin=(3.0, -4.0))
    xmin, xmax, ymin, ymax = t.bounds
    x, y = xmin + u * (xmax - xmin), ymin + v * (ymax - ymin)
    scale = 1.0 + abs(c) + (abs(a) + abs(b)) * (10 * res + 5)
    assert t.height_at((x, y)) == pytest.approx(a * x + b * y + c, abs=1e-10 * scale)
    n = t.normal_at((x, y))
    expected = np.array([-a, -b, 1.0]) / math.sqrt(a * a + b * b + 1.0)
    np.testing.assert_allclose(n, expected, atol=1e-8)
    assert t.slope_at((x, y)) == pytest.approx(math.atan(math.hypot(a, b)), abs=1e-8)


def test_bilinear_midpoint_of_a_cell():
    t = Terrain.from_array([[0.0, 1.0], [2.0, 7.0]], resolution=2.0)
    assert t.height_at((1.0, 1.0)) == pytest.approx(2.5)  # mean of the four corners
    assert t.height_at((1.0, 0.0)) == pytest.approx(0.5)
    assert t.height_at((0.0, 1.0)) == pytest.approx(1.0)


def test_unknown_cells_give_nan():
    z = np.arange(20.0).reshape(4, 5)
    z[1, 2] = np.nan
    t = Terrain.from_array(z, resolution=1.0)
    assert not t.known[1, 2] and t.known.sum() == 19
    assert t.known_fraction == pytest.approx(19 / 20)
    assert math.isnan(t.height_at((2.0, 1.0)))  # on the unknown cell
    assert math.isnan(t.height_at((2.5, 1.5)))  # a neighbour of the cell is unknown
    assert math.isnan(t.height_at((1.2, 0.3)))
    assert t.height_at((3.5, 2.5)) == pytest.approx(z[2, 3] + 0.5 + 0.5 * 5)  # far away
    assert np.all(np.isnan(t.normal_at((2.0, 1.0))))
    grad_x, _ = t.gradient_grid()
    assert math.isnan(grad_x[1, 1]) and grad_x[3, 3] == pytest.approx(1.0)


def test_single_point_vs_batch_shapes():
    t = Terrain.flat(size=(2.0, 2.0), resolution=0.5, height=0.3)
    assert isinstance(t.height_at((0.0, 0.0)), float)
    assert t.height_at(np.zeros((4, 2))).shape == (4,)
    assert t.height_at(np.zeros((0, 2))).shape == (0,)
    assert t.normal_at((0.0, 0.0)).shape == (3,)
    assert t.normal_at(np.zeros((3, 2))).shape == (3, 3)
    assert isinstance(t.slope_at((0.0, 0.0)), float)
    assert t.contains((0.0, 0.0)) is True
    assert list(t.contains([[0.0, 0.0], [5.0, 0.0], [1.0, -1.0]])) == [True, False, True]


def test_off_map_queries():
    t = Terrain.flat(size=(4.0, 2.0), resolution=0.5)
    with pytest.raises(OffMap, match=r"point 1 .*x=2\.5.*x in \[-2, 2\]"):
        t.height_at([[0.0, 0.0], [2.5, 0.0]])
    with pytest.raises(OffMap):
        t.normal_at((0.0, 1.01))
    with pytest.raises(OffMap):
        t.slope_at((-3.0, 0.0))
    with pytest.raises(OffMap):
        t.friction_at((0.0, 5.0))
    with pytest.raises(OffMap):
        t.slippery_at((0.0, 5.0))
    h = t.height_at([[0.0, 0.0], [2.5, 0.0]], outside="nan")
    assert h[0] == 0.0 and math.isnan(h[1])
    assert math.isnan(t.height_at((9.0, 9.0), outside="nan"))
    assert np.all(np.isnan(t.normal_at([[9.0, 9.0]], outside="nan")))
    assert math.isnan(t.friction_at((9.0, 9.0), outside="nan"))
    assert np.all(t.cell_of([[9.0, 9.0]], outside="nan") == -1)
    assert issubclass(OffMap, InvalidInput)


@pytest.mark.parametrize(
    "xy, match",
    [
        (np.zeros((3, 3)), "shape"),
        (np.zeros((2, 2, 2)), "shape"),
        ([np.nan, 0.0], "finite"),
        ("ab", "array"),
    ],
)
def test_bad_query_points(xy, match):
    t = Terrain.flat(size=(2.0, 2.0), resolution=0.5)
    with pytest.raises(InvalidInput, match=match):
        t.height_at(xy)


def test_bad_outside_argument():
    t = Terrain.flat(size=(2.0, 2.0), resolution=0.5)
    with pytest.raises(InvalidInput, match="outside"):
        t.height_at((0.0, 0.0), outside="clip")


# -------------------------------------------------------------------------------------------------
# constructor validation (every error path)
# -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"elevation": np.zeros(5)}, "2-D"),
        ({"elevation": np.zeros((2, 2, 2))}, "2-D"),
        ({"elevation": np.zeros((1, 5))}, "2 x 2"),
        ({"elevation": np.full((3, 3), np.nan)}, "all NaN"),
        ({"elevation": np.array([[0.0, np.inf], [0.0, 0.0]])}, "inf"),
        ({"elevation": [["a", "b"], ["c", "d"]]}, "array of numbers"),
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": -0.1}, "resolution"),
        ({"resolution": np.nan}, "resolution"),
        ({"resolution": "fine"}, "resolution"),
        ({"origin": (0.0, np.inf)}, "origin"),
        ({"origin": (0.0, 1.0, 2.0)}, "origin"),
        ({"friction": np.ones((2, 3))}, "friction"),
        ({"friction": -0.1}, "friction"),
        ({"friction": np.full((3, 3), np.nan)}, "friction"),
        ({"slippery": np.ones((2, 2), bool)}, "slippery"),
        ({"slippery": np.full((3, 3), 0.5)}, "slippery"),
        ({"name": 3}, "name"),
        ({"features": [1, 2]}, "features"),
    ],
)
def test_constructor_validation(kwargs, match):
    args = {"elevation": np.zeros((3, 3)), "resolution": 0.1, **kwargs}
    with pytest.raises(InvalidInput, match=match):
        Terrain(**args)


def test_layers_accept_scalars_and_ints():
    t = Terrain(np.zeros((3, 3)), 0.1, friction=0.0, slippery=np.eye(3, dtype=int))
    assert np.all(t.friction == 0.0) and t.slippery.dtype == bool and t.slippery[1, 1]


@pytest.mark.parametrize(
    "build, match",
    [
        (lambda: Terrain.flat(size=(0.0, 1.0)), "size"),
        (lambda: Terrain.flat(size=(0.01, 1.0), resolution=0.05), "2 x 2"),
        (lambda: Terrain.flat(size=(1e5, 1e5), resolution=0.01), "coarser"),
        (lambda: Terrain.flat(resolution=-1.0), "resolution"),
        (lambda: Terrain.flat(center=(np.nan, 0.0)), "center"),
        (lambda: Terrain.ledge(height=np.nan), "height"),
        (lambda: Terrain.ramp(angle=math.pi / 2), "angle"),
        (lambda: Terrain.boulders(density=-1.0), "density"),
        (lambda: Terrain.boulders(sizes=(0.8, 0.3)), "min <= max"),
        (lambda: Terrain.boulders(sizes=(0.0, 0.3)), "sizes"),
        (lambda: Terrain.boulders(rocks=[(0, 0, 1.0)]), "shape"),
        (lambda: Terrain.boulders(rocks=[(0, 0, -1.0, 0.5)]), "diameter"),
        (lambda: Terrain.boulders(clear=[(0, 0, -1.0)]), "radii"),
        (lambda: Terrain.boulders(height_ratio=0.0), "height_ratio"),
        (lambda: Terrain.crater(radius=0.0), "radius"),
        (lambda: Terrain.crater(depth=-1.0), "depth"),
    ],
)
def test_generator_validation(build, match):
    with pytest.raises(InvalidInput, match=match):
        build()


# absurd magnitudes (NaN, inf, a unit slip, a sentinel): each is refused with the sane range
ABSURD = [
    (lambda: Terrain.ledge(height=1e9), r"height.*sane range.*10000"),
    (lambda: Terrain.ledge(height=-1e5), r"height.*sane range"),
    (lambda: Terrain.ledge(distance=1e9), r"distance.*sane range.*1e\+06"),
    (lambda: Terrain.ledge(distance=math.inf), "distance.*finite"),
    (lambda: Terrain.ledge(angle=30.0), r"angle.*degrees passed"),
    (lambda: Terrain.ledge(size=(1e4, 2e4), resolution=1e3), r"resolution.*\[0.001, 100\]"),
    (lambda: Terrain.ledge(size=(1e9, 20.0), resolution=50.0), r"size.*\(0, 100000\]"),
    (lambda: Terrain.ledge(center=(1e9, 0.0)), r"center.*sane range"),
    (lambda: Terrain.ledge(center=(0.0, np.inf)), "center.*finite"),
    (lambda: Terrain.ledge(resolution=1e-6, size=(0.001, 0.001)), r"resolution.*\[0.001"),
    (lambda: Terrain.flat(height=1e12), r"height.*sane range"),
    (lambda: Terrain.flat(height=np.nan), "height.*finite"),
    (lambda: Terrain.ramp(0.1, start=-1e10), r"start.*sane range"),
    (lambda: Terrain.ramp(0.1, direction=1e3), r"direction.*degrees passed"),
    (lambda: Terrain.boulders(density=1e6), r"density.*sane range"),
    (lambda: Terrain.boulders(density=90.0, size=(200.0, 200.0), resolution=1.0), "more than"),
    (lambda: Terrain.boulders(sizes=(0.3, 1e6)), r"sizes.*sane range"),
    (lambda: Terrain.boulders(height_ratio=1e4), r"height_ratio.*sane range"),
    (lambda: Terrain.boulders(seed=-3), "seed"),
    (lambda: Terrain.boulders(seed=1.5), "seed"),
    (lambda: Terrain.boulders(rocks=[(1e9, 0.0, 1.0, 0.5)]), "rocks.*sane range"),
    (lambda: Terrain.boulders(rocks=[(0.0, 0.0, 1.0, 1e5)]), "rocks.*sane range"),
    (lambda: Terrain.boulders(clear=[(0.0, 0.0, 1e9)]), "clear.*sane range"),
    (lambda: Terrain.crater(radius=1e9), r"radius.*sane range"),
    (lambda: Terrain.crater(depth=1e5), r"depth.*sane range"),
    (lambda: Terrain.crater(rim_height=np.inf), "rim_height.*finite"),
    (lambda: Terrain.crater(center_xy=(0.0, -1e7)), r"center_xy.*sane range"),
    (lambda: Terrain.from_array(np.zeros((3, 3)), 1e9), r"resolution.*sane range"),
    (lambda: Terrain.from_array(np.zeros((3, 3)), 0.1, (1e12, 0.0)), r"origin.*sane range"),
    (lambda: Terrain.from_array(np.full((3, 3), 1e9), 0.1), r"z holds.*1e\+09.*10000"),
]


@pytest.mark.parametrize(("build", "match"), ABSURD)
def test_generators_refuse_absurd_magnitudes_with_the_sane_range(build, match):
    with pytest.raises(InvalidInput, match=match):
        build()


def test_generators_accept_the_edges_of_the_sane_ranges():
    """The limits are inclusive and far from every real use: a 10 km ledge, a 100 m cell, a
    map centred 1000 km away, a 2 pi angle, unknown (NaN) cells in an array all build."""
    t = Terrain.ledge(height=1e4, distance=1e6 - 5.0, angle=2 * math.pi, center=(1e6, 0.0))
    assert t.features["height"] == 1e4 and t.elevation.max() == 1e4
    assert Terrain.flat(size=(1e5, 1e5), resolution=100.0).shape == (1001, 1001)
    z = np.array([[0.0, np.nan], [-1e4, 1e4]])
    assert np.isnan(Terrain.from_array(z, 1e-3, (-1e6, 1e6)).elevation[0, 1])
    assert Terrain.boulders(density=100.0, size=(2.0, 2.0), resolution=0.1, seed=0).shape == (
        21,
        21,
    )


# -------------------------------------------------------------------------------------------------
# generators
# -------------------------------------------------------------------------------------------------


def test_generator_grid_lands_on_round_coordinates():
    t = Terrain.flat(size=(20.0, 10.0), resolution=0.05, center=(1.0, 2.0), height=0.2)
    assert t.shape == (201, 401)
    assert t.bounds == pytest.approx((-9.0, 11.0, -3.0, 7.0))
    assert t.x[200] == pytest.approx(1.0, abs=1e-12) and t.y[100] == pytest.approx(2.0, abs=1e-12)
    assert np.all(t.elevation == 0.2)
    assert t.features == {"kind": "flat", "height": 0.2}


def test_ledge_angle_zero():
    res, d, h = 0.05, 3.0, 0.5
    t = Terrain.ledge(height=h, distance=d, size=(10.0, 4.0), resolution=res)
    xx = np.broadcast_to(t.x, t.shape)
    assert np.all(t.elevation[xx <= d + 1e-9] == 0.0)
    assert np.all(t.elevation[xx >= d + res - 1e-9] == h)
    ys = np.linspace(-2.0, 2.0, 9)
    for x, expected in [(0.0, 0.0), (d, 0.0), (d + res, h), (4.5, h), (-4.9, 0.0)]:
        np.testing.assert_allclose(
            t.height_at(np.column_stack([np.full(9, x), ys])), expected, atol=1e-9
        )
    assert t.height_at((d + 0.5 * res, 0.0)) == pytest.approx(0.5 * h)  # one-cell face
    assert t.features["kind"] == "ledge" and t.features["height"] == h


def test_ledge_rotated_and_drop():
    ang, d, h = math.radians(30.0), 2.0, -0.4
    t = Terrain.ledge(height=h, distance=d, angle=ang, size=(10.0, 10.0), resolution=0.1)
    n = np.array([math.cos(ang), math.sin(ang)])
    tangent = np.array([-n[1], n[0]])
    s = np.linspace(-2.0, 2.0, 7)[:, None]
    before = (d - 0.5) * n + s * tangent
    beyond = (d + 0.5) * n + s * tangent
    np.testing.assert_allclose(t.height_at(before), 0.0, atol=1e-12)
    np.testing.assert_allclose(t.height_at(beyond), h, atol=1e-12)
    # every cell: plateau iff its centre is strictly beyond the edge line
    xx, yy = np.meshgrid(t.x, t.y)
    proj = xx * n[0] + yy * n[1]
    assert np.all(t.elevation[proj > d + 1e-6] == h)
    assert np.all(t.elevation[proj < d - 1e-6] == 0.0)


@pytest.mark.parametrize("direction", [0.0, 0.7, -2.0])
def test_ramp_slope_and_normal(direction):
    ang, start = math.radians(20.0), 1.0
    t = Terrain.ramp(ang, start=start, direction=direction, size=(10.0, 10.0), resolution=0.1)
    d = np.array([math.cos(direction), math.sin(direction)])
    tangent = np.array([-d[1], d[0]])
    s = np.linspace(-2.0, 2.0, 5)[:, None]
    up = (start + 2.0) * d + s * tangent
    np.testing.assert_allclose(t.slope_at(up), ang, atol=1e-9)
    np.testing.assert_allclose(t.height_at(up), 2.0 * math.tan(ang), atol=1e-9)
    n = t.normal_at(up)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose(n[:, 2], math.cos(ang), atol=1e-9)
    np.testing.assert_allclose(n[:, :2] @ d, -math.sin(ang), atol=1e-9)  # leans downhill
    np.testing.assert_allclose(n[:, :2] @ tangent, 0.0, atol=1e-9)
    flat = (start - 2.0) * d + s * tangent
    np.testing.assert_allclose(t.slope_at(flat), 0.0, atol=1e-12)
    np.testing.assert_allclose(t.height_at(flat), 0.0, atol=1e-12)


def test_ramp_slope_grid_away_from_kink():
    ang = math.radians(35.0)
    t = Terrain.ramp(ang, start=0.0, size=(4.0, 2.0), resolution=0.1)
    slope = t.slope_grid()
    xx = np.broadcast_to(t.x, t.shape)
    np.testing.assert_allclose(slope[xx > 0.25], ang, atol=1e-9)
    np.testing.assert_allclose(slope[xx < -0.25], 0.0, atol=1e-12)
    gx, gy = t.gradient_grid()
    np.testing.assert_allclose(gx[xx > 0.25], math.tan(ang), atol=1e-9)
    np.testing.assert_allclose(gy, 0.0, atol=1e-9)


def test_boulders_reproducible_and_recorded():
    kw = {"density": 0.3, "size": (8.0, 6.0), "resolution": 0.05}
    a, b = Terrain.boulders(seed=7, **kw), Terrain.boulders(seed=7, **kw)
    c = Terrain.boulders(seed=8, **kw)
    np.testing.assert_array_equal(a.elevation, b.elevation)
    np.testing.assert_array_equal(a.features["rocks"], b.features["rocks"])
    assert not np.array_equal(a.elevation, c.elevation)
    rocks = a.features["rocks"]
    assert rocks.shape == (round(0.3 * 8.0 * 6.0), 4)
    assert np.all((rocks[:, 2] >= 0.3) & (rocks[:, 2] <= 0.8))
    np.testing.assert_allclose(rocks[:, 3], 0.5 * rocks[:, 2])
    assert a.z_range()[0] == 0.0
    assert a.z_range()[1] <= rocks[:, 3].max() + 1e-12
    # at each rock centre the ground is at least the rock's own dome at the nearest cell
    for x, y, dia, h in rocks:
        r, col = a.cell_of((x, y))
        dist = math.hypot(a.x[col] - x, a.y[r] - y)
        dome = h * math.sqrt(max(0.0, 1.0 - (dist / (0.5 * dia)) ** 2))
        assert a.elevation[r, col] >= dome - 1e-12
        assert a.elevation[r, col] >= 0.9 * h


def test_boulders_explicit_rocks_exact_heights():
    rocks = [(1.0, 1.0, 0.6, 0.4), (-2.0, 0.5, 1.0, 0.25)]
    t = Terrain.boulders(density=0.0, rocks=rocks, size=(6.0, 4.0), resolution=0.05)
    for x, y, dia, h in rocks:
        assert t.height_at((x, y)) == pytest.approx(h)
        assert t.height_at((x + 0.5 * dia + 0.06, y)) == pytest.approx(0.0)
        # half-ellipsoid: at r = D/4 the height is h * sqrt(3)/2
        r, c = t.cell_of((x + 0.25 * dia, y))
        assert t.elevation[r, c] == pytest.approx(h * math.sqrt(0.75))
    np.testing.assert_allclose(t.features["rocks"], rocks)
    # explicit rocks are added to the random ones
    both = Terrain.boulders(density=0.2, rocks=rocks, size=(6.0, 4.0), resolution=0.05)
    assert len(both.features["rocks"]) == round(0.2 * 24) + 2
    np.testing.assert_allclose(both.features["rocks"][-2:], rocks)


def test_boulders_clear_discs_are_free():
    clear = [(0.0, 0.0, 1.5), (3.0, -2.0, 1.0)]
    t = Terrain.boulders(density=1.0, clear=clear, size=(10.0, 8.0), resolution=0.05, seed=3)
    xx, yy = np.meshgrid(t.x, t.y)
    for cx, cy, r in clear:
        inside = np.hypot(xx - cx, yy - cy) <= r
        assert inside.any() and np.all(t.elevation[inside] == 0.0)
    rocks = t.features["rocks"]
    for cx, cy, r in clear:
        assert np.all(np.hypot(rocks[:, 0] - cx, rocks[:, 1] - cy) >= r + 0.5 * rocks[:, 2])
    assert (t.elevation > 0).mean() > 0.1  # the rest of the field does have rocks


def test_crater_shape():
    t = Terrain.crater(
        radius=3.0,
        depth=0.8,
        rim_height=0.3,
        center_xy=(1.0, -1.0),
        size=(30.0, 30.0),
        resolution=0.1,
    )
    assert t.height_at((1.0, -1.0)) == pytest.approx(-0.8)
    assert t.height_at((4.0, -1.0)) == pytest.approx(0.3)
    assert t.height_at((1.0, 2.0)) == pytest.approx(0.3)
    assert t.height_at((1.0 + 1.5, -1.0)) == pytest.approx(-0.8 + 1.1 * 0.25)
    assert abs(t.height_at((14.0, -1.0))) < 1e-6
    assert t.z_range() == pytest.approx((-0.8, 0.3), abs=1e-3)
    # the rim falls off monotonically outside
    r = np.linspace(3.0, 10.0, 50)
    h = t.height_at(np.column_stack([1.0 + r, np.full_like(r, -1.0)]))
    assert np.all(np.diff(h) <= 1e-12)


# -------------------------------------------------------------------------------------------------
# roughness
# -------------------------------------------------------------------------------------------------


def test_roughness_flat_and_plane_are_zero():
    assert np.all(Terrain.flat(size=(3.0, 3.0), resolution=0.05).roughness() == 0.0)
    tilted = Terrain.ramp(math.radians(30.0), start=-100.0, size=(3.0, 3.0), resolution=0.05)
    assert np.nanmax(tilted.roughness(window=0.5)) < 1e-9


def test_roughness_of_noise_matches_its_std():
    sigma = 0.02
    rng = np.random.default_rng(5)
    base = plane_terrain(0.3, -0.2, 1.0, shape=(200, 200), res=0.05)
    t = base.with_elevation(base.elevation + rng.normal(0.0, sigma, base.shape))
    rough = t.roughness(window=0.5)
    assert np.nanmedian(rough) == pytest.approx(sigma, rel=0.05)
    assert np.all(np.isfinite(rough))


def test_roughness_against_direct_fit():
    rng = np.random.default_rng(2)
    z = rng.normal(size=(9, 11)).cumsum(axis=1)
    z[2, 3] = np.nan
    t = Terrain.from_array(z, resolution=0.1)
    rough = t.roughness(window=0.2, min_known=0.5)  # 3 x 3 windows
    for r, c in [(4, 5), (1, 3), (0, 0), (8, 10), (3, 4)]:
        rows = slice(max(r - 1, 0), min(r + 2, 9))
        cols = slice(max(c - 1, 0), min(c + 2, 11))
        yy, xx = np.mgrid[rows, cols]
        win = z[rows, cols]
        ok = ~np.isnan(win)
        a = np.column_stack([np.ones(ok.sum()), xx[ok], yy[ok]])
        res = win[ok] - a @ np.linalg.lstsq(a, win[ok], rcond=None)[0]
        expected = math.sqrt((res @ res) / (ok.sum() - 3))
        assert rough[r, c] == pytest.approx(expected, rel=1e-6, abs=1e-9)
    assert math.isnan(rough[2, 3])


def test_roughness_step_and_unknown_propagation():
    t = Terrain.ledge(height=0.5, distance=0.0, size=(4.0, 4.0), resolution=0.1)
    rough = t.roughness(window=0.5)
    xx = np.broadcast_to(t.x, t.shape)
    assert np.all(rough[np.abs(xx) > 0.5] < 1e-9)
    assert np.all(rough[np.abs(xx) < 0.15] > 0.05)
    mask = np.zeros(t.shape, bool)
    mask[20, 20] = True
    u = t.with_unknown(mask)
    assert math.isnan(u.roughness()[20, 20]) and np.isfinite(u.roughness()[20, 21])
    strict = u.roughness(min_known=1.0)
    assert math.isnan(strict[20, 22]) and np.isfinite(strict[20, 30])
    with pytest.raises(InvalidInput):
        t.roughness(window=0.0)
    with pytest.raises(InvalidInput):
        t.roughness(min_known=1.5)


# -------------------------------------------------------------------------------------------------
# crop, coarsen, derived terrains
# -------------------------------------------------------------------------------------------------


def test_crop_keeps_heights():
    t = Terrain.crater(size=(10.0, 10.0), resolution=0.1)
    c = t.crop((1.0, -0.5), 1.0)
    assert c.shape == (21, 21)
    assert c.bounds == pytest.approx((0.0, 2.0, -1.5, 0.5))
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0.0, 2.0, 50), rng.uniform(-1.5, 0.5, 50)])
    np.testing.assert_allclose(c.height_at(pts), t.height_at(pts), atol=1e-12)
    edge = t.crop((4.8, 0.0), 1.0)  # clipped at the map border
    assert edge.bounds[1] == pytest.approx(5.0) and edge.shape == (21, 13)
    assert c.features == t.features and c.name == t.name


def test_crop_errors():
    t = Terrain.flat(size=(4.0, 4.0), resolution=0.1)
    with pytest.raises(OffMap):
        t.crop((10.0, 0.0), 1.0)
    with pytest.raises(InvalidInput, match="increase radius"):
        t.crop((0.0, 0.0), 0.01)
    with pytest.raises(InvalidInput):
        t.crop((0.0, 0.0), -1.0)
    mask = np.ones(t.shape, bool)
    mask[0, 0] = False
    with pytest.raises(InvalidInput, match="unknown"):
        t.with_unknown(mask).crop((1.0, 1.0), 0.5)


def test_coarsen_plane_stays_the_same_plane():
    t = plane_terrain(0.4, -0.9, 2.0, shape=(31, 40), res=0.05, origin=(1.0, -3.0))
    c = t.coarsen(4)
    assert c.shape == (7, 10) and c.resolution == pytest.approx(0.2)
    assert c.origin == pytest.approx((1.0 + 1.5 * 0.05, -3.0 + 1.5 * 0.05))
    xx, yy = np.meshgrid(c.x, c.y)
    np.testing.assert_allclose(c.elevation, 0.4 * xx - 0.9 * yy + 2.0, atol=1e-12)
    assert c.coarsen(1).shape == c.shape


def test_coarsen_layers_and_nan_blocks():
    z = np.zeros((4, 6))
    z[0:2, 0:2] = np.nan  # a whole block unknown
    z[2, 3] = np.nan  # one cell of a block unknown
    z[3, 2] = 4.0
    mu = np.full((4, 6), 0.9)
    mu[1, 4] = 0.2
    sl = np.zeros((4, 6), bool)
    sl[3, 5] = True
    c = Terrain.from_array(z, friction=mu, slippery=sl).coarsen(2)
    assert c.shape == (2, 3)
    assert math.isnan(c.elevation[0, 0])
    assert c.elevation[1, 1] == pytest.approx(4.0 / 3.0)  # nanmean of 3 known cells
    assert c.friction[0, 2] == pytest.approx(0.2) and c.friction[1, 0] == pytest.approx(0.9)
    assert c.slippery[1, 2] and not c.slippery[0, 2]


def test_coarsen_errors():
    t = Terrain.flat(size=(1.0, 1.0), resolution=0.1)
    for bad in (0, 2.0, True, 6):
        with pytest.raises(InvalidInput):
            t.coarsen(bad)


def test_with_helpers():
    t = Terrain.flat(size=(1.0, 1.0), resolution=0.5)
    mask = np.zeros((3, 3), bool)
    mask[0, 0] = True
    u = t.with_unknown(mask)
    assert not u.known[0, 0] and t.known[0, 0]
    v = t.with_elevation(np.ones((3, 3)))
    assert np.all(v.elevation == 1.0) and np.all(t.elevation == 0.0)
    with pytest.raises(InvalidInput):
        t.with_elevation(np.ones((2, 3)))
    with pytest.raises(InvalidInput):
        t.with_unknown(np.ones((2, 2), bool))
    with pytest.raises(InvalidInput, match="all NaN"):
        t.with_unknown(np.ones((3, 3), bool))


# -------------------------------------------------------------------------------------------------
# IO
# -------------------------------------------------------------------------------------------------


def test_npz_round_trip_is_exact(tmp_path):
    t = Terrain.boulders(density=0.5, size=(4.0, 3.0), resolution=0.1, seed=1)
    mask = np.zeros(t.shape, bool)
    mask[3:5, 7:9] = True
    mu = np.random.default_rng(0).uniform(0.2, 1.0, t.shape)
    t = t.with_unknown(mask).with_layers(friction=mu, slippery=mask)
    path = tmp_path / "terrain.npz"
    t.save(path)
    u = Terrain.load(path)
    np.testing.assert_array_equal(u.elevation, t.elevation)
    np.testing.assert_array_equal(u.known, t.known)
    np.testing.assert_array_equal(u.friction, t.friction)
    np.testing.assert_array_equal(u.slippery, t.slippery)
    assert u.resolution == t.resolution and u.origin == t.origin and u.name == t.name
    assert set(u.features) == set(t.features)
    np.testing.assert_array_equal(u.features["rocks"], t.features["rocks"])
    assert {k: v for k, v in u.features.items() if k != "rocks"} == {
        k: v for k, v in t.features.items() if k != "rocks"
    }
    ledge = Terrain.ledge(size=(2.0, 2.0), resolution=0.5)
    ledge.save(tmp_path / "ledge")  # suffix added
    assert Terrain.load(tmp_path / "ledge.npz").features == ledge.features


def test_npz_errors(tmp_path):
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(InvalidInput, match="not a terrain file"):
        Terrain.load(tmp_path / "other.npz")
    with pytest.raises(FileNotFoundError):
        Terrain.load(tmp_path / "missing.npz")
    bad = Terrain.from_array(np.zeros((2, 2)), features={"f": object()})
    with pytest.raises(InvalidInput, match="JSON"):
        bad.save(tmp_path / "bad.npz")


def test_png_round_trip_within_quantization(tmp_path):
    t = Terrain.crater(size=(6.0, 4.0), resolution=0.1, center=(1.0, 2.0))
    path = tmp_path / "crater.png"
    t.save_png(path, z_min=-1.0, z_max=0.5)
    u = Terrain.load_png(path, resolution=0.1, origin=t.origin, z_min=-1.0, z_max=0.5)
    assert u.shape == t.shape and u.bounds == pytest.approx(t.bounds)
    np.testing.assert_allclose(u.elevation, t.elevation, atol=1.5 / 65535)
    # orientation: image top row is the largest y
    from PIL import Image

    pix = np.asarray(Image.open(path))
    assert pix.dtype == np.uint16
    top = t.elevation[-1]
    np.testing.assert_allclose(-1.0 + pix[0] / 65535 * 1.5, top, atol=1.5 / 65535)


def test_png_default_range_unknown_and_errors(tmp_path):
    t = Terrain.ramp(0.2, size=(2.0, 2.0), resolution=0.1)
    mask = np.zeros(t.shape, bool)
    mask[0, 0] = True
    t.with_unknown(mask).save_png(tmp_path / "r.png")  # range defaults to the known z range
    lo, hi = t.z_range()
    u = Terrain.load_png(tmp_path / "r.png", 0.1, t.origin, z_min=lo, z_max=hi)
    assert u.elevation[0, 0] == lo  # unknown is stored as 0 -> z_min
    np.testing.assert_allclose(u.elevation[1:], t.elevation[1:], atol=(hi - lo) / 65535)
    Terrain.flat(size=(1.0, 1.0), resolution=0.5).save_png(tmp_path / "flat.png")
    with pytest.raises(InvalidInput, match="widen"):
        t.save_png(tmp_path / "x.png", z_min=0.0, z_max=0.1)
    with pytest.raises(InvalidInput, match="exceed"):
        t.save_png(tmp_path / "x.png", z_min=1.0, z_max=0.0)
    with pytest.raises(InvalidInput, match="exceed"):
        Terrain.load_png(tmp_path / "r.png", 0.1, z_min=1.0, z_max=1.0)
    from PIL import Image

    Image.new("RGB", (3, 3)).save(tmp_path / "rgb.png")
    with pytest.raises(InvalidInput, match="grayscale"):
        Terrain.load_png(tmp_path / "rgb.png", 0.1)
    Image.fromarray(np.full((3, 4), 255, np.uint8)).save(tmp_path / "8bit.png")
    eight = Terrain.load_png(tmp_path / "8bit.png", 0.5, z_min=0.0, z_max=2.0)
    assert eight.shape == (3, 4) and np.all(eight.elevation == 2.0)


def test_clip_keeps_the_cells_inside_the_bounds():
    t = Terrain.flat(size=(10.0, 6.0), resolution=0.5).with_layers(friction=0.4)
    c = t.clip((-2.0, 1.0, -1.0, 5.0))  # past the map at the top: clipped to it
    assert c.bounds == pytest.approx((-2.0, 1.0, -1.0, 3.0))
    assert c.shape == (9, 7) and np.allclose(c.friction, 0.4)
    assert np.allclose(c.elevation, t.crop((0.0, 0.0), 5.0).elevation[4:13, 6:13])
    with pytest.raises(OffMap):
        t.clip((20.0, 30.0, 0.0, 1.0))
    for bad in ((1.0, 0.0, 0.0, 1.0), (0.0, 1.0), (0.0, float("nan"), 0.0, 1.0)):
        with pytest.raises(InvalidInput):
            t.clip(bad)
