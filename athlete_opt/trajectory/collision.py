"""Collision checking of the robot against the terrain and itself (coal, through Pinocchio).

Geometry: the robot's collision model (``robot.collision_model``: leg links as capsules, the
wheels and the chassis as cylinders) plus the terrain as a coal height field built from a
:class:`~athlete_opt.terrain.Terrain`. The height field's rows run from ``+y`` to ``-y`` and it
is centred on its own origin (STACK_NOTES section 3), so the elevation grid (rows ascending in
y) is flipped up-down and the field is placed at the centre of the terrain's cell-centre
rectangle. It is a solid from ``min(z) - 1 m`` up, so a buried link collides.

Unknown (NaN) cells are filled conservatively: with the highest known height within
``unknown_window`` [m] (a square window) plus ``unknown_clearance`` [m], or, with no known cell
in the window, the highest known height of the map plus ``unknown_clearance``. An unknown
patch is thus an obstacle at least as tall as its surroundings.

Collision pairs (built once, selected per query through ``activeCollisionPairs``):

* ``terrain``: every link of every leg (hip, thigh, shin, fork) and the chassis vs the terrain;
* ``wheel``: each wheel vs the terrain. Wheels in stance are in contact by design, so a wheel
  is only checked while its leg is lifted (and the caller leaves it out near lift-off and
  touch-down);
* ``chassis``: thigh, shin, fork and wheel of each leg vs the chassis;
* ``neighbour``: every link of leg ``i`` vs every link of legs ``i +- 1``;
* ``internal``: non-adjacent links of the same leg (hip-shin, hip-fork, hip-wheel, thigh-fork,
  thigh-wheel, shin-wheel).

Distances to a height field are not implemented in coal, so "closer than a margin" uses
``CollisionRequest.security_margin`` (:meth:`CollisionChecker.clearance_ok`), and the
verification (:func:`verify_configurations`) measures clearance against a triangle mesh of the
terrain.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin
from scipy.ndimage import maximum_filter

from athlete_opt.errors import InvalidInput
from athlete_opt.trajectory.kinematics import scratch_data

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.terrain import Terrain

__all__ = [
    "LINKS",
    "CollisionChecker",
    "CollisionPair",
    "CollisionReport",
    "fill_unknown",
    "terrain_heightfield",
    "terrain_mesh",
    "verify_configurations",
]

#: Link names of one leg's collision geometry, hip to wheel (geometry ``leg{i}_{link}_0``).
LINKS = ("hip", "thigh", "shin", "fork", "wheel_link")
_INTERNAL = (
    ("hip", "shin"),
    ("hip", "fork"),
    ("hip", "wheel_link"),
    ("thigh", "fork"),
    ("thigh", "wheel_link"),
    ("shin", "wheel_link"),
)
_TERRAIN = "terrain"
_SLAB = 1.0  # height field solid below min(z) [m]


def fill_unknown(
    terrain: Terrain, unknown_window: float = 0.5, unknown_clearance: float = 0.1
) -> np.ndarray:
    """Elevation ``(rows, cols)`` [m] with unknown cells replaced by a conservative height.

    An unknown cell gets the maximum known height within a square window of half side
    ``unknown_window`` [m] plus ``unknown_clearance`` [m] (the map's maximum known height plus
    ``unknown_clearance`` if the window holds no known cell). Known cells are unchanged.
    """
    z = np.array(terrain.elevation, dtype=float)
    known = terrain.known
    if known.all():
        return z
    k = 2 * max(1, round(unknown_window / terrain.resolution)) + 1
    masked = np.where(known, z, -np.inf)
    near = maximum_filter(masked, size=k, mode="nearest")
    top = float(np.nanmax(z))
    fill = np.where(np.isfinite(near), near, top) + float(unknown_clearance)
    return np.where(known, z, fill)


def _grid_of(terrain: Terrain, heights: np.ndarray | None) -> tuple[np.ndarray, float, float]:
    h = fill_unknown(terrain) if heights is None else np.asarray(heights, dtype=float)
    if h.shape != terrain.shape or not np.all(np.isfinite(h)):
        raise InvalidInput(f"heights must be a finite {terrain.shape} array, got {h.shape}")
    xmin, xmax, ymin, ymax = terrain.bounds
    return h, 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)


def terrain_heightfield(
    terrain: Terrain, bv: str = "AABB", heights: np.ndarray | None = None
) -> tuple[coal.CollisionGeometry, pin.SE3]:
    """A coal height field of ``terrain`` and its world placement.

    Args:
        terrain: the terrain (unknown cells filled by :func:`fill_unknown` unless ``heights``).
        bv: bounding volume type, ``"AABB"`` (fast, used for checking) or ``"OBBRSS"``.
        heights: optional ``(rows, cols)`` finite elevation to use instead.

    Returns:
        ``(height field, placement)``; the field spans the cell-centre rectangle, its rows are
        ``+y`` first (``np.flipud`` of the elevation), solid from ``min(z) - 1 m`` up.

    Raises:
        InvalidInput: unknown ``bv``, or bad ``heights``.
    """
    h, cx, cy = _grid_of(terrain, heights)
    rows, cols = terrain.shape
    xd, yd = (cols - 1) * terrain.resolution, (rows - 1) * terrain.resolution
    kinds = {"AABB": coal.HeightFieldAABB, "OBBRSS": coal.HeightFieldOBBRSS}
    if bv not in kinds:
        raise InvalidInput(f"unknown bounding volume {bv!r}; valid: {', '.join(kinds)}")
    hf = kinds[bv](xd, yd, np.ascontiguousarray(np.flipud(h)), float(h.min()) - _SLAB)
    return hf, pin.SE3(np.eye(3), np.array([cx, cy, 0.0]))


def terrain_mesh(terrain: Terrain, heights: np.ndarray | None = None) -> coal.BVHModelOBBRSS:
    """Triangle mesh (world frame) of the terrain surface: two triangles per grid square.

    Used for distances (coal has none for height fields). Crop the terrain first to keep it
    small (about 2 x 10^4 triangles per 10 m^2 at 5 cm).
    """
    h, _, _ = _grid_of(terrain, heights)
    return _grid_mesh(np.asarray(terrain.x, float), np.asarray(terrain.y, float), h)


def _grid_mesh(x: np.ndarray, y: np.ndarray, h: np.ndarray) -> coal.BVHModelOBBRSS:
    """The triangle mesh of :func:`terrain_mesh` over nodes ``x`` ``(cols,)``, ``y`` ``(rows,)``."""
    xx, yy = np.meshgrid(x, y)
    verts = np.column_stack([xx.ravel(), yy.ravel(), h.ravel()])
    rows, cols = h.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    tris = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(len(tris), len(verts))
    mesh.addVertices(verts)
    mesh.addTriangles(tris.astype(np.int64))
    mesh.endModel()
    return mesh


@dataclass(frozen=True)
class CollisionPair:
    """One checked pair of geometries.

    Attributes:
        first: geometry name (e.g. ``"leg0_shin_0"``).
        second: geometry name (``"terrain"`` for the ground).
        kind: ``"terrain"``, ``"wheel"``, ``"chassis"``, ``"neighbour"`` or ``"internal"``.
        legs: legs whose links the pair involves.
    """

    first: str
    second: str
    kind: str
    legs: tuple[int, ...]


def _pairs(robot: AthleteModel, with_terrain: bool) -> list[CollisionPair]:
    names = {go.name for go in robot.collision_model.geometryObjects}

    def g(leg: int, link: str) -> str:
        return f"leg{leg}_{link}_0"

    for leg, link in itertools.product(range(6), LINKS):
        if g(leg, link) not in names:
            raise InvalidInput(f"collision model lacks geometry {g(leg, link)!r}")
    out: list[CollisionPair] = []
    if with_terrain:
        out.append(CollisionPair("chassis_0", _TERRAIN, "terrain", ()))
        for leg in range(6):
            for link in LINKS:
                kind = "wheel" if link == "wheel_link" else "terrain"
                out.append(CollisionPair(g(leg, link), _TERRAIN, kind, (leg,)))
    for leg in range(6):
        for link in LINKS[1:]:
            out.append(CollisionPair(g(leg, link), "chassis_0", "chassis", (leg,)))
        for a, b in _INTERNAL:
            out.append(CollisionPair(g(leg, a), g(leg, b), "internal", (leg,)))
        nxt = (leg + 1) % 6
        for a, b in itertools.product(LINKS, LINKS):
            out.append(CollisionPair(g(leg, a), g(nxt, b), "neighbour", (leg, nxt)))
    return out


def _pair_mask(
    pairs: Sequence[CollisionPair], legs: Sequence[int] | None, wheels: Sequence[int]
) -> np.ndarray:
    """Pairs involving one of ``legs`` (all if None); wheel pairs only for ``wheels``."""
    legset = set(range(6)) if legs is None else set(legs)
    wheelset = set(wheels)
    mask = np.zeros(len(pairs), bool)
    for k, p in enumerate(pairs):
        if p.kind == "wheel":
            mask[k] = p.legs[0] in wheelset and p.legs[0] in legset
        elif p.legs:
            mask[k] = bool(legset.intersection(p.legs))
        else:  # chassis vs terrain
            mask[k] = legs is None
    return mask


class CollisionChecker:
    """Fast collision queries of the robot against one terrain and itself.

    Owns a private copy of the robot's ``GeometryModel`` with the terrain height field added, and
    its own ``pin.Data`` / ``GeometryData``, so the shared robot is never mutated.

    Args:
        robot: the robot.
        terrain: the terrain, or None for self-collision only.
        unknown_window: see :func:`fill_unknown` [m].
        unknown_clearance: see :func:`fill_unknown` [m].

    Attributes:
        pairs: the :class:`CollisionPair` list, in the order of ``geometry_model.collisionPairs``.
        geometry_model / geometry_data: the private coal geometry.

    Example::

        checker = CollisionChecker(robot, terrain)
        checker.is_valid(q, leg=2)              # only leg 2's pairs (sampling)
        checker.clearance_ok(q, 0.05, leg=2)    # nothing closer than 5 cm
        checker.collisions(q)                   # names of every colliding pair
    """

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain | None,
        unknown_window: float = 0.5,
        unknown_clearance: float = 0.1,
    ) -> None:
        self.robot = robot
        self.terrain = terrain
        self.model = robot.model
        self.data = robot.model.createData()
        gm = robot.collision_model.copy()
        if terrain is not None:
            heights = fill_unknown(terrain, unknown_window, unknown_clearance)
            self.heights = heights
            hf, placement = terrain_heightfield(terrain, "AABB", heights)
            gm.addGeometryObject(pin.GeometryObject(_TERRAIN, 0, 0, placement, hf))
        self.pairs = _pairs(robot, terrain is not None)
        index = {go.name: k for k, go in enumerate(gm.geometryObjects)}
        for p in self.pairs:
            gm.addCollisionPair(pin.CollisionPair(index[p.first], index[p.second]))
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        self._masks: dict[tuple, np.ndarray] = {}
        self._active_key: tuple | None = None
        self._margin_key: tuple[float, float] = (0.0, 0.0)
        self._is_terrain = np.array([p.kind in ("terrain", "wheel") for p in self.pairs])
        self._buffer = np.zeros(robot.model.nq)

    # ------------------------------------------------------------------ pair selection
    def _key(self, leg: int | None, wheel: bool, lifted: Sequence[int]) -> tuple:
        if leg is None:
            return (None, tuple(sorted({self.robot.leg_index(i) for i in lifted})))
        return (self.robot.leg_index(leg), bool(wheel))

    def pair_mask(
        self, leg: int | None = None, wheel: bool = True, lifted: Sequence[int] = ()
    ) -> np.ndarray:
        """Boolean mask over :attr:`pairs` of the pairs a query selects (see :meth:`is_valid`)."""
        return self._mask(self._key(leg, wheel, lifted))

    def _mask(self, key: tuple) -> np.ndarray:
        if key not in self._masks:
            if key[0] is None:
                self._masks[key] = _pair_mask(self.pairs, None, key[1])
            else:
                self._masks[key] = _pair_mask(self.pairs, (key[0],), (key[0],) if key[1] else ())
        return self._masks[key]

    def _activate(self, key: tuple) -> None:
        if key == self._active_key:
            return
        active = self.geometry_data.activeCollisionPairs
        for k, on in enumerate(self._mask(key)):
            active[k] = bool(on)
        self._active_key = key

    def _margins(self, margin: float, self_margin: float) -> None:
        if (margin, self_margin) == self._margin_key:
            return
        reqs = self.geometry_data.collisionRequests
        for k, terr in enumerate(self._is_terrain):
            reqs[k].security_margin = float(margin if terr else self_margin)
        self._margin_key = (margin, self_margin)

    def _run(self, q: np.ndarray, stop: bool) -> bool:
        return bool(
            pin.computeCollisions(
                self.model, self.data, self.geometry_model, self.geometry_data, q, stop
            )
        )

    # ------------------------------------------------------------------ queries
    def is_valid(
        self, q: np.ndarray, leg: int | None = None, wheel: bool = True, lifted: Sequence[int] = ()
    ) -> bool:
        """True if no selected pair collides at configuration ``q``.

        Args:
            q: ``(nq,)`` full configuration.
            leg: check only the pairs involving this leg (the moving leg; fast), or None for
                every pair.
            wheel: with ``leg``: also check that leg's wheel against the terrain.
            lifted: with ``leg=None``: legs whose wheels are checked against the terrain (the
                others are in stance contact).
        """
        self._activate(self._key(leg, wheel, lifted))
        self._margins(0.0, 0.0)
        return not self._run(q, True)

    def clearance_ok(
        self,
        q: np.ndarray,
        margin: float,
        leg: int | None = None,
        wheel: bool = True,
        lifted: Sequence[int] = (),
        self_margin: float = 0.0,
    ) -> bool:
        """True if no selected pair is closer than the margins (coal's security margin).

        ``margin`` [m] applies to the terrain pairs, ``self_margin`` [m] to the robot-robot
        pairs.
        """
        self._activate(self._key(leg, wheel, lifted))
        self._margins(float(margin), float(self_margin))
        return not self._run(q, True)

    def collisions(
        self,
        q: np.ndarray,
        leg: int | None = None,
        wheel: bool = True,
        lifted: Sequence[int] = (),
        margin: float = 0.0,
    ) -> list[CollisionPair]:
        """Every selected pair in collision (or closer than ``margin`` [m] for terrain pairs)."""
        key = self._key(leg, wheel, lifted)
        self._activate(key)
        self._margins(float(margin), 0.0)
        self._run(q, False)
        res = self.geometry_data.collisionResults
        mask = self._mask(key)
        return [p for k, p in enumerate(self.pairs) if mask[k] and res[k].isCollision()]

    def leg_validity(
        self,
        leg: int,
        q_full: np.ndarray,
        wheel: bool = True,
        min_manipulability: float = 0.0,
    ):
        """A fast ``f(q_leg (6,)) -> bool`` for sampling one leg with the rest of ``q_full`` fixed.

        Valid = collision-free (the leg's pairs) and, if ``min_manipulability > 0``, the
        positioning manipulability (:func:`~athlete_opt.trajectory.seed.manipulability`) above
        it. Returns a plain Python ``bool`` (OMPL requires it).
        """
        i = self.robot.leg_index(leg)
        buf = np.array(q_full, dtype=float)
        iq = self.robot.q_indices(i)
        model, data = self.model, self.data
        gm, gd = self.geometry_model, self.geometry_data
        ankle = self.robot.joint_id(f"leg{i}_ankle_pitch")
        cols = self.robot.v_indices(i)[:3]
        key = self._key(i, wheel, ())
        checker = self

        def valid(qleg) -> bool:
            buf[iq] = qleg
            checker._activate(key)
            checker._margins(0.0, 0.0)
            if pin.computeCollisions(model, data, gm, gd, buf, True):
                return False
            if min_manipulability > 0.0:
                jac = pin.computeJointJacobian(model, data, buf, ankle)[:3, cols]
                return bool(abs(np.linalg.det(jac)) >= min_manipulability)
            return True

        return valid

    def __repr__(self) -> str:
        t = self.terrain.name if self.terrain is not None else None
        return f"CollisionChecker(terrain={t!r}, pairs={len(self.pairs)})"


# ---------------------------------------------------------------------------------------------
# independent dense verification
# ---------------------------------------------------------------------------------------------


@dataclass
class CollisionReport:
    """Outcome of :func:`verify_configurations`.

    Attributes:
        ok: no checked pair collides at any sample.
        first_index: index of the first colliding sample (-1 if none).
        first_pair: the colliding pair ``(first, second)`` there (empty if none).
        n_collisions: number of (sample, pair) collisions.
        clearance: ``(n,)`` per-sample minimum distance [m] between the moving legs' links
            (thigh, shin, fork; wheels where checked) and the terrain mesh (``inf`` without
            terrain); exact below ``verify_configurations(exact_below=...)``, that value
            elsewhere.
        min_clearance: minimum of ``clearance`` [m].
        n_checks: number of pair queries made.
    """

    ok: bool
    first_index: int = -1
    first_pair: tuple[str, ...] = ()
    n_collisions: int = 0
    clearance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    min_clearance: float = float("inf")
    n_checks: int = 0


def _bounding_radius(g: coal.CollisionGeometry) -> float:
    """Radius of a sphere about the geometry's origin that contains it [m]."""
    if isinstance(g, coal.Capsule):
        return float(g.halfLength + g.radius)
    if isinstance(g, coal.Cylinder):
        return float(np.hypot(g.halfLength, g.radius))
    if isinstance(g, coal.Sphere):
        return float(g.radius)
    if isinstance(g, coal.Box):
        return float(np.linalg.norm(g.halfSide))
    return float("inf")  # unknown shape: never skipped


_REGIONS: list[tuple[object, str, np.ndarray, np.ndarray, tuple]] = []
_REGION_PAD = 1.0  # [m] beyond what a query needs, so that the next plans nearby reuse it


def _region_model(terrain: Terrain, points: np.ndarray, pad: float, kind: str) -> tuple:
    """``(cropped terrain, coal model, its transform, top height, heights)`` around ``points``.

    The crop covers the points' bounds padded by ``pad`` [m]; a cached crop that covers them
    is reused (the last 8 are kept; a new one is made ``_REGION_PAD`` wider all round, so that
    the plans that follow one another in a region share it). ``kind``: ``"field"`` (a height
    field) or ``"mesh"`` (triangles, world frame).
    """
    xmin, xmax, ymin, ymax = terrain.bounds
    lo = np.maximum(points[:, :2].min(0) - pad, (xmin, ymin))
    hi = np.minimum(points[:, :2].max(0) + pad, (xmax, ymax))
    for t, k, clo, chi, model in _REGIONS:
        if t is terrain and k == kind and np.all(clo <= lo) and np.all(chi >= hi):
            return model
    lo = np.maximum(lo - _REGION_PAD, (xmin, ymin))
    hi = np.minimum(hi + _REGION_PAD, (xmax, ymax))
    half = max(float(0.5 * (hi - lo).max()), terrain.resolution)
    sub = terrain.crop(0.5 * (lo + hi), half)
    heights = fill_unknown(sub)
    if kind == "field":
        hf, place = terrain_heightfield(sub, "AABB", heights)
        tf = coal.Transform3s(place.rotation, place.translation)
        model = (sub, hf, tf, float(heights.max()), heights)
    else:
        model = (sub, terrain_mesh(sub, heights), coal.Transform3s(), float(heights.max()), heights)
    sx0, sx1, sy0, sy1 = sub.bounds
    if len(_REGIONS) >= 8:
        _REGIONS.pop(0)
    _REGIONS.append((terrain, kind, np.array([sx0, sy0]), np.array([sx1, sy1]), model))
    return model


def _clearance_floor(
    sub: Terrain,
    heights: np.ndarray,
    geoms: Sequence[coal.CollisionGeometry],
    rot: np.ndarray,
    pos: np.ndarray,
    reach: float,
    cells: bool = False,
) -> Any:
    """``(n, g)`` lower bounds [m] of the distance of geometries to the terrain surface.

    For geometry ``j`` at sample ``k`` (rotation ``rot[k, j]``, position ``pos[k, j]``): its
    axis-aligned extent ``e_i = l |u_i| + r s_i`` (axis ``u``, half length ``l``, radius ``r``;
    ``s_i = 1`` for a capsule, ``sqrt(1 - u_i^2)`` for a cylinder; a bounding sphere
    otherwise) gives its lowest point ``z_low`` and its footprint. A surface point closer than
    ``reach`` lies above the footprint grown by ``reach``, so at most ``H``, the highest grid
    node of the cells under it, high (a triangle lies within its corners' heights):
    ``distance >= min(reach, z_low - H)``. Exact, whatever the grid.

    With ``cells``, returns ``(bounds, (i_lo, i_hi, j_lo, j_hi))``: also the node index ranges
    (``(n, g)`` each, clipped to the grid) of those footprints.
    """
    n, g = pos.shape[:2]
    ext = np.zeros((n, g, 3))
    for j, geom in enumerate(geoms):
        u = np.abs(rot[:, j, :, 2])  # (n, 3) axis direction
        if isinstance(geom, coal.Capsule):
            ext[:, j] = geom.halfLength * u + geom.radius
        elif isinstance(geom, coal.Cylinder):
            side = np.sqrt(np.clip(1.0 - u * u, 0.0, 1.0))
            ext[:, j] = geom.halfLength * u + geom.radius * side
        else:
            ext[:, j] = _bounding_radius(geom)
    z_low = pos[..., 2] - ext[..., 2]
    grow = min(float(reach), 1e3)
    res = float(sub.resolution)
    x0, y0 = float(sub.x[0]), float(sub.y[0])
    rows, cols = heights.shape
    i_lo = np.floor((pos[..., 0] - ext[..., 0] - grow - x0) / res).astype(int)
    i_hi = np.ceil((pos[..., 0] + ext[..., 0] + grow - x0) / res).astype(int)
    j_lo = np.floor((pos[..., 1] - ext[..., 1] - grow - y0) / res).astype(int)
    j_hi = np.ceil((pos[..., 1] + ext[..., 1] + grow - y0) / res).astype(int)
    out = np.full((n, g), float(reach))
    a, b = np.maximum(i_lo, 0), np.minimum(i_hi, cols - 1)
    c, d = np.maximum(j_lo, 0), np.minimum(j_hi, rows - 1)
    some = (a <= b) & (c <= d)  # else no terrain of the crop within reach
    if some.any():
        top = _range_max(heights, a[some], b[some], c[some], d[some])
        out[some] = np.minimum(float(reach), z_low[some] - top)
    if cells:
        return out, (
            np.clip(i_lo, 0, cols - 1),
            np.clip(i_hi, 0, cols - 1),
            np.clip(j_lo, 0, rows - 1),
            np.clip(j_hi, 0, rows - 1),
        )
    return out


_RANGE_MAX: list[tuple[np.ndarray, list[list[np.ndarray]]]] = []


def _range_max(
    heights: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray
) -> np.ndarray:
    """``max(heights[c_q : d_q + 1, a_q : b_q + 1])`` of every query ``q`` (non-empty ranges).

    A two-dimensional sparse table (the range-maximum table of Bentley, "Multidimensional
    divide-and-conquer", 1980, in its doubling form): ``T[kx][ky][j, i]`` is the maximum of the
    ``2^ky x 2^kx`` block from node ``(j, i)``, so any rectangle is the maximum of four
    overlapping blocks, exact. Made once per height grid (the last 8 kept, like the crops).
    """
    table = next((t for h, t in _RANGE_MAX if h is heights), None)
    if table is None:
        rows, cols = heights.shape
        across = [heights]
        while 2 * (step := 1 << (len(across) - 1)) <= cols:
            across.append(np.maximum(across[-1][:, :-step], across[-1][:, step:]))
        table = []
        for level in across:
            down = [level]
            while 2 * (step := 1 << (len(down) - 1)) <= rows:
                down.append(np.maximum(down[-1][:-step], down[-1][step:]))
            table.append(down)
        if len(_RANGE_MAX) >= 8:
            _RANGE_MAX.pop(0)
        _RANGE_MAX.append((heights, table))
    kx = np.frexp((b - a + 1).astype(float))[1] - 1  # floor(log2(width)), exact
    ky = np.frexp((d - c + 1).astype(float))[1] - 1
    out = np.empty(len(a))
    for px, py in set(zip(kx.tolist(), ky.tolist(), strict=True)):
        q = (kx == px) & (ky == py)
        t = table[px][py]
        a2, c2 = b[q] - (1 << px) + 1, d[q] - (1 << py) + 1
        out[q] = np.maximum(
            np.maximum(t[c[q], a[q]], t[c[q], a2]), np.maximum(t[c2, a[q]], t[c2, a2])
        )
    return out


_TABLES: dict[tuple[int, bool], tuple[object, tuple]] = {}


def _robot_tables(robot: AthleteModel, with_terrain: bool) -> tuple:
    """The verification's static data of ``robot`` (cached).

    Geometry names, their index, shapes and bounding radii, the checked pairs and their
    geometry indices (-1: the terrain).
    """
    hit = _TABLES.get((id(robot), with_terrain))
    if hit is not None and hit[0] is robot:
        return hit[1]
    gm = robot.collision_model
    names = [go.name for go in gm.geometryObjects]
    index = {name: k for k, name in enumerate(names)}
    geo = [go.geometry for go in gm.geometryObjects]
    bound = np.array([_bounding_radius(g) for g in geo])
    pairs = _pairs(robot, with_terrain)
    first = np.array([index[p.first] for p in pairs], dtype=int)
    second = np.array([-1 if p.second == _TERRAIN else index[p.second] for p in pairs], dtype=int)
    out = (names, index, geo, bound, pairs, first, second)
    _TABLES[(id(robot), with_terrain)] = (robot, out)
    return out


def verify_configurations(
    robot: AthleteModel,
    terrain: Terrain | None,
    qs: np.ndarray,
    legs: Sequence[int],
    wheel_check: np.ndarray | None = None,
    static_check: bool = True,
    clearance: bool = True,
    chassis_moves: bool = False,
    contact_lift: float | None = None,
    exact_below: float = float("inf"),
) -> CollisionReport:
    """Dense collision check of configurations, independent of :class:`CollisionChecker`.

    A separate code path: link placements from ``pin.updateGeometryPlacements`` on private
    data, a freshly built height field of the terrain cropped to the robot, and one direct
    ``coal.collide`` call per pair and sample (no Pinocchio collision loop, no shared
    geometry data). Pairs whose bounding spheres are apart (or above the highest terrain point)
    are skipped, which is exact. The terrain clearance is measured with ``coal.distance``
    against a triangle mesh of the terrain around the moving legs.

    Args:
        robot: the robot.
        terrain: the terrain (None: self-collisions only).
        qs: ``(n, nq)`` configurations.
        legs: the moving legs: every pair involving one of them is checked at every sample.
        wheel_check: ``(n, 6)`` bool, True where leg ``i``'s wheel must clear the terrain at
            sample ``k`` (default: never; stance wheels are in contact).
        static_check: also check the pairs not involving a moving leg, at the first sample.
        clearance: compute the clearance (mesh distances).
        chassis_moves: check the chassis against the terrain at every sample (shifts, rolls).
        contact_lift: if given, also check the wheels in contact (of the moving legs, where
            ``wheel_check`` is False) raised by this height [m]: a rolling wheel may touch the
            ground but must not run into it (a rock face, a slope steeper than about
            ``acos(r / (r + contact_lift))`` for wheel radius ``r``).
        exact_below: the clearance is exact where it is below this [m], and this value (a
            lower bound) elsewhere. Links provably at least this far from the terrain (a bound
            from the highest grid node under their footprint, :func:`_clearance_floor`) need no
            mesh query, and the mesh covers only the footprints of the others. Default: exact
            everywhere.

    Returns:
        A :class:`CollisionReport`.

    Raises:
        InvalidInput: bad shapes.
    """
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    n = qs.shape[0]
    if qs.shape[1] != robot.model.nq:
        raise InvalidInput(f"qs must have shape (n, {robot.model.nq}), got {qs.shape}")
    wc = np.zeros((n, 6), bool) if wheel_check is None else np.asarray(wheel_check, bool)
    if wc.shape != (n, 6):
        raise InvalidInput(f"wheel_check must have shape ({n}, 6), got {wc.shape}")
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    data = scratch_data(robot, "collision.verify")
    names, index, geo, bound, pairs, first, second = _robot_tables(robot, terrain is not None)
    n_geo = len(geo)
    moving = {int(i) for i in legs}
    moves_geo = np.array(
        [
            (nm.startswith("leg") and int(nm[3]) in moving) or (nm == "chassis_0" and chassis_moves)
            for nm in names
        ]
    )
    # placements: every geometry at sample 0, the moving ones at every sample (as 4x4
    # homogeneous matrices: one copy per geometry), the others repeated from sample 0
    mov = [int(g) for g in np.flatnonzero(moves_geo)]
    hom = np.zeros((n, n_geo, 4, 4))
    omg = gd.oMg
    for k in range(n):
        pin.updateGeometryPlacements(robot.model, data, gm, gd, qs[k])
        for g in range(n_geo) if k == 0 else mov:
            hom[k, g] = omg[g].homogeneous
    if n > 1:
        still = ~moves_geo
        hom[1:, still] = hom[0, still]
    rot = np.ascontiguousarray(hom[:, :, :3, :3])
    pos = np.ascontiguousarray(hom[:, :, :3, 3])
    z_top = -np.inf
    hf = mesh = None
    hf_tf = ident = coal.Transform3s()
    dist_ids = [
        (i, index[f"leg{i}_{link}_0"])
        for i in sorted(moving)
        for link in ("thigh", "shin", "fork", "wheel_link")
    ]
    if terrain is not None:
        sub, hf, hf_tf, z_top, field_h = _region_model(
            terrain, np.concatenate([pos[0], pos[:, mov].reshape(-1, 3)]), 1.5, "field"
        )
        if clearance and dist_ids and np.isfinite(exact_below):
            # a mesh of the field's own grid under the links that may come within exact_below
            ids = [a for _, a in dist_ids]
            geoms = [geo[a] for a in ids]
            floor, cells = _clearance_floor(
                sub, field_h, geoms, rot[:, ids], pos[:, ids], exact_below, cells=True
            )
            need = floor < exact_below
            if need.any():
                rows, cols = field_h.shape
                i0, j0 = int(cells[0][need].min()), int(cells[2][need].min())
                i0, j0 = min(i0, cols - 2), min(j0, rows - 2)
                i1 = max(int(cells[1][need].max()), i0 + 1)
                j1 = max(int(cells[3][need].max()), j0 + 1)
                xs, ys = np.asarray(sub.x, float), np.asarray(sub.y, float)
                mesh = _grid_mesh(
                    xs[i0 : i1 + 1], ys[j0 : j1 + 1], field_h[j0 : j1 + 1, i0 : i1 + 1]
                )
        elif clearance and dist_ids:
            mesh_sub, mesh, _, _, mesh_h = _region_model(
                terrain, pos[:, [a for _, a in dist_ids]].reshape(-1, 3), 0.8, "mesh"
            )
            ids = [a for _, a in dist_ids]
            floor = _clearance_floor(
                mesh_sub, mesh_h, [geo[a] for a in ids], rot[:, ids], pos[:, ids], exact_below
            )
    req, res = coal.CollisionRequest(), coal.CollisionResult()
    dreq, dres = coal.DistanceRequest(), coal.DistanceResult()
    report = CollisionReport(ok=True, clearance=np.full(n, np.inf))
    checks = 0
    wheel_ids = {index[f"leg{i}_wheel_link_0"] for i in range(6)}
    if contact_lift is not None and terrain is not None:
        lift = np.array([0.0, 0.0, float(contact_lift)])
        for i in sorted(moving):
            w = index[f"leg{i}_wheel_link_0"]
            for k in np.flatnonzero(~wc[:, i]):
                if pos[k, w, 2] - bound[w] > z_top + contact_lift:
                    continue
                res.clear()
                checks += 1
                raised = coal.Transform3s(rot[k, w], pos[k, w] + lift)
                if coal.collide(geo[w], raised, hf, hf_tf, req, res) > 0:
                    report.n_collisions += 1
                    if report.ok:
                        report.ok = False
                        report.first_index = int(k)
                        report.first_pair = (f"leg{i}_wheel_link_0 (rolling)", _TERRAIN)
    moves = np.array(
        [bool(moving.intersection(p.legs)) or (chassis_moves and not p.legs) for p in pairs]
    )
    is_wheel = np.array([p.kind == "wheel" for p in pairs])
    wheel_leg = np.array([p.legs[0] if p.kind == "wheel" else 0 for p in pairs])
    # which (sample, pair) to query: moving pairs everywhere, static ones at sample 0
    todo = np.repeat(moves[None, :], n, axis=0)
    if static_check:
        todo[0] = True
    todo &= ~is_wheel[None, :] | wc[:, wheel_leg]
    # bounding-sphere prefilter (exact: a pair it skips cannot touch)
    terr = second < 0
    near = np.zeros((n, len(pairs)), bool)
    near[:, terr] = pos[:, first[terr], 2] - bound[first[terr]] <= z_top
    sep = np.linalg.norm(pos[:, first[~terr]] - pos[:, second[~terr]], axis=2)
    near[:, ~terr] = sep <= bound[first[~terr]] + bound[second[~terr]]

    placed: dict[tuple[int, int], coal.Transform3s] = {}  # each placement made once

    def tf(k: int, g: int) -> coal.Transform3s:
        key = (k, g)
        out = placed.get(key)
        if out is None:
            out = placed[key] = coal.Transform3s(rot[k, g], pos[k, g])
        return out

    work = todo & near
    firsts, seconds = first.tolist(), second.tolist()
    for k in range(n):
        for j in np.flatnonzero(work[k]).tolist():
            a, b = firsts[j], seconds[j]
            gb, tb = (hf, hf_tf) if b < 0 else (geo[b], tf(k, b))
            res.clear()
            checks += 1
            if coal.collide(geo[a], tf(k, a), gb, tb, req, res) > 0:
                report.n_collisions += 1
                if report.ok:
                    report.ok = False
                    report.first_index = k
                    report.first_pair = (pairs[j].first, pairs[j].second)
        if mesh is not None:
            cand = sorted(
                (floor[k, j], a)
                for j, (i, a) in enumerate(dist_ids)
                if not (a in wheel_ids and not wc[k, i])
            )
            best = np.inf
            for lower, a in cand:
                if lower >= min(best, exact_below):
                    break
                dres.clear()
                best = min(best, float(coal.distance(geo[a], tf(k, a), mesh, ident, dreq, dres)))
            if cand:  # exact below exact_below, that value (a lower bound) above it
                best = min(best, float(exact_below))
            report.clearance[k] = best
    report.n_checks = checks
    finite = report.clearance[np.isfinite(report.clearance)]
    report.min_clearance = float(finite.min()) if finite.size else float("inf")
    return report
