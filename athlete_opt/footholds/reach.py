"""Reach polygons (cached) and convex-polygon clipping for the foothold and shift QPs.

:meth:`AthleteModel.reach_polygon` costs ~2 ms (a batch IK over rays). For a level chassis
(no roll or pitch) the polygon only depends on the leg and on the foot height relative to the
hips, and moves rigidly with the chassis' ``(x, y, yaw)``; :func:`reach_polygon` caches it in
the chassis frame keyed on ``(leg, height relative to the chassis [mm])`` and transforms it.
A tilted chassis is not cached.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import halfspaces

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = [
    "ReachMemo",
    "clip_polygon",
    "reach_halfspaces",
    "reach_polygon",
    "reach_polygon_range",
    "reach_range_halfspaces",
]

_CACHE: OrderedDict[tuple, tuple[object, np.ndarray]] = OrderedDict()
_CACHE_SIZE = 4096
#: Heights relative to the chassis are rounded to this [m] for the cache key.
_HEIGHT_QUANTUM = 1e-3
#: Largest ``half-planes x vertices`` :func:`clip_polygon` tests on plain floats.
_SMALL_CLIP = 512


def clip_polygon(poly: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Intersect a convex CCW polygon with the half-planes ``a x <= b`` (Sutherland-Hodgman).

    Args:
        poly: ``(m, 2)`` convex polygon, counter-clockwise.
        a: ``(r, 2)`` half-plane normals.
        b: ``(r,)`` offsets.
        tol: points within ``tol`` of a line count as inside.

    Returns:
        The clipped polygon ``(k, 2)`` CCW (``(0, 2)`` if empty).
    """
    out = np.asarray(poly, dtype=float).reshape(-1, 2)
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).ravel()
    if out.shape[0] < 3:
        return np.zeros((0, 2))
    pts = out.tolist()
    rows = a.tolist()
    offs = b.tolist()
    if len(rows) * len(pts) > _SMALL_CLIP:
        slack = b[:, None] - a @ out.T  # (r, m): >= 0 inside
        inside = slack >= -tol
        cut = np.flatnonzero(~inside.all(axis=1))
        if cut.size == 0:
            return _dedupe(out)
        if not inside.any(axis=1).all():
            return np.zeros((0, 2))  # every vertex outside one half-plane
        order = cut.tolist()
    else:
        order = range(len(rows))
    clipped = _clip_list(pts, rows, offs, order, tol)
    if clipped is None:
        return np.zeros((0, 2))
    if len(clipped) * len(rows) <= _SMALL_CLIP:
        return _dedupe_small(clipped)
    return _dedupe(np.array(clipped))


def _clip_list(
    pts: list[list[float]],
    rows: list[list[float]],
    offs: list[float],
    order: Iterable[int],
    tol: float,
) -> list[list[float]] | None:
    """Sutherland-Hodgman of a vertex list by the half-planes ``order`` (None: emptied).

    On plain floats (the polygons have a handful of vertices): a half-plane that keeps every
    vertex is skipped, one that keeps none empties the polygon (a clipped polygon lies inside
    the original, so this is the same as testing the original vertices first).
    """
    for r in order:
        ax, ay = rows[r]
        br = offs[r]
        s = [br - (ax * x + ay * y) for x, y in pts]
        if min(s) >= -tol:
            continue
        if max(s) < -tol:
            return None
        keep = [v >= -tol for v in s]
        m = len(pts)
        nxt = []
        for k in range(m):
            k1 = k + 1 if k + 1 < m else 0
            if keep[k]:
                nxt.append(pts[k])
            if keep[k] != keep[k1]:
                t = s[k] / (s[k] - s[k1])
                px, py = pts[k]
                qx, qy = pts[k1]
                nxt.append([px + t * (qx - px), py + t * (qy - py)])
        if len(nxt) < 3:
            return None
        pts = nxt
    return pts


def clip_polygon_groups(
    poly: np.ndarray, groups: list[tuple[np.ndarray, np.ndarray]], tol: float = 1e-12
) -> tuple[np.ndarray, int]:
    """:func:`clip_polygon` by each group of half-planes ``(a, b)`` in turn, on one vertex list.

    The same polygon (bitwise) as clipping the result of each group by the next one, without
    the conversions between the calls.

    Returns:
        The clipped polygon ``(k, 2)`` and the index of the group that emptied it (``-1`` if
        none did; the polygon is then ``(0, 2)`` exactly when a group emptied it).
    """
    pts = np.asarray(poly, dtype=float).reshape(-1, 2).tolist()
    for g, (a, b) in enumerate(groups):
        if len(pts) < 3:
            return np.zeros((0, 2)), g
        rows = a.tolist()
        if len(rows) * len(pts) > _SMALL_CLIP:  # clip_polygon's own numpy screening
            out = clip_polygon(np.array(pts), a, b, tol)
            if out.shape[0] < 3:
                return out, g
            pts = out.tolist()
            continue
        clipped = _clip_list(pts, rows, b.tolist(), range(len(rows)), tol)
        if clipped is None:
            return np.zeros((0, 2)), g
        pts = _dedupe_list(clipped)
        if len(pts) < 3:
            return np.zeros((0, 2)), g
    return np.array(pts, dtype=float), -1


def _dedupe_list(pts: list[list[float]]) -> list[list[float]]:
    """The vertices of a list without duplicate consecutive ones (within 1e-12 m)."""
    m = len(pts)
    keep = []
    for k in range(m):
        px, py = pts[k]
        qx, qy = pts[k + 1] if k + 1 < m else pts[0]
        dx, dy = px - qx, py - qy
        if math.sqrt(dx * dx + dy * dy) > 1e-12:
            keep.append(pts[k])
    return keep


def _dedupe_small(pts: list[list[float]]) -> np.ndarray:
    """:func:`_dedupe` of a short vertex list of plain floats (same test, no numpy calls)."""
    keep = _dedupe_list(pts)
    return np.array(keep, dtype=float) if len(keep) >= 3 else np.zeros((0, 2))


def _dedupe(out: np.ndarray) -> np.ndarray:
    """Drop duplicate consecutive vertices; ``(0, 2)`` if fewer than 3 remain."""
    d = np.empty_like(out)
    d[:-1] = out[:-1] - out[1:]
    d[-1] = out[-1] - out[0]
    keep = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) > 1e-12
    out = out[keep]  # a copy: never hand back the caller's array
    return out if out.shape[0] >= 3 else np.zeros((0, 2))


def _level(chassis: pin.SE3) -> bool:
    r = chassis.rotation
    return abs(r[2, 0]) < 1e-9 and abs(r[2, 1]) < 1e-9


def reach_polygon(
    robot: AthleteModel,
    leg: int,
    chassis: pin.SE3,
    foot_height: float,
    margin: float = 0.05,
) -> np.ndarray:
    """:meth:`AthleteModel.reach_polygon` of ``leg`` at ``foot_height`` [m], cached.

    Same answer (world xy, CCW, ``(0, 2)`` if empty) up to rounding the height relative to the
    chassis to 1 mm; the polygon's ``margin`` [m] (short of full extension and pulled in from
    the boundary) absorbs that.
    """
    i = robot.leg_index(leg)
    if not math.isfinite(foot_height):
        raise InvalidInput(f"foot_height must be finite, got {foot_height}")
    if not _level(chassis):
        return robot.reach_polygon(i, chassis, foot_height, margin=margin)
    rel = round((foot_height - float(chassis.translation[2])) / _HEIGHT_QUANTUM)
    local = _memo(
        _CACHE,
        (id(robot.model), i, rel, round(margin, 6)),
        robot.model,
        lambda: robot.reach_polygon(i, pin.SE3.Identity(), rel * _HEIGHT_QUANTUM, margin=margin),
    )
    return _placed(local, chassis)


def _memo(
    cache: OrderedDict, key: tuple, model: object, compute: Callable[[], np.ndarray]
) -> np.ndarray:
    """``cache[key]`` (an LRU of :data:`_CACHE_SIZE` entries for ``model``), computed if absent."""
    hit = cache.get(key)
    if hit is None or hit[0] is not model:
        hit = (model, compute())
        cache[key] = hit
        if len(cache) > _CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return hit[1]


def _placed(local: np.ndarray, chassis: pin.SE3) -> np.ndarray:
    """A polygon of the chassis frame (level chassis) in world xy (a new array)."""
    if local.shape[0] == 0:
        return np.zeros((0, 2))
    return local @ chassis.rotation[:2, :2].T + chassis.translation[:2]


def reach_polygon_range(
    robot: AthleteModel,
    leg: int,
    chassis: pin.SE3,
    z_lo: float,
    z_hi: float,
    margin: float = 0.05,
) -> np.ndarray:
    """Reach polygon valid for every foot height in ``[z_lo, z_hi]`` [m].

    The intersection of the polygons at the two ends. The outer reach radius
    ``sqrt(L^2 - dz^2)`` is concave in the height, so its minimum over the interval is at an
    end; the IK check of the final answer is the arbiter.
    """
    if _level(chassis) and math.isfinite(z_lo) and math.isfinite(z_hi):
        # level chassis: the intersection moves rigidly with it, cached in the chassis frame
        i = robot.leg_index(leg)
        local = _range_local(robot, i, float(chassis.translation[2]), z_lo, z_hi, margin)[0]
        return _placed(local, chassis)
    return _range(robot, leg, chassis, z_lo, z_hi, margin)


_RANGE_CACHE: OrderedDict[tuple, tuple[object, tuple]] = OrderedDict()


def reach_range_halfspaces(
    robot: AthleteModel,
    leg: int,
    chassis: pin.SE3,
    z_lo: float,
    z_hi: float,
    margin: float = 0.05,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`reach_polygon_range` and its :func:`reach_halfspaces` ``(polygon, A, b)``.

    For a level chassis the half-planes are cached in the chassis frame with the polygon and
    moved rigidly (``A R^T``, ``b + A t``: the same rows up to rounding), so none are
    recomputed per call.
    """
    if _level(chassis) and math.isfinite(z_lo) and math.isfinite(z_hi):
        i = robot.leg_index(leg)
        local, a_l, b_l = _range_local(robot, i, float(chassis.translation[2]), z_lo, z_hi, margin)
        rt = chassis.rotation[:2, :2].T
        t = chassis.translation[:2]
        poly = local @ rt + t if local.shape[0] else np.zeros((0, 2))
        a = a_l @ rt
        return poly, a, b_l + a @ t
    poly = reach_polygon_range(robot, leg, chassis, z_lo, z_hi, margin)
    return (poly, *reach_halfspaces(poly))


def _range_local(
    robot: AthleteModel, i: int, chassis_z: float, z_lo: float, z_hi: float, margin: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chassis-frame :func:`reach_polygon_range` and its :func:`reach_halfspaces`, cached.

    The frame is that of a level chassis at height ``chassis_z`` [m]; the arrays are read-only.
    """
    key = (
        id(robot.model),
        i,
        round((z_lo - chassis_z) / _HEIGHT_QUANTUM),
        round((z_hi - chassis_z) / _HEIGHT_QUANTUM),
        abs(z_hi - z_lo) < 0.5 * _HEIGHT_QUANTUM,
        round(margin, 6),
    )

    def compute() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        local = pin.SE3(np.eye(3), np.array([0.0, 0.0, chassis_z]))
        poly = np.array(_range(robot, i, local, z_lo, z_hi, margin), dtype=float)
        out = (poly, *reach_halfspaces(poly))
        for arr in out:
            arr.flags.writeable = False
        return out

    return _memo(_RANGE_CACHE, key, robot.model, compute)


def _range(
    robot: AthleteModel, leg: int, chassis: pin.SE3, z_lo: float, z_hi: float, margin: float
) -> np.ndarray:
    """:func:`reach_polygon_range` computed (not cached)."""
    p0 = reach_polygon(robot, leg, chassis, z_lo, margin)
    if abs(z_hi - z_lo) < 0.5 * _HEIGHT_QUANTUM or p0.shape[0] == 0:
        return p0
    p1 = reach_polygon(robot, leg, chassis, z_hi, margin)
    if p1.shape[0] == 0:
        return p1
    a, b = halfspaces(p1)
    return clip_polygon(p0, a, b)


class ReachMemo:
    """Reach polygons of one leg from one chassis placement, memoized by height band.

    :func:`reach_polygon_range` of a level chassis depends on the heights only through their
    1 mm quantization (and on whether they are within half a quantum of each other), so every
    region of a foothold solve at the same height band shares one polygon, its half-planes
    and its bounding box. A tilted chassis is memoized on the exact heights.
    """

    def __init__(self, robot: AthleteModel, leg: int, chassis: pin.SE3, margin: float) -> None:
        self.robot, self.leg, self.chassis, self.margin = robot, leg, chassis, margin
        self._level = _level(chassis)
        self._z = float(chassis.translation[2])
        self._memo: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, tuple]] = {}

    def get(self, z_lo: float, z_hi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
        """``(polygon, A, b, (xmin, xmax, ymin, ymax))`` valid on ``[z_lo, z_hi]`` [m].

        ``A``, ``b`` are :func:`reach_halfspaces` of the polygon; the box is empty-safe
        (``(inf, -inf, inf, -inf)`` for an empty polygon).
        """
        if self._level:
            key = (
                round((z_lo - self._z) / _HEIGHT_QUANTUM),
                round((z_hi - self._z) / _HEIGHT_QUANTUM),
                abs(z_hi - z_lo) < 0.5 * _HEIGHT_QUANTUM,
            )
        else:
            key = (z_lo, z_hi)
        hit = self._memo.get(key)
        if hit is None:
            poly, a, b = reach_range_halfspaces(
                self.robot, self.leg, self.chassis, z_lo, z_hi, self.margin
            )
            if poly.shape[0]:
                xs, ys = poly.T.tolist()  # plain floats: the same extremes, no reductions
                box = (min(xs), max(xs), min(ys), max(ys))
            else:
                box = (math.inf, -math.inf, math.inf, -math.inf)
            hit = (poly, a, b, box)
            self._memo[key] = hit
        return hit


def reach_halfspaces(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)`` of a reach polygon (``A x <= b``, unit rows); empty polygon -> infeasible row.

    An empty polygon gives the single row ``0 x <= -1`` so that a QP using it is infeasible
    rather than unconstrained.
    """
    if poly.shape[0] < 3:
        return np.zeros((1, 2)), np.array([-1.0])
    return halfspaces(poly)
