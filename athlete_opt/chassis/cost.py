"""The chassis primitive cost: terrain lookup tables, the vectorised kernel, elevation events."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.chassis.plan import N_LEGS
from athlete_opt.errors import InvalidInput
from athlete_opt.reach_limits import ReachLimits, positive
from athlete_opt.terrain import Terrain

__all__ = [
    "ChassisCostModel",
    "PlannerParams",
    "TerrainMaps",
    "event_shares",
    "face_cells",
    "n_samples",
    "primitive_kernel",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ChassisCostModel:
    """Weights and thresholds of the chassis primitive cost (see the module docstring).

    All penalties are in metres of foot travel. ``None`` fields are derived from the robot.

    The penalties are charged per length of foot track, so a straight run costs the same
    whatever the primitives it is cut into (short king moves or long knight moves): nothing but
    the terrain and the distance makes a plan turn or weave.

    Attributes:
        elevation_weight: weight of a foot's elevation change [m/m].
        event_penalty: per ``event_window`` of foot track that ends a steep sample pair [m]
            (a lift: a sharp ledge crossed head-on is about one window + the face).
        adjacent_penalty: per pair of adjacent feet whose elevation events fall in the same
            primitive, times the smaller of their shares [m]; default 0 (off). Lifting two
            neighbours together is hard to keep stable, but the move planner lifts one leg at
            a time, and a non-zero value makes a plan weave sideways to put adjacent feet
            that meet a straight face together (abreast of it) at different times, and makes
            the cost depend on how a run is cut into primitives.
        terrain_penalty: per metre of foot track in undesirable terrain [m/m] (the
            undesirable cells blurred by a one-cell Gaussian, read bilinearly).
        undesirable_slope: slope above which terrain is undesirable [rad].
        event_height: rise the wheel rolls over [m]; default half the wheel radius.
        event_window: horizontal span over which a rise counts [m]; default the wheel diameter.
        roll_slope: ramp rolled without an event [rad].
        merge_distance: events of one foot closer than this along its track are one event
            [m] (one lift carries the wheel over a rock); default four wheel radii.
        belly_margin: clearance kept below the chassis belly [m].
        wall_clearance: horizontal clearance [m] kept between a wheel's tyre and a face higher
            than the robot can climb (``ReachLimits.climb`` above the wheel's ground): the
            ground within ``wheel_radius + wall_clearance`` of a foot must not rise more than
            that (0 switches the check off).
    """

    elevation_weight: float = 1.0
    event_penalty: float = 10.0
    adjacent_penalty: float = 0.0
    terrain_penalty: float = 8.0
    undesirable_slope: float = math.radians(20.0)
    event_height: float | None = None
    event_window: float | None = None
    roll_slope: float = math.radians(25.0)
    merge_distance: float | None = None
    belly_margin: float = 0.10
    wall_clearance: float = 0.15

    def __post_init__(self) -> None:
        for name in (
            "elevation_weight",
            "event_penalty",
            "adjacent_penalty",
            "terrain_penalty",
            "belly_margin",
            "wall_clearance",
            "roll_slope",
        ):
            positive(getattr(self, name), f"ChassisCostModel.{name}", allow_zero=True)
        for name in ("event_height", "event_window", "merge_distance"):
            if getattr(self, name) is not None:
                positive(getattr(self, name), f"ChassisCostModel.{name}")
        s = positive(self.undesirable_slope, "ChassisCostModel.undesirable_slope")
        if s >= 0.5 * math.pi or self.roll_slope >= 0.5 * math.pi:
            raise InvalidInput("undesirable_slope and roll_slope must be < pi/2 rad")


def _disc_max(a: FloatArray, rc: float) -> FloatArray:
    """Max of ``a`` over a disc of ``rc`` samples around each sample (-inf outside the array).

    The max of 1-D max filters over the disc's rows.
    """
    from scipy.ndimage import maximum_filter1d

    k = int(math.floor(rc))
    out = np.full(a.shape, -np.inf)
    cache: dict[int, FloatArray] = {}
    nr = a.shape[0]
    for dy in range(-k, k + 1):
        w = int(math.floor(math.sqrt(max(rc * rc - dy * dy, 0.0))))
        if w not in cache:
            cache[w] = maximum_filter1d(a, size=2 * w + 1, axis=1, mode="constant", cval=-np.inf)
        m = cache[w]
        if dy >= 0:
            np.maximum(out[: nr - dy], m[dy:], out=out[: nr - dy])
        else:
            np.maximum(out[-dy:], m[: nr + dy], out=out[-dy:])
    return out


class TerrainMaps:
    """Per-terrain lookup tables: flat arrays over the terrain grid padded by ``pad`` cells.

    The padding (edge-replicated heights, flagged off-map) lets every foot sample of a chassis
    whose centre is on the map be looked up without bounds checks. ``tall`` holds, per cell,
    how far the ground within ``wall_radius`` [m] rises above the cell's own (lowest) ground.
    ``events = (event_height, event_window, tan_roll)`` marks the face cells
    (:func:`face_cells`, flag bit 2); None marks none.
    """

    def __init__(
        self,
        terrain: Terrain,
        delta: float,
        chassis_radius: float,
        undesirable_slope: float,
        reach: float,
        wall_radius: float = 0.0,
        events: tuple[float, float, float] | None = None,
    ) -> None:
        from scipy.ndimage import maximum_filter, minimum_filter

        z = np.asarray(terrain.elevation, dtype=float)
        known = np.asarray(terrain.known, dtype=bool)
        res = terrain.resolution
        self.terrain = terrain
        pad = int(math.ceil(reach / res)) + 3
        self.pad = pad
        rows, cols = z.shape
        self.rows, self.cols = rows + 2 * pad, cols + 2 * pad
        self.res = res
        self.inv = 1.0 / res
        # world position of padded cell [0, 0]
        self.ox = terrain.origin[0] - pad * res
        self.oy = terrain.origin[1] - pad * res
        zp = np.pad(z, pad, mode="edge").ravel()
        self.z = zp
        # the four bilinear corners of every cell, packed for one gather per sample
        nc = self.cols
        self.z4 = np.stack(
            [zp, np.roll(zp, -1), np.roll(zp, -nc), np.roll(zp, -nc - 1)], axis=1
        ).copy()
        kp = np.pad(known, pad, mode="constant", constant_values=False)
        # off-map: the padding and the map's outermost ring (so an "on" nearest cell implies a
        # point inside the map's cell-centre rectangle)
        off = np.ones((self.rows, self.cols), dtype=bool)
        off[pad + 1 : pad + rows - 1, pad + 1 : pad + cols - 1] = False
        self.off = off.ravel()
        e = int(math.floor(1.5 + delta / res + 1e-9))
        self.envelope_cells = e
        zhi = np.where(kp, np.pad(np.where(known, z, 0.0), pad, mode="edge"), -np.inf)
        zlo = np.where(kp, zhi, np.inf)
        self.env_hi = maximum_filter(zhi, size=2 * e + 1, mode="nearest").ravel()
        self.env_lo = minimum_filter(zlo, size=2 * e + 1, mode="nearest").ravel()
        self.env = np.stack([self.env_hi, self.env_lo], axis=1).copy()
        # belly: the highest ground under the chassis disc
        self.belly_radius = chassis_radius + 0.5 * delta + res * (math.sqrt(2.0) + math.sqrt(0.5))
        self.belly = _disc_max(zhi, self.belly_radius / res).ravel()
        # walls: how far the ground within wall_radius of a foot rises above the foot's own
        # ground (a wheel beside a face it cannot climb strikes it with its tyre or fork)
        self.wall_radius = wall_radius
        if wall_radius > 0:
            tall = _disc_max(zhi, wall_radius / res + 0.5) - np.where(kp, zlo, np.inf)
            self.tall = np.where(np.isfinite(tall), tall, -np.inf).ravel()
        else:
            self.tall = np.full(zhi.size, -np.inf)
        with np.errstate(invalid="ignore"):
            slope = terrain.slope_grid()
            und = ~known | np.asarray(terrain.slippery, dtype=bool) | ~(slope <= undesirable_slope)
        self.undesirable = np.pad(und, pad, mode="constant", constant_values=True).ravel()
        # the penalty's field: the undesirable cells blurred by a one-cell Gaussian (mass kept),
        # read bilinearly, so that the length a track spends in a band of them (a sharp edge's
        # face, rasterised as a staircase when the edge is at an angle to the grid) does not
        # jump from one parallel track to the next (0.1-0.25 m per crossing read at the
        # nearest cells, 0.16-0.18 m blurred, for a step at 30 or 60 deg to the grid)
        from scipy.ndimage import gaussian_filter

        soft = gaussian_filter(und.astype(float), 1.0, mode="nearest", truncate=3.0)
        soft[soft < 1e-9] = 0.0
        sp = np.pad(soft, pad, mode="constant", constant_values=1.0).ravel()
        self.u4 = np.stack(
            [sp, np.roll(sp, -1), np.roll(sp, -nc), np.roll(sp, -nc - 1)], axis=1
        ).copy()
        # faces the wheel cannot roll over (a terrain property: any direction, any phase)
        if events is not None:
            fc = face_cells(np.where(known, z, np.nan), res, *events)
        else:
            fc = np.zeros(z.shape, dtype=bool)
        self.face = np.pad(fc, pad, mode="constant", constant_values=False).ravel()
        # bit 0: off the map, bit 1: undesirable, bit 2: face
        self.flags = (
            self.off.astype(np.uint8)
            | (self.undesirable.astype(np.uint8) << 1)
            | (self.face.astype(np.uint8) << 2)
        ).copy()

    def _bilinear(
        self, table: FloatArray, px: FloatArray, py: FloatArray
    ) -> tuple[FloatArray, NDArray[np.intp]]:
        """Bilinear values of a packed corner table at points, and their nearest cells."""
        fc = (px - self.ox) * self.inv
        fr = (py - self.oy) * self.inv
        c0 = fc.astype(np.int32)
        r0 = fr.astype(np.int32)
        tx = fc - c0
        ty = fr - r0
        i00 = r0 * self.cols + c0
        q = np.moveaxis(np.take(table, i00, axis=0), -1, 0)
        bottom = q[0] + tx * (q[1] - q[0])
        top = q[2] + tx * (q[3] - q[2])
        return bottom + ty * (top - bottom), i00 + (tx >= 0.5) + self.cols * (ty >= 0.5)

    def lookup(self, px: FloatArray, py: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
        """Bilinear heights (as :meth:`Terrain.height_at`) and nearest padded cell of points."""
        return self._bilinear(self.z4, px, py)

    def undesirability(self, px: FloatArray, py: FloatArray) -> FloatArray:
        """Bilinear undesirability in [0, 1] of points (the blurred undesirable cells)."""
        return self._bilinear(self.u4, px, py)[0]

    def nearest(self, px: FloatArray, py: FloatArray) -> NDArray[np.intp]:
        """Nearest padded cell (flat index) of points."""
        c = np.rint((px - self.ox) * self.inv).astype(np.intp)
        r = np.rint((py - self.oy) * self.inv).astype(np.intp)
        return r * self.cols + c


@dataclass(frozen=True)
class PlannerParams:
    """Resolved numbers of a planner."""

    foot_radius: float
    hip_height: float
    chassis_radius: float
    chassis_half_thickness: float
    wheel_radius: float
    limits: ReachLimits
    belly_limit: float
    event_height: float
    event_window: float
    merge_distance: float
    tan_roll: float
    cost: ChassisCostModel
    wall_height: float = math.inf
    wall_radius: float = 0.0


def primitive_kernel(
    maps: TerrainMaps,
    prm: PlannerParams,
    px: FloatArray,
    py: FloatArray,
    cx: FloatArray,
    cy: FloatArray,
    length: float,
    n_ext: int,
    full: bool = False,
) -> dict[str, Any]:
    """Cost and feasibility of ``N`` primitives from their sampled tracks.

    Args:
        maps: the terrain's lookup tables.
        prm: the planner's numbers.
        px, py: ``(6, n_ext + Q + n_ext, N)`` foot samples [m], evenly spaced: ``n_ext``
            samples of each track's backward extension, ``Q >= 2`` samples from the
            primitive's start to its end, ``n_ext`` of its forward extension (the extensions
            serve the elevation events only).
        cx, cy: ``(Q, N)`` chassis centre samples [m].
        length: distance travelled by each foot [m] (the same for all six).
        n_ext: number of extension samples.
        full: also return per-foot arrays ``(6, N)`` for reports.

    Returns:
        ``{"cost": (N,), "feasible": (N,)}`` (+ details when ``full``).
    """
    h_all, near_all = maps.lookup(px, py)
    total = h_all.shape[1]
    h = h_all[:, n_ext : total - n_ext]
    near = near_all[:, n_ext : total - n_ext]
    q = h.shape[1]
    delta = length / (q - 1)
    cnear = maps.nearest(cx, cy)
    flags_all = np.take(maps.flags, near_all)
    flags = flags_all[:, n_ext : total - n_ext]
    off = (flags & 1).any(axis=(0, 1)) | np.take(maps.off, cnear).any(axis=0)
    # elevation change (total variation; unknown samples contribute nothing)
    tv = np.fmax(np.abs(h[:, 1:] - h[:, :-1]), 0.0).sum(axis=1)  # (6, N)
    if delta > 0:
        shares = event_shares(h_all, (flags_all & 4).astype(bool), n_ext, delta, prm.tan_roll)
    else:
        shares = np.zeros(tv.shape)
    steep = shares > 1e-9  # (6, N)
    n_onset = shares.sum(axis=0)
    adj = (steep & np.roll(steep, -1, axis=0)).sum(axis=0)
    adj_share = np.minimum(shares, np.roll(shares, -1, axis=0)).sum(axis=0)
    und_q = (flags[:, 1:] & 2).astype(bool)  # (6, Q - 1, N)
    und = und_q.any(axis=1)
    # [m] of foot track in undesirable terrain (blurred: see TerrainMaps)
    own = slice(n_ext + 1, total - n_ext)
    und_len = maps.undesirability(px[:, own], py[:, own]).sum(axis=(0, 1)) * delta
    # constraints on each foot's envelope over the whole primitive
    env = np.take(maps.env, near, axis=0)  # (6, Q, N, 2)
    hi = env[..., 0].max(axis=1)  # (6, N)
    lo = env[..., 1].min(axis=1)
    kf = hi > -np.inf
    cnt = kf.sum(axis=0)
    cnt1 = np.maximum(cnt, 1)
    hi0 = np.where(kf, hi, 0.0)
    lo0 = np.where(kf, lo, 0.0)
    s_lo = lo0.sum(axis=0)
    s_hi = hi0.sum(axis=0)
    lim = prm.limits
    up = hi0 - (s_lo - lo0 + hi0) / cnt1
    dn = lo0 - (s_hi - hi0 + lo0) / cnt1
    reach_ok = (~kf | ((up <= lim.rise) & (dn >= lim.drop))).all(axis=0)
    spread = np.where(kf, hi, -np.inf).max(axis=0) - np.where(kf, lo, np.inf).min(axis=0)
    spread_ok = ~np.greater(spread, lim.spread)
    need = np.take(maps.belly, cnear).max(axis=0) - s_lo / cnt1
    belly_ok = ~(np.greater(need, prm.belly_limit) & (cnt > 0))
    # no wheel beside a face the robot cannot climb (a wall): it would strike it
    wall_ok = ~np.greater(np.take(maps.tall, near).max(axis=1), prm.wall_height).any(axis=0)
    feasible = ~off & reach_ok & spread_ok & belly_ok & wall_ok
    cm = prm.cost
    c_events = cm.event_penalty * n_onset
    c_adjacent = cm.adjacent_penalty * adj_share
    c_terrain = cm.terrain_penalty * und_len
    cost = N_LEGS * length + cm.elevation_weight * tv.sum(axis=0)
    cost = cost + c_events + c_adjacent + c_terrain
    cost = np.where(feasible, cost, np.inf)
    out: dict[str, Any] = {"cost": cost, "feasible": feasible}
    if full:
        out.update(
            h=h,
            tv=tv,
            c_events=c_events,
            c_adjacent=c_adjacent,
            c_terrain=c_terrain,
            steep=steep,
            und=und,
            adj=adj,
            on=~off,
            reach_ok=reach_ok,
            spread_ok=spread_ok,
            belly_ok=belly_ok,
            wall_ok=wall_ok,
        )
    return out


def face_cells(
    z: FloatArray, res: float, height: float, window: float, tan_roll: float
) -> NDArray[np.bool_]:
    """Cells on a face the wheel cannot roll over: a property of the terrain, not of a track.

    Two cells at most ``window`` [m] apart (along 16 directions: the axes, the diagonals and
    the knight directions, every multiple that fits in the window) whose heights differ by more
    than ``height + gap tan_roll`` mark every cell on the segment between them. A track
    crosses such a face whatever its direction and however its samples fall on the grid; the
    track decides only how much of the face's rise it holds (:func:`event_shares`).

    Args:
        z: heights ``(rows, cols)`` [m] (NaN: unknown, no pair).
        res: cell side [m].
        height: the event height [m] (a rise the wheel rolls over).
        window: the largest gap between the two cells [m].
        tan_roll: the slope rolled without an event.

    Returns:
        ``(rows, cols)`` booleans.
    """
    rows, cols = z.shape
    face = np.zeros(z.shape, dtype=bool)
    for ex, ey in ((1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2)):
        le = math.hypot(ex, ey) * res
        for k in range(1, max(1, int(math.floor(window / le + 1e-9))) + 1):
            dx, dy = k * ex, k * ey
            r0, r1 = max(0, -dy), rows - max(0, dy)
            c0, c1 = max(0, -dx), cols - max(0, dx)
            if r1 <= r0 or c1 <= c0:
                continue
            d = np.abs(z[r0 + dy : r1 + dy, c0 + dx : c1 + dx] - z[r0:r1, c0:c1])
            pair = np.greater(d, height + k * le * tan_roll)  # NaN -> False
            if not pair.any():
                continue
            m = max(abs(dx), abs(dy))
            for q in range(m + 1):
                ox, oy = round(q * dx / m), round(q * dy / m)
                face[r0 + oy : r1 + oy, c0 + ox : c1 + ox] |= pair
    return face


def event_shares(
    h_all: FloatArray, face_all: NDArray[np.bool_], n_ext: int, delta: float, tan_roll: float
) -> FloatArray:
    """The share of elevation events each primitive's own track holds, per foot: ``(6, N)``.

    A face is a run of intervals of the track with an end on a face cell (:func:`face_cells`,
    ``face_all`` per sample), at least one of them steeper than ``roll_slope``. Each face
    counts as one event, shared between the primitives that cross it in proportion to the rise
    ``sum |dh|`` of the face each one holds (every interval of the run, steep or not: a track
    cannot climb part of a face unseen by turning along it); the face is seen on the
    primitive's track extended by ``n_ext`` samples on either side.

    So a straight run pays exactly one event per face however it is cut into primitives
    (short king moves or long knight moves, a face across a boundary or not), a face costs the
    same whatever the direction it is crossed in (whether a place is a face is what the
    terrain says, not the track), and a turn cannot hide a face: the two primitives' shares
    add up to one whenever the track beyond each of them climbs the rest of the face (a
    ledge), whatever the directions.
    """
    total, n_all = h_all.shape[1], h_all.shape[2]
    out = np.zeros((h_all.shape[0], n_all))
    dz = np.nan_to_num(np.diff(h_all, axis=1), nan=0.0)  # (6, T - 1, N) signed
    dh = np.abs(dz)
    covered = face_all[:, 1:] | face_all[:, :-1]
    steep = covered & (dh > delta * tan_roll)
    cols = np.flatnonzero(steep.any(axis=(0, 1)))
    if cols.size == 0:
        return out
    h_all = h_all[..., cols]  # only the primitives with a steep interval go on
    dz = dz[..., cols]
    dh = dh[..., cols]
    steep = steep[..., cols]
    face = covered[..., cols]
    w = np.where(face, dh, 0.0)
    m = w.shape[1]
    k = np.arange(m)[None, :, None]
    # a face is one climb or one descent: a run of face intervals splits where the track's
    # height turns (the last non-zero sign of dh changes), so a trench is a descent and a
    # climb however close its two faces are, and each part's rise lies within one face
    turn = _turns(face, dz)
    no = np.zeros_like(face[:, :1])
    first = face & (turn | ~np.concatenate([no, face[:, :-1]], axis=1))
    last = face & ~(
        np.concatenate([face[:, 1:], no], axis=1) & ~np.concatenate([turn[:, 1:], no], axis=1)
    )
    own = slice(n_ext, total - 1 - n_ext)
    lo = np.maximum.accumulate(np.where(first, k, 0), axis=1)[:, own]
    hi = np.minimum.accumulate(np.where(last, k, m - 1)[:, ::-1], axis=1)[:, ::-1][:, own]
    # the runs' ends, looked up for the primitive's own intervals only: flat indices into
    # (6, m + 1, N') arrays of prefix sums and heights
    nc = w.shape[2]
    base = (np.arange(w.shape[0])[:, None, None] * (m + 1)) * nc + np.arange(nc)[None, None, :]
    i_lo = (base + lo * nc).ravel()
    i_hi = (base + (hi + 1) * nc).ravel()
    shape = lo.shape
    cs = np.concatenate([np.zeros_like(w[:, :1]), np.cumsum(w, axis=1)], axis=1).ravel()
    c_st = np.concatenate([np.zeros_like(w[:, :1]), np.cumsum(steep, axis=1)], axis=1).ravel()
    has_steep = (c_st.take(i_hi) - c_st.take(i_lo)).reshape(shape) > 0
    run = (cs.take(i_hi) - cs.take(i_lo)).reshape(shape)
    # a face's size: its net height, or half its total rise (a narrow rock: up, then down)
    hz = np.nan_to_num(h_all, nan=0.0).ravel()
    net = np.abs(hz.take(i_hi) - hz.take(i_lo)).reshape(shape)
    run = np.maximum(net, 0.5 * run)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(face[:, own] & has_steep, w[:, own] / run, 0.0)
    out[:, cols] = share.sum(axis=1)
    return out


def _turns(face: NDArray[np.bool_], dz: FloatArray) -> NDArray[np.bool_]:
    """Face intervals ``(6, M, N)`` where the track's height turns.

    An interval turns where its ``dz`` has the other sign than the last face interval before
    it on the same track that rises or falls (flat intervals carry the sign on).
    """
    up = face & (dz > 1e-9)
    turn = np.zeros(face.shape, dtype=bool)
    leg, m, n = np.nonzero(up | (face & (dz < -1e-9)))  # few: the faces' rising intervals
    if leg.size < 2:
        return turn
    order = np.argsort((leg * face.shape[2] + n) * face.shape[1] + m, kind="stable")
    leg, m, n = leg[order], m[order], n[order]  # track by track, along each track
    rises = up[leg, m, n]
    t = (leg[1:] == leg[:-1]) & (n[1:] == n[:-1]) & (rises[1:] != rises[:-1])
    turn[leg[1:][t], m[1:][t], n[1:][t]] = True
    return turn


def n_samples(length: float, delta: float, window: float) -> tuple[int, int]:
    """Intervals ``n`` along a track of ``length`` and extension samples ``n_ext`` (each end)."""
    n = max(1, math.ceil(length / delta - 1e-9))
    step = length / n
    n_lag = max(1, int(math.floor(window / step + 1e-9))) if step > 0 else 1
    return n, n_lag
