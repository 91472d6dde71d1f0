"""Planar poses, SE(2)/SE(3) helpers and convex polygons.

Frames: the world frame has x forward, y left, z up [m]. A :class:`Pose2` is a chassis
pose projected on the ground plane: position (x, y) [m] and heading ``yaw`` [rad] about +z.
Polygons are ``(n, 2)`` arrays of vertices in counter-clockwise order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput

__all__ = [
    "Pose2",
    "convex_hull",
    "convex_hull_points",
    "halfspaces",
    "hull_signed_distance",
    "joint_travel",
    "point_in_polygon",
    "polygon_area",
    "rot_z",
    "se3_from_pose2",
    "signed_distance",
    "wrap_angle",
    "yaw_of",
]


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle [rad] to [-pi, pi)."""
    return (
        (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi
        if isinstance(a, np.ndarray)
        else (a + math.pi) % (2.0 * math.pi) - math.pi
    )


def joint_travel(q: np.ndarray, near: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Largest joint travel [rad] from ``near`` to ``q``, as servos that cannot wrap turn.

    Each joint (last axis) is taken ``2 pi`` round next to ``near`` where that stays within
    its limits ``[lo, hi]`` (a +-pi joint's servo then turns the short way), else as it is:
    the distance the servos turn, not the wrapped angle. Broadcasts over leading axes; the
    result drops the last axis. The robot's onboard IK and the move planner's model of it
    choose between a leg's two wrist solutions by this travel.
    """
    q = np.asarray(q, dtype=float)
    near = np.asarray(near, dtype=float)
    cand = near + wrap_angle(q - near)
    inside = (cand >= lo) & (cand <= hi)
    return np.max(np.abs(np.where(inside, cand, q) - near), axis=-1)


def rot_z(yaw: float) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation by ``yaw`` [rad] about +z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(rotation: np.ndarray) -> float:
    """Heading [rad] of a rotation matrix: the angle of its x axis projected on the ground."""
    r = np.asarray(rotation)
    return math.atan2(r[1, 0], r[0, 0])


@dataclass(frozen=True)
class Pose2:
    """Chassis pose in the ground plane: ``(x, y)`` [m] and ``yaw`` [rad] (world frame).

    Immutable. Composition ``a * b`` is the SE(2) product (``b`` expressed in ``a``'s frame).
    """

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise InvalidInput(f"Pose2.{name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))

    @property
    def xy(self) -> np.ndarray:
        """Position ``(2,)`` [m]."""
        return np.array([self.x, self.y])

    def as_array(self) -> np.ndarray:
        """``(3,)`` array ``[x, y, yaw]``."""
        return np.array([self.x, self.y, self.yaw])

    def rotation(self) -> np.ndarray:
        """2-D rotation matrix (2, 2) of the heading."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s], [s, c]])

    def transform(self, points: np.ndarray) -> np.ndarray:
        """Map points ``(..., 2)`` from this pose's frame to the world frame."""
        p = np.asarray(points, dtype=float)
        return p @ self.rotation().T + self.xy

    def inverse_transform(self, points: np.ndarray) -> np.ndarray:
        """Map points ``(..., 2)`` from the world frame to this pose's frame."""
        p = np.asarray(points, dtype=float)
        return (p - self.xy) @ self.rotation()

    def __mul__(self, other: Pose2) -> Pose2:
        x, y = self.transform(other.xy)
        return Pose2(float(x), float(y), float(wrap_angle(self.yaw + other.yaw)))

    def inverse(self) -> Pose2:
        """The pose ``p`` with ``self * p == identity``."""
        x, y = -self.rotation().T @ self.xy
        return Pose2(float(x), float(y), float(wrap_angle(-self.yaw)))

    def distance(self, other: Pose2) -> float:
        """Euclidean distance [m] between the positions."""
        return math.hypot(self.x - other.x, self.y - other.y)

    @classmethod
    def from_array(cls, a: np.ndarray | tuple[float, ...]) -> Pose2:
        """Build from ``[x, y]`` or ``[x, y, yaw]``."""
        v = np.asarray(a, dtype=float).ravel()
        if v.shape not in ((2,), (3,)):
            raise InvalidInput(f"Pose2 needs [x, y] or [x, y, yaw], got shape {v.shape}")
        return cls(float(v[0]), float(v[1]), float(v[2]) if v.size == 3 else 0.0)


def se3_from_pose2(pose: Pose2, z: float = 0.0, roll: float = 0.0, pitch: float = 0.0) -> pin.SE3:
    """SE(3) placement (world frame) with heading ``pose.yaw`` and height ``z`` [m].

    Rotation = Rz(yaw) Ry(pitch) Rx(roll).
    """
    rot = pin.rpy.rpyToMatrix(roll, pitch, pose.yaw)
    return pin.SE3(rot, np.array([pose.x, pose.y, z]))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull ``(m, 2)`` of points ``(n, 2)``, counter-clockwise (Andrew's monotone chain).

    Collinear points are dropped. Fewer than three distinct points give a degenerate hull
    (``m < 3``).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if p.shape[0] == 0:
        return p
    return np.array(_hull(p), dtype=float)


def convex_hull_points(points: np.ndarray) -> list[tuple[float, float]]:
    """:func:`convex_hull` of ``(n, 2)`` points (n >= 1) as a list of plain-float tuples."""
    return _hull(points)


def _hull(p: np.ndarray) -> list[tuple[float, float]]:
    """:func:`convex_hull` of ``(n, 2)`` points (n >= 1) as a list of plain-float tuples."""
    pts = sorted(set(map(tuple, p.round(12).tolist())))  # plain floats: fast arithmetic
    if len(pts) <= 2:
        return pts

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for q in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 1e-12:
            lower.pop()
        lower.append(q)
    upper: list[tuple] = []
    for q in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 1e-12:
            upper.pop()
        upper.append(q)
    return lower[:-1] + upper[:-1]


def hull_signed_distance(points: np.ndarray, point: tuple[float, float]) -> float:
    """:func:`signed_distance` from ``point`` to ``convex_hull(points)``, on plain floats.

    The same tests and formulas as the two functions it stands for (``points`` ``(n, 2)``,
    n >= 1), without their numpy calls: the support polygons of a stance have at most six
    vertices, where numpy's per-call overhead dominates.
    """
    hull = _hull(points)
    x, y = float(point[0]), float(point[1])
    m = len(hull)
    if m >= 3:
        best = math.inf
        for k in range(m):
            px, py = hull[k]
            qx, qy = hull[k + 1] if k + 1 < m else hull[0]
            nx, ny = qy - py, px - qx  # outward normal of the CCW edge, as halfspaces()
            nn = math.sqrt(nx * nx + ny * ny)
            nx, ny = nx / nn, ny / nn
            slack = (nx * px + ny * py) - (nx * x + ny * y)
            if slack < 0.0:
                break
            best = min(best, slack)
        else:
            return best
    best = math.inf
    for k in range(m):
        ax, ay = hull[k]
        bx, by = hull[k + 1] if k + 1 < m else hull[0]
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        t = 0.0 if dd == 0.0 else min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy) / dd))
        ex, ey = x - (ax + t * dx), y - (ay + t * dy)
        best = min(best, math.sqrt(ex * ex + ey * ey))
    return -best


def polygon_area(poly: np.ndarray) -> float:
    """Signed area [m^2] of a polygon (> 0 counter-clockwise)."""
    p = np.asarray(poly, dtype=float)
    if p.shape[0] < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def halfspaces(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H-representation ``A x <= b`` of a counter-clockwise convex polygon.

    Rows of ``A`` are unit outward normals, so ``b - A x`` is the distance [m] from ``x`` to
    each edge's line (positive inside).
    """
    p = np.asarray(poly, dtype=float)
    if p.shape[0] < 3:
        raise InvalidInput(f"a polygon needs at least 3 vertices, got {p.shape[0]}")
    n = np.empty((p.shape[0], 2))
    n[:-1, 0] = p[1:, 1] - p[:-1, 1]  # outward normal (e_y, -e_x) of the edge e = p[k+1] - p[k]
    n[-1, 0] = p[0, 1] - p[-1, 1]
    n[:-1, 1] = p[:-1, 0] - p[1:, 0]
    n[-1, 1] = p[-1, 0] - p[0, 0]
    n /= np.sqrt(n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1])[:, None]
    return n, n[:, 0] * p[:, 0] + n[:, 1] * p[:, 1]


def signed_distance(poly: np.ndarray, point: np.ndarray) -> float:
    """Signed distance [m] from ``point`` (2,) to the boundary of a convex CCW polygon.

    Positive inside (the distance to the nearest edge), negative outside (minus the Euclidean
    distance to the polygon). A degenerate polygon (< 3 vertices) gives the negated distance
    to its segment or point.
    """
    p = np.asarray(poly, dtype=float)
    x = np.asarray(point, dtype=float).ravel()[:2]
    if p.shape[0] >= 3:
        a, b = halfspaces(p)
        slack = b - a @ x
        if np.all(slack >= 0.0):
            return float(slack.min())
    if p.shape[0] == 0:
        return -math.inf
    # Outside (or degenerate): distance to the closest edge segment.
    best = math.inf
    m = p.shape[0]
    for i in range(m):
        a0, a1 = p[i], p[(i + 1) % m]
        d = a1 - a0
        t = 0.0 if not d.any() else float(np.clip(np.dot(x - a0, d) / np.dot(d, d), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(x - (a0 + t * d))))
    return -best


def point_in_polygon(poly: np.ndarray, point: np.ndarray, margin: float = 0.0) -> bool:
    """True if ``point`` is inside the convex polygon by at least ``margin`` [m]."""
    return signed_distance(poly, point) >= margin
