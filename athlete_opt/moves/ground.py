"""What the terrain lets a wheel do: roll on, be put down, and how high the belly must ride.

World frame: x forward, y left, z up [m]. Terrain queries go through
:meth:`~athlete_opt.terrain.Terrain.height_at` / ``slope_at`` / ``slippery_at``; unknown or
off-map ground is never acceptable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from athlete_opt.geometry import Pose2
from athlete_opt.robot import AthleteModel
from athlete_opt.terrain import Terrain

__all__ = ["GroundModel"]

#: Samples ahead of a rolling wheel, in wheel radii.
_AHEAD = np.array([0.0, 0.5, 1.0])
#: Gap [m] a rolling wheel keeps from a rise it cannot roll over (its front and its corners,
#: from the wheel's rim and side), so that it can then be lifted straight up without touching
#: the face: a wheel stopped one radius from an edge at an angle touches it with a corner.
APPROACH_GAP = 0.03


class GroundModel:
    """Rolling and put-down tests for the wheels, and the chassis' belly floor.

    Args:
        robot: the robot model (wheel radius, chassis collision disc).
        terrain: the terrain.
        max_step: highest rise or drop [m] a rolling wheel passes.
        max_slope: steepest terrain [rad] a wheel rolls on or a foot stands on (a face no
            higher than ``max_step`` is rolled over whatever its slope).
        belly_clearance: clearance [m] kept between the chassis and the terrain under it.
    """

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain,
        max_step: float,
        max_slope: float,
        belly_clearance: float,
    ) -> None:
        self.terrain = terrain
        self.r_wheel = float(robot.leg.wheel_radius)
        self.max_step = float(max_step)
        self.max_slope = float(max_slope)
        self.belly_clearance = float(belly_clearance)
        ring = [
            (rad * math.cos(a), rad * math.sin(a))
            for rad in (0.0, 0.6, 1.15)
            for a in np.linspace(
                0, 2 * math.pi, 1 if rad == 0 else int(8 * rad) + 4, endpoint=False
            )
        ]
        self._belly_pattern = np.array(ring)
        self._half_thickness = 0.175
        self.wheel_half_width = 0.1
        for go in robot.collision_model.geometryObjects:
            if go.name.startswith("chassis"):
                self._half_thickness = float(go.geometry.halfLength)
                self._belly_pattern *= float(go.geometry.radius) / 1.15
            elif go.name.startswith("leg0_wheel"):
                self.wheel_half_width = float(getattr(go.geometry, "halfLength", 0.1))

    def heights(self, xy: np.ndarray) -> np.ndarray:
        """Terrain height [m] at ``(n, 2)`` points, NaN off the map or unknown."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        # one query: height_at is NaN off the map (the same values as querying the points on
        # it); the roll makes several of these a roll increment
        return np.asarray(self.terrain.height_at(xy, outside="nan"), dtype=float)

    def acceptable(
        self, xy: np.ndarray, steep_ok: bool = False, z: np.ndarray | None = None
    ) -> np.ndarray:
        """Per point ``(n, 2)``: known, on the map, not slippery, not steeper than max_slope.

        ``steep_ok``: the slope is not checked (the face of a step a wheel rolls over).
        ``z``: the points' heights from :meth:`heights` when the caller has them already
        (the same values a query here would give; saves it).
        """
        t = self.terrain
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        ok = np.asarray(t.contains(xy), dtype=bool)
        if not ok.any():
            return ok
        if z is None:
            z_ok = np.asarray(t.height_at(xy[ok], outside="nan"), dtype=float)
        else:
            z_ok = np.asarray(z, dtype=float).reshape(-1)[ok]
        good = np.isfinite(z_ok)
        good &= ~np.asarray(t.slippery_at(xy[ok]), dtype=bool)
        if not steep_ok:
            slope = np.asarray(t.slope_at(xy[ok], outside="nan"), dtype=float)
            good &= np.nan_to_num(slope, nan=np.inf) <= self.max_slope
        ok[ok] = good
        return ok

    def samples(
        self, xy: np.ndarray, dirs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The terrain a wheel at ``xy`` ``(n, 2)`` rolling along unit ``dirs`` ``(n, 2)`` meets.

        One height query for all the points: ``ok`` ``(n, 3)`` (:meth:`acceptable` over one
        wheel radius ahead), ``z`` ``(n, 3)`` their heights [m] and ``zf`` ``(n, 3)`` the
        heights [m] at the wheel's front edge and corners, ``APPROACH_GAP`` ahead (NaN off
        the map or unknown). :meth:`why_blocked` turns them into reasons.
        """
        n = xy.shape[0]
        f = _AHEAD[None, :, None] * self.r_wheel
        pts = (xy[:, None, :] + f * dirs[:, None, :]).reshape(-1, 2)
        # the wheel's front edge and corners, APPROACH_GAP ahead: a rise there it must not meet
        side = np.column_stack([-dirs[:, 1], dirs[:, 0]])
        reach = self.r_wheel + APPROACH_GAP
        w = self.wheel_half_width
        front = np.stack([xy + reach * dirs + o * side for o in (-w, 0.0, w)], axis=1).reshape(
            -1, 2
        )
        z_all = self.heights(np.concatenate([pts, front]))
        z, zf = z_all[: len(pts)], z_all[len(pts) :]
        ok = self.acceptable(pts, z=z).reshape(n, -1)
        return ok, z.reshape(n, -1), zf.reshape(n, -1)

    def why_blocked(
        self, ok: np.ndarray, z: np.ndarray, zf: np.ndarray, z_ref: np.ndarray
    ) -> list[str]:
        """Why each wheel with :meth:`samples` ``ok, z, zf`` and ground height ``z_ref`` stops.

        '' for a wheel that rolls on; else the rise or drop [m] ahead it cannot pass, or the
        unacceptable terrain.
        """
        z_ref = np.asarray(z_ref, dtype=float)
        known, known_f = np.isfinite(z), np.isfinite(zf)
        has, has_f = known.any(axis=1), known_f.any(axis=1)
        top = np.where(known, z, -np.inf).max(axis=1)
        low = np.where(known, z, np.inf).min(axis=1)
        top_f = np.where(known_f, zf, -np.inf).max(axis=1)
        rise = np.where(has, top - z_ref, 0.0)
        rise = np.where(has_f, np.maximum(rise, top_f - z_ref), rise)
        drop = np.where(has, z_ref - low, 0.0)
        fine = ok.all(axis=1)
        out = []
        for k in range(len(z_ref)):
            if rise[k] > self.max_step:
                out.append(f"a {float(rise[k]):.2f} m rise")
            elif drop[k] > self.max_step:
                out.append(f"a {float(drop[k]):.2f} m drop")
            elif not fine[k]:
                out.append("unacceptable terrain (unknown, slippery or steep)")
            else:
                out.append("")
        return out

    def blocked(self, xy: np.ndarray, z_ref: np.ndarray, dirs: np.ndarray) -> list[str]:
        """Why each wheel in contact at ``xy`` ``(n, 2)`` cannot roll on ('' if it can).

        ``z_ref`` is each wheel's ground height, ``dirs`` ``(n, 2)`` its unit motion; the
        terrain is sampled over one wheel radius ahead (:meth:`samples`).
        """
        return self.why_blocked(*self.samples(xy, dirs), z_ref)

    def wheel_blocked(self, xy: np.ndarray, z_ref: float, direction: np.ndarray) -> str:
        """Why one wheel in contact at ``xy`` cannot roll on along ``direction``, or ''."""
        return self.blocked(xy[None], np.array([z_ref]), np.asarray(direction)[None])[0]

    def put_down_height(self, xy: np.ndarray, direction: np.ndarray) -> float | None:
        """Ground height where a lifted wheel may be put down and roll on, or None."""
        z = self.put_down_heights(np.asarray(xy)[None], np.asarray(direction)[None])[0]
        return None if math.isnan(z) else float(z)

    def put_down_heights(self, xy: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """:meth:`put_down_height` [m] of wheels at ``xy`` ``(n, 2)`` along ``dirs``; NaN: None.

        The ground one wheel radius either side must be acceptable and vary by at most
        ``max_step``; one terrain query for all of them.
        """
        fs = (-1.0, -0.5, 0.0, 0.5, 1.0)
        span = np.stack([xy + f * self.r_wheel * dirs for f in fs], axis=1)  # (n, 5, 2)
        pts = span.reshape(-1, 2)
        z = self.heights(pts)
        ok = self.acceptable(pts, z=z).reshape(-1, len(fs)).all(axis=1)
        z = z.reshape(-1, len(fs))
        out = np.full(len(z), np.nan)
        if ok.any():
            flat = (np.max(z[ok], axis=1) - np.min(z[ok], axis=1)) <= self.max_step
            out[np.flatnonzero(ok)[flat]] = z[ok][flat, 2]  # the wheel's own point
        return out

    def belly_floor(self, pose: Pose2) -> float:
        """Lowest hip-plane height [m] keeping the belly ``belly_clearance`` above the ground.

        The terrain is sampled over the chassis disc at ``pose``; unknown cells are
        ignored.
        """
        return float(self.belly_floors([pose])[0])

    def belly_floors(self, poses: Sequence[Pose2]) -> np.ndarray:
        """:meth:`belly_floor` [m] at each of ``poses``, in one terrain query."""
        m = len(self._belly_pattern)
        pts = np.concatenate([p.transform(self._belly_pattern) for p in poses])
        z = self.heights(pts).reshape(len(poses), m)
        known = np.isfinite(z).any(axis=1)
        out = np.full(len(poses), -math.inf)
        if known.any():
            top = np.nanmax(z[known], axis=1)
            out[known] = top + self._half_thickness + self.belly_clearance
        return out
