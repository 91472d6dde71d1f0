"""A* over the chassis lattice: lazy tiles of primitive costs, yaw classes, the path."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from athlete_opt.chassis.cost import PlannerParams, TerrainMaps, n_samples, primitive_kernel
from athlete_opt.chassis.goals import lattice_heading
from athlete_opt.geometry import Pose2
from athlete_opt.search import Budget, astar_lazy
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["KING", "KNIGHT", "TILE", "LatticeSearch", "LatticeSpec"]

TILE_SHIFT = 3
TILE = 1 << TILE_SHIFT  # lattice states per tile side (primitive costs are computed per tile)
KING = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))
KNIGHT = ((2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1))


@dataclass(frozen=True)
class LatticeSpec:
    """What one lattice search needs of its planner (built by the planner for each call).

    Attributes:
        step: lattice spacing [m].
        n_yaw: yaw classes in a full turn (a multiple of 6).
        directions: translation primitives, 8 (king moves) or 16 (plus knight moves).
        margin: search-box margin around the start and goal regions [m].
        prm: the planner's parameters (foot radius, event window, costs).
        hex0: (6, 2) nominal foot offsets in the chassis frame [m].
        delta: spacing of the track samples on this terrain [m].
    """

    step: float
    n_yaw: int
    directions: int
    margin: float
    prm: PlannerParams
    hex0: np.ndarray
    delta: float


class LatticeSearch:
    """One A* search over the lattice anchored at ``start`` (lazy primitive tiles)."""

    def __init__(
        self,
        spec: LatticeSpec,
        maps: TerrainMaps,
        start: Pose2,
        goal: Any,
        terrain: Terrain,
        allow_rotation: bool,
        budget: int,
        time_limit: float | None,
        t0: float,
    ) -> None:
        self.spec = spec
        self.maps = maps
        self.start = start
        self.goal = goal
        self.allow_rotation = allow_rotation
        self.budget = budget
        self.deadline = math.inf if time_limit is None else t0 + time_limit
        self.tile_time = 0.0
        self.n_tiles = 0
        s = spec.step
        self.s = s
        n_yaw = spec.n_yaw
        self.n_cls = n_yaw // 6
        self.symmetric = bool(goal.yaw_free or goal.symmetric)
        self.n_states = self.n_cls if self.symmetric else n_yaw
        self.dth = 2.0 * math.pi / n_yaw
        # the lattice's axes: u along the heading to the goal, v to its left
        phi = lattice_heading(start, goal)
        self.heading = phi
        cph, sph = math.cos(phi), math.sin(phi)
        self.cph, self.sph = cph, sph
        # search box (lattice frame): start and goal region plus the margin
        xmin, xmax, ymin, ymax = terrain.bounds
        inr = spec.prm.foot_radius * math.cos(math.pi / 6.0) * (1 - 1e-9)
        self.inset = (xmin + inr, xmax - inr, ymin + inr, ymax - inr)
        gx0, gx1, gy0, gy1 = goal.bbox()
        m = spec.margin
        gxs = np.array([gx0, gx1, gx0, gx1, xmin + inr, xmax - inr, xmin + inr, xmax - inr])
        gys = np.array([gy0, gy0, gy1, gy1, ymin + inr, ymin + inr, ymax - inr, ymax - inr])
        gu = cph * (gxs - start.x) + sph * (gys - start.y)
        gv = -sph * (gxs - start.x) + cph * (gys - start.y)
        bu0 = max(float(gu[4:].min()), min(0.0, float(gu[:4].min())) - m)
        bu1 = min(float(gu[4:].max()), max(0.0, float(gu[:4].max())) + m)
        bv0 = max(float(gv[4:].min()), min(0.0, float(gv[:4].min())) - m)
        bv1 = min(float(gv[4:].max()), max(0.0, float(gv[:4].max())) + m)
        i0 = math.ceil(bu0 / s - 1e-9)
        i1 = math.floor(bu1 / s + 1e-9)
        j0 = math.ceil(bv0 / s - 1e-9)
        j1 = math.floor(bv1 / s + 1e-9)
        i0, j0 = min(i0, 0), min(j0, 0)
        i1, j1 = max(i1, 0), max(j1, 0)
        self.ni, self.nj = i1 - i0 + 1, j1 - j0 + 1
        self.i_start, self.j_start = -i0, -j0
        self.nij = self.ni * self.nj
        uu, vv = np.meshgrid(
            (np.arange(self.ni) - self.i_start) * s, (np.arange(self.nj) - self.j_start) * s
        )
        gxx = start.x + cph * uu - sph * vv  # (nj, ni) world centres of the lattice states
        gyy = start.y + sph * uu + cph * vv
        self.gxx, self.gyy = gxx, gyy
        # states whose feet are on the map (the others are never entered)
        self.inside = (
            (gxx >= self.inset[0] - 1e-9)
            & (gxx <= self.inset[1] + 1e-9)
            & (gyy >= self.inset[2] - 1e-9)
            & (gyy <= self.inset[3] + 1e-9)
        )
        self.inside[self.j_start, self.i_start] = True
        self.h = (6.0 * goal.distance_xy(gxx, gyy)).ravel().tolist()
        goal_xy = (goal.contains_xy(gxx, gyy) & self.inside).ravel()
        yaws = start.yaw + np.arange(self.n_states) * self.dth
        self.goal_yaw = [bool(v) for v in goal.accepts_yaw(yaws)]
        self.goal_xy = bytearray(goal_xy.astype(np.uint8).tobytes())
        self.empty_goal = not goal_xy.any() or not any(self.goal_yaw)
        # primitives: translations (a, b) and rotations
        moves = list(KING) + (list(KNIGHT) if spec.directions == 16 else [])
        self.moves = moves
        self.n_trans = len(moves)
        self.n_prim = self.n_trans + 2
        self.toff = [a + b * self.ni for a, b in moves]
        self.nti = -(-self.ni // TILE)
        self.ntj = -(-self.nj // TILE)
        self.tiles: list[Any] = [None] * (self.nti * self.ntj)
        groups: dict[int, list[int]] = {}
        for k, (a, b) in enumerate(moves):
            groups.setdefault(a * a + b * b, []).append(k)
        self.groups = sorted(groups.items())
        # nominal foot offsets per yaw class
        ang0 = np.arctan2(spec.hex0[:, 1], spec.hex0[:, 0])
        self.ang = start.yaw + np.arange(self.n_cls)[:, None] * self.dth + ang0[None, :]  # (cls, 6)
        self.delta = spec.delta
        self.best: tuple[float, float, int] | None = None
        self.parent: dict[int, int] = {}
        self.turn: dict[int, int] = {}

    # ---- tiles of primitive costs
    def _tile(self, ti: int, tj: int, kc: int) -> list[list[float]]:
        """Costs of the primitives out of the states of one tile at yaw class ``kc``."""
        t0 = time.perf_counter()
        prm = self.spec.prm
        i_lo, i_hi = ti * TILE, min(self.ni, (ti + 1) * TILE)
        j_lo, j_hi = tj * TILE, min(self.nj, (tj + 1) * TILE)
        ii = np.arange(i_lo, i_hi)
        jj = np.arange(j_lo, j_hi)
        nti, ntj = len(ii), len(jj)
        x_lo, x_hi, y_lo, y_hi = self.inset
        # states off the map are clipped onto it for the lookups, then never entered
        cx0 = np.clip(self.gxx[j_lo:j_hi, i_lo:i_hi], x_lo, x_hi)
        cy0 = np.clip(self.gyy[j_lo:j_hi, i_lo:i_hi], y_lo, y_hi)
        inside = self.inside[j_lo:j_hi, i_lo:i_hi]
        rf = prm.foot_radius
        ang = self.ang[kc]  # (6,)
        costs = np.full((ntj, nti, self.n_prim), np.inf)
        s = self.s
        window = prm.event_window
        cos_a = rf * np.cos(ang)[:, None, None, None, None]  # (6, 1, 1, 1, 1)
        sin_a = rf * np.sin(ang)[:, None, None, None, None]
        for l2, ks in self.groups:
            length = s * math.sqrt(l2)
            n, n_ext = n_samples(length, self.delta, window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            m = np.array([self.moves[k] for k in ks], dtype=float) * s  # (G, 2) lattice frame
            d = np.column_stack(
                [self.cph * m[:, 0] - self.sph * m[:, 1], self.sph * m[:, 0] + self.cph * m[:, 1]]
            )  # world frame
            ng = len(ks)
            # (6, Q, G, tj, ti) -> (6, Q, N)
            stx = tq[:, None] * d[None, :, 0]  # (Q, G)
            sty = tq[:, None] * d[None, :, 1]
            px = (cos_a + stx[None, :, :, None, None]) + cx0[None, None, None]
            py = (sin_a + sty[None, :, :, None, None]) + cy0[None, None, None]
            ccx = stx[n_ext : n_ext + n + 1, :, None, None] + cx0[None, None]
            ccy = sty[n_ext : n_ext + n + 1, :, None, None] + cy0[None, None]
            c = self._swept_cost(prm, px, py, ccx, ccy, length, n, n_ext, (ng, ntj, nti))
            for g, k in enumerate(ks):
                a, b = self.moves[k]
                ia, jb = ii + a, jj + b
                bad_i = (ia < 0) | (ia >= self.ni)
                bad_j = (jb < 0) | (jb >= self.nj)
                bad = bad_i[None, :] | bad_j[:, None] | ~inside
                dest = self.inside[np.clip(jb, 0, self.nj - 1)][:, np.clip(ia, 0, self.ni - 1)]
                costs[..., k] = np.where(bad | ~dest, np.inf, c[g])
        if self.allow_rotation:
            length = rf * self.dth
            n, n_ext = n_samples(length, self.delta, window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            sgn = np.array([1.0, -1.0])
            a = ang[:, None, None] + self.dth * tq[None, :, None] * sgn[None, None, :]  # (6, Q, 2)
            px = (rf * np.cos(a))[..., None, None] + cx0[None, None, None]  # (6, Q, 2, tj, ti)
            py = (rf * np.sin(a))[..., None, None] + cy0[None, None, None]
            ccx = np.broadcast_to(cx0, (n + 1, 2, ntj, nti))
            ccy = np.broadcast_to(cy0, (n + 1, 2, ntj, nti))
            c = self._swept_cost(prm, px, py, ccx, ccy, length, n, n_ext, (2, ntj, nti))
            costs[..., self.n_trans] = np.where(inside, c[0], np.inf)
            costs[..., self.n_trans + 1] = np.where(inside, c[1], np.inf)
        full = np.full((TILE, TILE, self.n_prim), np.inf)
        full[:ntj, :nti] = costs
        tile = full.reshape(TILE * TILE, self.n_prim).tolist()
        self.n_tiles += 1
        self.tile_time += time.perf_counter() - t0
        return tile

    # ---- A*
    def _swept_cost(
        self,
        prm: Any,
        px: np.ndarray,
        py: np.ndarray,
        ccx: np.ndarray,
        ccy: np.ndarray,
        length: float,
        n: int,
        n_ext: int,
        shape: tuple[int, int, int],
    ) -> np.ndarray:
        """The :func:`primitive_kernel` cost of primitives, shaped ``shape``.

        The feet sweep ``(px, py)`` ``(6, Q, ...)`` and the chassis ``(ccx, ccy)``
        ``(n + 1, ...)``.
        """
        qt = px.shape[1]
        return primitive_kernel(
            self.maps,
            prm,
            px.reshape(6, qt, -1),
            py.reshape(6, qt, -1),
            ccx.reshape(n + 1, -1),
            ccy.reshape(n + 1, -1),
            length,
            n_ext,
        )["cost"].reshape(shape)

    def run(self) -> tuple[list[Pose2] | None, Status, int]:
        """Search (:func:`~athlete_opt.search.astar_lazy`); ``(poses or None, status, n)``."""
        ni, nij = self.ni, self.nij
        n_states, n_cls, n_trans = self.n_states, self.n_cls, self.n_trans
        toff = self.toff
        hxy = self.h
        goal_xy, goal_yaw = self.goal_xy, self.goal_yaw
        tiles = self.tiles
        nti = self.nti
        inf = math.inf
        rot = self.allow_rotation
        sh, msk = TILE_SHIFT, TILE - 1

        def successors(u: int) -> list[tuple[int, float, float, int]]:
            k, rem = divmod(u, nij)
            j, i = divmod(rem, ni)
            t = (j >> sh) * nti + (i >> sh)
            tile = tiles[t]
            if tile is None:
                tile = tiles[t] = [None] * n_cls
            kc = k % n_cls
            tc = tile[kc]
            if tc is None:
                tc = tile[kc] = self._tile(i >> sh, j >> sh, kc)
            costs = tc[((j & msk) << sh) | (i & msk)]
            out = [
                (u + toff[p], costs[p], hxy[rem + toff[p]], 0)
                for p in range(n_trans)
                if costs[p] != inf
            ]
            if rot:
                hu = hxy[rem]
                for r, dk in ((0, 1), (1, -1)):
                    c = costs[n_trans + r]
                    if c != inf:
                        out.append((((k + dk) % n_states) * nij + rem, c, hu, dk))
            return out

        def is_goal(u: int) -> bool:
            k, rem = divmod(u, nij)
            return bool(goal_xy[rem] and goal_yaw[k])

        start = self.j_start * ni + self.i_start
        budget = Budget(self.budget, None)
        budget.deadline = self.deadline
        res = astar_lazy(start, hxy[start], successors, is_goal, n_states * nij, budget)
        self.parent, self.turn = res.parent, res.tag
        self.best = res.best
        if res.goal < 0:
            return None, res.status, res.expansions
        return self._poses(res.goal), res.status, res.expansions

    def _poses(self, node: int) -> list[Pose2]:
        chain = [node]
        start = self.j_start * self.ni + self.i_start
        while chain[-1] != start:
            chain.append(self.parent[chain[-1]])
        chain.reverse()
        poses = [self.start]
        turns = 0
        for b in chain[1:]:
            turns += self.turn[b]
            rb = b % self.nij
            jb, ib = divmod(rb, self.ni)
            if self.heading == 0.0:  # exact lattice coordinates in the world frame
                x = self.start.x + (ib - self.i_start) * self.s
                y = self.start.y + (jb - self.j_start) * self.s
            else:
                x, y = float(self.gxx[jb, ib]), float(self.gyy[jb, ib])
            poses.append(Pose2(x, y, self.start.yaw + turns * self.dth))
        return poses

    def best_path(self) -> list[Pose2]:
        """Poses to the explored state closest to the goal (for budget-limited plans)."""
        if self.best is None:
            return [self.start]
        return self._poses(self.best[2])
