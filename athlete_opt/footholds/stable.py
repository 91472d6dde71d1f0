r"""The set S of paper Fig. 8 as linear constraints on the new foot position.

After touch-down the support polygon is ``hull(O + {p})``: the feet ``O`` that stay in contact
and the new foot ``p``. "The CoM ``c`` is inside it with margin ``m``" is not linear in ``p`` in
general; :func:`stable_set` builds a sound linear inner approximation:

- Let ``H = hull(O)`` (CCW) and ``d_j`` the signed distance from ``c`` to the line of its edge
  ``j``. If every ``d_j >= m`` then ``H`` alone already has the margin and, since adding a point
  only grows a hull, **every** ``p`` is stable: S is the whole plane.
- Otherwise the "bad" edges (``d_j < m``) must be replaced by ``p``. Take the shortest cyclic
  chain of edges of ``H`` containing all bad edges, from vertex ``a`` to vertex ``b``, and
  replace it by the two edges ``a -> p -> b``. The closed polygon ``a, p, b, (H from b to a)``
  has ``c`` at distance ``>= m`` to the left of every edge if

  .. math:: (p - a) \times (c - a) \ge m\,|p - a|, \qquad (b - p) \times (c - p) \ge m\,|b - p|

  Each is a planar second-order cone with apex ``a`` (resp. ``b``), i.e. an angular sector of
  opening ``pi - 2 asin(m / |c - a|)``: exactly two half-planes through the apex. The triangles
  ``(c, v_k, v_{k+1})`` of such a polygon each contain the part of the disc of radius ``m``
  around ``c`` in their angular sector, and they wind around ``c``, so the disc is inside
  their union, itself inside ``hull(O + {p})``: the margin is at least ``m``. Four linear
  rows, necessary-and-sufficient for the star polygon, sufficient for the hull.

The CoM itself moves a little with the foot (the swing leg's links move); callers linearize at
a reference foot position and verify the final stance with an exact margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import convex_hull_points

__all__ = ["StableSet", "stable_set"]


@dataclass(frozen=True)
class StableSet:
    """Linear inner approximation of the stable foot positions (``A p_xy <= b``).

    Attributes:
        active: False if every foot position is stable (``A``, ``b`` are then empty).
        feasible: False if no foot position can give the margin (``A`` is then ``0 <= -1``).
        A: ``(r, 2)`` rows (unit norm).
        b: ``(r,)`` offsets.
        com: CoM xy ``(2,)`` the set was built for [m].
        margin: the margin [m] it guarantees.
        others_margin: margin [m] of the CoM in the polygon of the other feet alone.
        chain: ``(a, b)`` vertices ``(2, 2)`` the new foot connects to (None if not active).
        message: why it is infeasible (empty otherwise).
    """

    active: bool
    feasible: bool
    A: np.ndarray
    b: np.ndarray
    com: np.ndarray
    margin: float
    others_margin: float
    chain: np.ndarray | None = None
    message: str = ""


def _rot(v: np.ndarray, ang: float) -> np.ndarray:
    c, s = math.cos(ang), math.sin(ang)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _sector(apex: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``{apex + v : v counter-clockwise from direction lo to direction hi}``."""
    rows = np.array([[lo[1], -lo[0]], [-hi[1], hi[0]]])  # cross(lo, v) >= 0, cross(v, hi) >= 0
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    return rows, rows @ apex


def stable_set(others: np.ndarray, com: np.ndarray, margin: float) -> StableSet:
    """S for a new foot joining the feet ``others``: see the module docstring.

    Args:
        others: ``(k, 2)`` (or ``(k, 3)``) positions of the feet that stay in contact [m].
        com: CoM ``(2,)`` or ``(3,)`` after touch-down (its xy is used) [m].
        margin: required margin of the CoM in the support polygon after touch-down [m], >= 0.

    Returns:
        A :class:`StableSet`.

    Raises:
        InvalidInput: bad shapes or a negative / non-finite margin.
    """
    o = np.asarray(others, dtype=float)
    if o.ndim != 2 or o.shape[1] not in (2, 3):
        raise InvalidInput(f"others must have shape (k, 2) or (k, 3), got {o.shape}")
    c = np.asarray(com, dtype=float).ravel()[:2]
    if c.size != 2 or not np.all(np.isfinite(c)):
        raise InvalidInput("com must be a finite (2,) or (3,) vector")
    if not (math.isfinite(margin) and margin >= 0.0):
        raise InvalidInput(f"margin must be finite and >= 0 [m], got {margin}")
    empty = (np.zeros((0, 2)), np.zeros(0))
    bad_rows = (np.zeros((1, 2)), np.array([-1.0]))
    pts = convex_hull_points(o[:, :2]) if o.shape[0] else []
    k = len(pts)
    if k < 2:
        return StableSet(
            True,
            False,
            *bad_rows,
            c,
            margin,
            -math.inf,
            message=f"only {k} distinct other foot: one more foot cannot make a polygon",
        )
    # signed distance of the CoM to each edge's line, on plain floats (the formulas of
    # edges = roll(hull, -1) - hull, |edges|, cross(edge, c - hull) / |edge|, in that order)
    cx, cy = float(c[0]), float(c[1])
    dl = []
    for j in range(k):
        hx, hy = pts[j]
        nx_, ny_ = pts[j + 1] if j + 1 < k else pts[0]
        ex, ey = nx_ - hx, ny_ - hy
        dl.append((ex * (cy - hy) - ey * (cx - hx)) / math.sqrt(ex * ex + ey * ey))
    others_margin = min(dl) if k >= 3 else -min(abs(v) for v in dl)
    if k >= 3 and min(dl) >= margin:
        return StableSet(False, True, *empty, c, margin, others_margin)
    hull = np.array(pts, dtype=float)
    dist = np.array(dl)
    good = dist >= margin
    if k == 2:
        good[:] = False
        good[int(np.argmax(dist))] = dist.max() >= margin
    if not good.any():
        return StableSet(
            True,
            False,
            *bad_rows,
            c,
            margin,
            others_margin,
            message=(
                f"the CoM is within {margin:.3f} m of every edge of the other feet's polygon: "
                "no single foot position gives that margin"
            ),
        )
    # longest cyclic run of good edges; the chain to replace is its complement
    best_len, best_start = 0, 0
    for s in range(k):
        if good[s] and not good[s - 1]:
            n = 0
            while n < k and good[(s + n) % k]:
                n += 1
            if n > best_len:
                best_len, best_start = n, s
    if best_len == k:  # pragma: no cover - handled above
        return StableSet(False, True, *empty, c, margin, others_margin)
    end_good = (best_start + best_len - 1) % k  # last good edge
    a = hull[(end_good + 1) % k]  # chain starts where the good run ends
    b = hull[best_start]  # ... and ends where it starts again
    rows, offs = [], []
    for apex, sign in ((a, -1.0), (b, 1.0)):
        w = c - apex
        dw = float(np.linalg.norm(w))
        if dw <= margin + 1e-9:
            return StableSet(
                True,
                False,
                *bad_rows,
                c,
                margin,
                others_margin,
                np.array([a, b]),
                message=f"the CoM is within {margin:.3f} m of foot {np.round(apex, 3).tolist()}",
            )
        wh = w / dw
        phi = math.asin(margin / dw)
        if sign < 0:  # edge a -> p: directions from R(-(pi - phi)) w to R(-phi) w
            lo, hi = _rot(wh, -(math.pi - phi)), _rot(wh, -phi)
        else:  # edge p -> b, seen from b: directions from R(phi) w to R(pi - phi) w
            lo, hi = _rot(wh, phi), _rot(wh, math.pi - phi)
        r, q = _sector(apex, lo, hi)
        rows.append(r)
        offs.append(q)
    return StableSet(
        True,
        True,
        np.vstack(rows),
        np.concatenate(offs),
        c,
        margin,
        others_margin,
        np.array([a, b]),
    )
