"""The chassis plan as a path parameterized by progress ``s`` [m].

Progress is the arc length of the chassis path plus ``ROTATION_RADIUS`` x |yaw change| for
rotations (the feet's travel per radian). World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2, wrap_angle

__all__ = ["ROTATION_RADIUS", "ChassisPath"]

#: Foot travel per radian of chassis rotation used to weigh rotations in the progress [m/rad].
ROTATION_RADIUS = 2.5


class ChassisPath:
    """A chassis plan (a list of :class:`Pose2`) as a path parameterized by progress ``s`` [m].

    ``s`` grows by the translation distance plus ``ROTATION_RADIUS * |dyaw|`` of each
    primitive; :meth:`pose_at` interpolates position and yaw linearly within a primitive.
    *Segments* are runs of primitives with the same kind (translation with one heading and no
    rotation, rotation in place, or mixed) and end where a single command must end.
    """

    def __init__(self, poses: Sequence[Pose2]) -> None:
        if isinstance(poses, (str, bytes)) or not hasattr(poses, "__iter__"):
            raise InvalidInput(
                f"a chassis plan must be a sequence of Pose2, got {type(poses).__name__}"
            )
        poses = list(poses)
        if len(poses) < 1:
            raise InvalidInput("a chassis plan needs at least one pose")
        try:
            self.poses = [p if isinstance(p, Pose2) else Pose2.from_array(p) for p in poses]
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"chassis plan poses must be Pose2 (x, y, yaw): {exc}") from exc
        for k, p in enumerate(self.poses):
            if not all(math.isfinite(v) for v in (p.x, p.y, p.yaw)):
                raise InvalidInput(f"chassis plan pose {k} is not finite: {p}")
        xy = np.array([p.xy for p in self.poses])
        yaw = np.unwrap(np.array([p.yaw for p in self.poses]))
        self._xy, self._yaw = xy, yaw
        d = np.linalg.norm(np.diff(xy, axis=0), axis=1) if len(xy) > 1 else np.zeros(0)
        dy = np.abs(np.diff(yaw)) if len(yaw) > 1 else np.zeros(0)
        self._ds = d + ROTATION_RADIUS * dy
        self.s = np.concatenate([[0.0], np.cumsum(self._ds)])
        kinds = []
        for k in range(len(d)):
            if d[k] < 1e-9:
                kinds.append(("rot", float(np.sign(yaw[k + 1] - yaw[k]))))
            else:
                h = math.atan2(*(xy[k + 1] - xy[k])[::-1])
                kinds.append(("move", round(h, 6), bool(dy[k] > 1e-9)))
        self._kinds = kinds
        bounds = [0.0]
        for k in range(1, len(kinds)):
            if kinds[k] != kinds[k - 1] or kinds[k][0] == "move" and kinds[k][2]:
                bounds.append(float(self.s[k]))
        bounds.append(float(self.s[-1]))
        self.segment_bounds = np.array(sorted(set(bounds)))

    @property
    def length(self) -> float:
        """Total progress [m] from the first pose to the last."""
        return float(self.s[-1])

    def _index(self, s: float) -> tuple[int, float]:
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self.s, s, side="right") - 1)
        k = min(max(k, 0), max(len(self._ds) - 1, 0))
        if len(self._ds) == 0 or self._ds[k] <= 0:
            return k, 0.0
        return k, (s - self.s[k]) / self._ds[k]

    def pose_at(self, s: float) -> Pose2:
        """Interpolated chassis pose at progress ``s``."""
        if len(self.poses) == 1:
            return self.poses[0]
        k, u = self._index(s)
        xy = (1 - u) * self._xy[k] + u * self._xy[k + 1]
        yaw = (1 - u) * self._yaw[k] + u * self._yaw[k + 1]
        return Pose2(float(xy[0]), float(xy[1]), float(wrap_angle(yaw)))

    def direction_at(self, s: float) -> np.ndarray:
        """Unit xy direction of travel at ``s`` (the next translation if rotating in place)."""
        k, _ = self._index(s)
        for j in range(k, len(self._ds)):
            d = self._xy[j + 1] - self._xy[j]
            n = np.linalg.norm(d)
            if n > 1e-9:
                return d / n
        d = self._xy[-1] - self._xy[0]
        n = np.linalg.norm(d)
        if n > 1e-9:
            return d / n
        return np.array([math.cos(self.poses[-1].yaw), math.sin(self.poses[-1].yaw)])

    def is_rotation(self, s: float) -> bool:
        """True if the primitive at progress ``s`` is a rotation in place."""
        if not self._kinds:
            return False
        k, _ = self._index(s)
        return self._kinds[k][0] == "rot"

    def segment_end(self, s: float) -> float:
        """Progress at which the segment containing ``s`` ends."""
        i = int(np.searchsorted(self.segment_bounds, s + 1e-9, side="right"))
        return float(self.segment_bounds[min(i, len(self.segment_bounds) - 1)])

    def project(self, pose: Pose2) -> float:
        """Progress ``s`` of the path point nearest to ``pose`` (position and yaw)."""
        if len(self.poses) == 1:
            return 0.0
        best, best_d = 0.0, math.inf
        for k in range(len(self._ds)):
            a, b = self._xy[k], self._xy[k + 1]
            ab = b - a
            L2 = float(ab @ ab)
            if L2 > 1e-12:
                u = float(np.clip((pose.xy - a) @ ab / L2, 0.0, 1.0))
            else:
                ya, yb = self._yaw[k], self._yaw[k + 1]
                span = yb - ya
                u = (
                    float(np.clip(wrap_angle(pose.yaw - ya) / span, 0.0, 1.0))
                    if abs(span) > 1e-12
                    else 0.0
                )
            p = a + u * ab
            yaw = self._yaw[k] + u * (self._yaw[k + 1] - self._yaw[k])
            dist = float(np.linalg.norm(pose.xy - p)) + ROTATION_RADIUS * abs(
                float(wrap_angle(pose.yaw - yaw))
            )
            if dist < best_d - 1e-12:
                best, best_d = float(self.s[k] + u * self._ds[k]), dist
        return best
