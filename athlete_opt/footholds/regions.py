"""Acceptable terrain for a foot, decomposed into convex polygonal regions with a plane each.

A cell of a :class:`~athlete_opt.terrain.Terrain` is *acceptable* when its height is known, its
slope (:meth:`Terrain.slope_grid`) is at most ``max_slope``, its roughness
(:meth:`Terrain.roughness`, residual std-dev of a local plane over ``roughness_window``) at most
``max_roughness``, it is not slippery and its friction is at least ``min_friction``. The
roughness window also keeps feet away from steps: on a 0.5 m ledge the cells within about half
a window of the edge are rough.

Decomposition (paper Fig. 8's "X"): the map is cut into square tiles of ``tile`` metres; in each
tile the acceptable cells are split into 8-connected components; a component becomes a region
if

- the convex hull of its cell centres (pulled in by ``inset``) contains no unacceptable cell
  centre (so the region is convex and acceptable throughout), and
- a least-squares plane ``z = a x + b y + c`` fits its cells within ``max_plane_residual``;

otherwise the tile is split into four quadrants and each is tried again, down to
``min_tile``. Smaller leftovers are dropped (conservative: a foot is never put there).

Regions are computed lazily, block by block (a block is ``tiles_per_block`` x
``tiles_per_block`` tiles, its roughness computed on a crop padded by the roughness window), and
cached in a :class:`RegionMap`. :func:`acceptable_regions` keeps one map per terrain object and
parameter set, so repeated foothold solves on the same terrain reuse it.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from athlete_opt.errors import InvalidInput
from athlete_opt.footholds.reach import clip_polygon
from athlete_opt.geometry import convex_hull, halfspaces, polygon_area
from athlete_opt.terrain import Terrain

__all__ = [
    "DEFAULT_MAX_ROUGHNESS",
    "DEFAULT_MAX_SLOPE",
    "Region",
    "RegionArrays",
    "RegionMap",
    "acceptable_regions",
]

#: Steepest slope a foot may be put on [rad] (20 deg).
DEFAULT_MAX_SLOPE = math.radians(20.0)
#: Largest roughness a foot may be put on [m] (residual std-dev over the roughness window).
DEFAULT_MAX_ROUGHNESS = 0.03

_EIGHT = np.ones((3, 3), dtype=int)


@dataclass(frozen=True, eq=False)
class Region:
    """A convex polygon of acceptable terrain with a fitted plane.

    Attributes:
        index: id of the region in its :class:`RegionMap` (creation order).
        polygon: ``(m, 2)`` vertices, world xy [m], counter-clockwise.
        plane: ``(a, b, c)`` of the plane ``z = a x + b y + c`` [-, -, m].
        residual: largest ``|z - plane|`` over the region's cells [m].
        cells: number of grid cells in the region.
        area: polygon area [m^2].
    """

    index: int
    polygon: np.ndarray
    plane: np.ndarray
    residual: float
    cells: int
    area: float
    _hs: tuple[np.ndarray, np.ndarray] = field(repr=False, default=None)  # type: ignore[assignment]
    _bbox: tuple[float, float, float, float] = field(repr=False, default=None)  # type: ignore[assignment]
    _zr: tuple[float, float] = field(repr=False, default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        for name in ("polygon", "plane"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        a, b = halfspaces(self.polygon)
        a.flags.writeable = False
        b.flags.writeable = False
        object.__setattr__(self, "_hs", (a, b))
        p = self.polygon
        box = (
            float(p[:, 0].min()),
            float(p[:, 0].max()),
            float(p[:, 1].min()),
            float(p[:, 1].max()),
        )
        object.__setattr__(self, "_bbox", box)
        z = self.height(p)
        object.__setattr__(self, "_zr", (float(z.min()), float(z.max())))

    @property
    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)``: the polygon is ``A xy <= b`` (unit outward normals)."""
        return self._hs

    @property
    def normal(self) -> np.ndarray:
        """Unit upward normal ``(3,)`` of the plane."""
        a, b, _ = self.plane
        n = np.array([-a, -b, 1.0])
        return n / np.linalg.norm(n)

    @property
    def slope(self) -> float:
        """Slope of the plane [rad]."""
        a, b, _ = self.plane
        return math.atan(math.hypot(a, b))

    @property
    def bbox(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] of the polygon."""
        return self._bbox

    @property
    def z_range(self) -> tuple[float, float]:
        """Lowest and highest plane height [m] over the polygon (at its vertices)."""
        return self._zr

    def height(self, xy: np.ndarray) -> np.ndarray | float:
        """Plane height [m] at ``xy`` ``(2,)`` or ``(n, 2)``."""
        p = np.asarray(xy, dtype=float)
        a, b, c = self.plane
        z = a * p[..., 0] + b * p[..., 1] + c
        return float(z) if np.ndim(z) == 0 else z

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> bool:
        """True if ``xy`` is inside the polygon by at least ``margin`` [m]."""
        a, b = self._hs
        return bool(np.all(b - a @ np.asarray(xy, dtype=float)[:2] >= margin))

    def __repr__(self) -> str:
        x0, x1, y0, y1 = self.bbox
        return (
            f"Region({self.index}, x=[{x0:.2f}, {x1:.2f}], y=[{y0:.2f}, {y1:.2f}] m, "
            f"z~{self.height(self.polygon.mean(axis=0)):.3f} m, "
            f"slope={math.degrees(self.slope):.1f} deg, {len(self.polygon)} vertices, "
            f"area={self.area:.2f} m^2)"
        )


class RegionMap:
    """Lazily computed acceptable regions of one terrain.

    Args:
        terrain: the terrain.
        max_slope: steepest acceptable slope [rad], in (0, pi/2).
        max_roughness: largest acceptable roughness [m], >= 0.
        roughness_window: window of :meth:`Terrain.roughness` [m], > 0.
        min_friction: smallest acceptable friction coefficient [-], >= 0.
        tile: tile side [m] (regions are at most this big), >= 2 cells.
        min_tile: smallest quadrant tried when a tile must be split [m].
        max_plane_residual: largest plane-fit residual of a region [m], > 0.
        inset: distance [m] the hull of a region's cell centres is pulled in, >= 0.
        min_area: smallest region kept [m^2].
        tiles_per_block: tiles per side of a lazily computed block.

    Raises:
        InvalidInput: a parameter out of range.
    """

    def __init__(
        self,
        terrain: Terrain,
        max_slope: float = DEFAULT_MAX_SLOPE,
        max_roughness: float = DEFAULT_MAX_ROUGHNESS,
        roughness_window: float = 0.5,
        min_friction: float = 0.0,
        tile: float = 0.8,
        min_tile: float = 0.2,
        max_plane_residual: float = 0.02,
        inset: float = 0.0,
        min_area: float = 0.01,
        tiles_per_block: int = 4,
    ) -> None:
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        if not (0.0 < max_slope < 0.5 * math.pi):
            raise InvalidInput(f"max_slope must be in (0, pi/2) rad, got {max_slope}")
        for name, v in (
            ("max_roughness", max_roughness),
            ("min_friction", min_friction),
            ("inset", inset),
            ("min_area", min_area),
        ):
            if not (math.isfinite(v) and v >= 0.0):
                raise InvalidInput(f"{name} must be finite and >= 0, got {v}")
        for name, v in (
            ("roughness_window", roughness_window),
            ("tile", tile),
            ("min_tile", min_tile),
            ("max_plane_residual", max_plane_residual),
        ):
            if not (math.isfinite(v) and v > 0.0):
                raise InvalidInput(f"{name} must be finite and > 0, got {v}")
        if int(tiles_per_block) != tiles_per_block or tiles_per_block < 1:
            raise InvalidInput(f"tiles_per_block must be a positive integer, got {tiles_per_block}")
        res = terrain.resolution
        self.terrain = terrain
        self.max_slope = float(max_slope)
        self.max_roughness = float(max_roughness)
        self.roughness_window = float(roughness_window)
        self.min_friction = float(min_friction)
        self.max_plane_residual = float(max_plane_residual)
        self.inset = float(inset)
        self.min_area = float(min_area)
        self.tile_cells = max(2, int(round(tile / res)))
        self.min_tile_cells = max(2, min(self.tile_cells, int(round(min_tile / res))))
        self.block_cells = self.tile_cells * int(tiles_per_block)
        self._pad = int(math.ceil(0.5 * roughness_window / res)) + 2
        self._slope = None
        self._blocks: dict[tuple[int, int], list[Region]] = {}
        self._acceptable: dict[tuple[int, int], np.ndarray] = {}
        self._regions: list[Region] = []
        self._arrays: RegionArrays | None = None
        #: regions and bounding boxes of each block span queried (blocks never change)
        self._spans: dict[tuple[int, int, int, int], tuple[list[Region], np.ndarray]] = {}

    # ------------------------------------------------------------------ cells
    def _slope_grid(self) -> np.ndarray:
        if self._slope is None:
            self._slope = self.terrain.slope_grid()
        return self._slope

    def _block_mask(self, bi: int, bj: int) -> np.ndarray:
        """Acceptable-cell mask of block (bi, bj) (rows, cols of the block's cells)."""
        hit = self._acceptable.get((bi, bj))
        if hit is not None:
            return hit
        t = self.terrain
        rows, cols = t.shape
        r0, c0 = bi * self.block_cells, bj * self.block_cells
        # one extra row and column, shared with the next block, so that tiles overlap by a cell
        r1, c1 = min(rows, r0 + self.block_cells + 1), min(cols, c0 + self.block_cells + 1)
        pr0, pc0 = max(0, r0 - self._pad), max(0, c0 - self._pad)
        pr1, pc1 = min(rows, r1 + self._pad), min(cols, c1 + self._pad)
        sub = (slice(pr0, pr1), slice(pc0, pc1))
        inner = (slice(r0 - pr0, r1 - pr0), slice(c0 - pc0, c1 - pc0))
        known = t.known[r0:r1, c0:c1]
        if not known.any() or pr1 - pr0 < 2 or pc1 - pc0 < 2:
            mask = np.zeros((r1 - r0, c1 - c0), dtype=bool)
        else:
            crop = Terrain(
                t.elevation[sub],
                t.resolution,
                (float(t.x[pc0]), float(t.y[pr0])),
                friction=t.friction[sub],
                slippery=t.slippery[sub],
            )
            rough = crop.roughness(self.roughness_window)[inner]
            slope = self._slope_grid()[r0:r1, c0:c1]
            with np.errstate(invalid="ignore"):
                mask = (
                    known
                    & (slope <= self.max_slope)
                    & (rough <= self.max_roughness)
                    & ~t.slippery[r0:r1, c0:c1]
                    & (t.friction[r0:r1, c0:c1] >= self.min_friction)
                )
        self._acceptable[(bi, bj)] = mask
        return mask

    def acceptable(self, xy: np.ndarray) -> np.ndarray | bool:
        """Whether the cell nearest to each point ``(2,)`` / ``(n, 2)`` is acceptable.

        Points off the map are not acceptable.
        """
        p = np.asarray(xy, dtype=float)
        pts = p.reshape(-1, 2)
        idx = self.terrain.cell_of(pts, outside="nan")
        out = np.zeros(len(pts), dtype=bool)
        for k, (r, c) in enumerate(np.atleast_2d(idx)):
            if r < 0:
                continue
            bi, bj = r // self.block_cells, c // self.block_cells
            out[k] = self._block_mask(bi, bj)[r - bi * self.block_cells, c - bj * self.block_cells]
        return bool(out[0]) if p.ndim == 1 else out

    def acceptable_grid(self, bounds: tuple[float, float, float, float] | None = None) -> tuple:
        """Acceptable mask over the cells inside ``bounds`` ``(xmin, xmax, ymin, ymax)`` [m].

        Returns:
            ``(mask, x, y)``: ``mask[row, col]`` for cell centres ``x[col]``, ``y[row]``.
        """
        t = self.terrain
        xmin, xmax, ymin, ymax = t.bounds if bounds is None else bounds
        cols = np.flatnonzero((t.x >= xmin - 1e-9) & (t.x <= xmax + 1e-9))
        rows = np.flatnonzero((t.y >= ymin - 1e-9) & (t.y <= ymax + 1e-9))
        if cols.size == 0 or rows.size == 0:
            return np.zeros((0, 0), dtype=bool), t.x[cols], t.y[rows]
        mask = np.zeros((rows.size, cols.size), dtype=bool)
        bc = self.block_cells
        for bi in range(rows[0] // bc, rows[-1] // bc + 1):
            for bj in range(cols[0] // bc, cols[-1] // bc + 1):
                m = self._block_mask(bi, bj)
                r0, c0 = bi * bc, bj * bc
                rr = rows[(rows >= r0) & (rows < r0 + m.shape[0])]
                cc = cols[(cols >= c0) & (cols < c0 + m.shape[1])]
                if rr.size and cc.size:
                    mask[np.ix_(rr - rows[0], cc - cols[0])] = m[np.ix_(rr - r0, cc - c0)]
        return mask, t.x[cols], t.y[rows]

    # ------------------------------------------------------------------ regions
    def _piece(self, mask: np.ndarray, gr0: int, gc0: int, rr: np.ndarray, cc: np.ndarray):
        """Try the cells ``(rr, cc)`` (grid indices) of a block whose mask starts at (gr0, gc0).

        Returns:
            ``(polygon, plane, residual, cells, area)``, None (too small: drop) or False (not
            convex-and-acceptable or not planar: split).
        """
        t = self.terrain
        res = t.resolution
        if rr.size < 4:
            return None
        # the hull of grid cells is that of each row's two end cells (the same vertices from
        # far fewer points: the monotone chain is the cost of a block's decomposition)
        order = np.lexsort((cc, rr))
        r_s, c_s = rr[order], cc[order]
        new_row = r_s[1:] != r_s[:-1]
        ends = np.concatenate(([True], new_row)) | np.concatenate((new_row, [True]))
        hull = convex_hull(np.column_stack([t.x[c_s[ends]], t.y[r_s[ends]]]))
        if hull.shape[0] < 3 or polygon_area(hull) < 1e-12:
            return None
        poly = hull
        if self.inset > 0.0:
            a, b = halfspaces(hull)
            poly = clip_polygon(hull, a, b - self.inset)
            if poly.shape[0] < 3:
                return None
        area = polygon_area(poly)
        if area < self.min_area:
            return None
        # every cell centre inside the polygon must be acceptable: convex and acceptable
        a, b = halfspaces(poly)
        ox, oy = t.origin
        ca = max(0, int(math.floor((poly[:, 0].min() - ox) / res)))
        cb = min(t.shape[1] - 1, int(math.ceil((poly[:, 0].max() - ox) / res)))
        ra = max(0, int(math.floor((poly[:, 1].min() - oy) / res)))
        rb = min(t.shape[0] - 1, int(math.ceil((poly[:, 1].max() - oy) / res)))
        gr, gc = np.mgrid[ra : rb + 1, ca : cb + 1]
        gr, gc = gr.ravel(), gc.ravel()
        inside = np.all(np.column_stack([t.x[gc], t.y[gr]]) @ a.T <= b + 1e-9, axis=1)
        ir, ic = gr[inside], gc[inside]
        lr, lc = ir - gr0, ic - gc0
        in_block = (lr >= 0) & (lr < mask.shape[0]) & (lc >= 0) & (lc < mask.shape[1])
        if not np.all(in_block) or not np.all(mask[lr, lc]):
            return False
        x, y, z = t.x[ic], t.y[ir], t.elevation[ir, ic]
        mx, my = float(x.mean()), float(y.mean())
        lsq = np.column_stack([x - mx, y - my, np.ones_like(x)])
        coef = np.linalg.lstsq(lsq, z, rcond=None)[0]
        residual = float(np.max(np.abs(lsq @ coef - z)))
        if residual > self.max_plane_residual:
            return False
        plane = np.array([coef[0], coef[1], coef[2] - coef[0] * mx - coef[1] * my])
        return poly, plane, residual, int(ir.size), area

    def _square(
        self, mask: np.ndarray, active: np.ndarray, gr0: int, gc0: int, r0: int, c0: int, n: int
    ) -> list:
        """Pieces of the ``active`` cells of a square of ``n`` cells at block-local ``(r0, c0)``.

        A component that is not a region is split into quadrants (sharing a row and column).
        """
        sub = active[r0 : r0 + n, c0 : c0 + n]
        if not sub.any():
            return []
        labels, count = ndimage.label(sub, structure=_EIGHT)
        pieces, failed = [], []
        for k in range(1, count + 1):
            lr, lc = np.nonzero(labels == k)
            got = self._piece(mask, gr0, gc0, lr + r0 + gr0, lc + c0 + gc0)
            if got is False:
                failed.append(k)
            elif got is not None:
                pieces.append(got)
        m = (n - 1) // 2  # quadrants share the middle row and column of cells
        if not failed or m + 1 < self.min_tile_cells:
            return pieces  # at the smallest size, components that are not regions are dropped
        rest = np.zeros_like(active)
        rest[r0 : r0 + n, c0 : c0 + n] = np.isin(labels, failed)
        for dr, nr in ((0, m + 1), (m, n - m)):
            for dc, nc in ((0, m + 1), (m, n - m)):
                size = min(nr, nc)
                pieces.extend(self._square(mask, rest, gr0, gc0, r0 + dr, c0 + dc, size))
        return pieces

    def _block(self, bi: int, bj: int) -> list[Region]:
        hit = self._blocks.get((bi, bj))
        if hit is not None:
            return hit
        mask = self._block_mask(bi, bj)
        gr0, gc0 = bi * self.block_cells, bj * self.block_cells
        tc = self.tile_cells
        out: list[Region] = []
        for tr in range(0, self.block_cells, tc):
            for tcol in range(0, self.block_cells, tc):
                for poly, plane, residual, cells, area in self._square(
                    mask, mask, gr0, gc0, tr, tcol, tc + 1
                ):
                    reg = Region(len(self._regions), poly, plane, residual, cells, area)
                    self._regions.append(reg)
                    out.append(reg)
        self._blocks[(bi, bj)] = out
        return out

    def regions_in(self, bounds: tuple[float, float, float, float]) -> list[Region]:
        """Regions whose bounding box overlaps ``bounds`` ``(xmin, xmax, ymin, ymax)`` [m]."""
        t = self.terrain
        xmin, xmax, ymin, ymax = (float(v) for v in bounds)
        if not (xmin <= xmax and ymin <= ymax):
            raise InvalidInput(f"bounds must be (xmin, xmax, ymin, ymax), got {bounds}")
        ox, oy = t.origin
        res = t.resolution
        rows, cols = t.shape
        c_lo = max(0, int(math.floor((xmin - ox) / res)))
        c_hi = min(cols - 1, int(math.ceil((xmax - ox) / res)))
        r_lo = max(0, int(math.floor((ymin - oy) / res)))
        r_hi = min(rows - 1, int(math.ceil((ymax - oy) / res)))
        if c_lo > c_hi or r_lo > r_hi:
            return []
        bc = self.block_cells
        span = (r_lo // bc, r_hi // bc, c_lo // bc, c_hi // bc)
        hit = self._spans.get(span)
        if hit is None:  # the regions of these blocks, in block order, and their boxes
            regs = [
                reg
                for bi in range(span[0], span[1] + 1)
                for bj in range(span[2], span[3] + 1)
                for reg in self._block(bi, bj)
            ]
            boxes = np.array([reg.bbox for reg in regs], dtype=float).reshape(-1, 4)
            hit = self._spans[span] = (regs, boxes)
        regs, boxes = hit
        keep = (
            (boxes[:, 1] >= xmin)
            & (boxes[:, 0] <= xmax)
            & (boxes[:, 3] >= ymin)
            & (boxes[:, 2] <= ymax)
        )
        return [regs[k] for k in np.flatnonzero(keep).tolist()]

    def regions_near(self, center: np.ndarray, radius: float) -> list[Region]:
        """Regions whose bounding box overlaps the square of half side ``radius`` [m]."""
        cx, cy = np.asarray(center, dtype=float).ravel()[:2]
        return self.regions_in((cx - radius, cx + radius, cy - radius, cy + radius))

    def arrays(self) -> RegionArrays:
        """:class:`RegionArrays` of every region computed so far (rebuilt when more are)."""
        arr = self._arrays
        if arr is None or arr.count != len(self._regions):
            arr = self._arrays = RegionArrays(self._regions)
        return arr

    @property
    def regions(self) -> list[Region]:
        """The regions computed so far (all of them after :meth:`compute_all`)."""
        return list(self._regions)

    def compute_all(self) -> list[Region]:
        """Decompose the whole map (slow on big maps; queries do it lazily)."""
        return self.regions_in(self.terrain.bounds)

    def __repr__(self) -> str:
        return (
            f"RegionMap({self.terrain.name or 'terrain'}, max_slope="
            f"{math.degrees(self.max_slope):.0f} deg, max_roughness={self.max_roughness:g} m, "
            f"{len(self.regions)} regions in {len(self._blocks)} blocks computed)"
        )


class RegionArrays:
    """Per-region data of a :class:`RegionMap` as arrays indexed by :attr:`Region.index`.

    For vectorized tests over many regions (the foothold solve screens every region near a
    leg at once). All arrays are read-only.

    Attributes:
        count: number of regions.
        bbox: ``(N, 4)`` ``(xmin, xmax, ymin, ymax)`` [m].
        z_range: ``(N, 2)`` lowest and highest plane height [m].
        plane: ``(N, 3)`` ``(a, b, c)`` of ``z = a x + b y + c``.
        vertices: ``(N, M, 2)`` polygon vertices [m], each padded to the largest count ``M``
            by repeating its first vertex (tests over all vertices and maxima are unchanged).
        z_ranges: the distinct ``(z_lo, z_hi)`` of the regions, sorted; ``z_key``: ``(N,)``
            each region's index in it.
    """

    def __init__(self, regions: list[Region]) -> None:
        self.count = len(regions)
        n = self.count
        m = max((r.polygon.shape[0] for r in regions), default=3)
        self.bbox = np.array([r.bbox for r in regions], dtype=float).reshape(n, 4)
        self.z_range = np.array([r.z_range for r in regions], dtype=float).reshape(n, 2)
        self.plane = np.array([r.plane for r in regions], dtype=float).reshape(n, 3)
        self.vertices = np.empty((n, m, 2))
        for k, r in enumerate(regions):
            v = r.polygon
            self.vertices[k, : v.shape[0]] = v
            self.vertices[k, v.shape[0] :] = v[0]
        # the distinct height ranges (what a reach polygon depends on) and each region's one
        ranges = sorted(set(map(tuple, self.z_range.tolist())))
        at = {zr: u for u, zr in enumerate(ranges)}
        self.z_ranges = ranges
        self.z_key = np.array([at[zr] for zr in map(tuple, self.z_range.tolist())], dtype=np.intp)
        for a in (self.bbox, self.z_range, self.plane, self.vertices, self.z_key):
            a.flags.writeable = False


_MAPS: OrderedDict[tuple, tuple[Terrain, RegionMap]] = OrderedDict()
_MAPS_SIZE = 8


def acceptable_regions(terrain: Terrain, **params: float) -> RegionMap:
    """The :class:`RegionMap` of ``terrain`` with ``params`` (see :class:`RegionMap`), cached.

    One map is kept per terrain object and parameter set (the 8 most recent), so every
    foothold solve on the same terrain shares the decomposition.

    Raises:
        InvalidInput: bad parameters (see :class:`RegionMap`).
    """
    key = (id(terrain), tuple(sorted(params.items())))
    hit = _MAPS.get(key)
    if hit is not None and hit[0] is terrain:
        _MAPS.move_to_end(key)
        return hit[1]
    rm = RegionMap(terrain, **params)
    _MAPS[key] = (terrain, rm)
    if len(_MAPS) > _MAPS_SIZE:
        _MAPS.popitem(last=False)
    return rm
