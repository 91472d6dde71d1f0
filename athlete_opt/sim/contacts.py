"""Wheel-terrain contact: penalty normal force and an elastic-plastic (stick-slip) friction model.

Each wheel is a thin disc of radius ``r_i`` (the model's ``r_w`` times ``1 + e_i``, see
``RealityGap.wheel_radius_error``) centred on its axle ``c`` with axle direction ``a`` (the wheel
joint's y axis). Its contact point is the point of the rim closest to the ground plane under it,
i.e. the rim point in the direction ``d`` of the terrain normal ``n`` projected on the wheel plane,
reversed::

    d = -(n - (n . a) a) / |n - (n . a) a|,        p = c + r_i d

The height ``h`` and normal ``n`` of the ground come from a bilinear interpolation of the true
elevation grid (:class:`HeightField`); the penetration along the normal is
``delta = (h(p_xy) - p_z) n_z`` (exact for a plane through ``(p_xy, h)`` with normal ``n``).

**Normal force** (Kelvin-Voigt, never pulling)::

    f_n = max(0, K delta - D (v_p . n))          for delta > 0, else 0

with ``v_p`` the velocity of the *material point* of the wheel at ``p`` (so a spinning wheel
carries its rim velocity).

**Friction**: an elastic "bristle" ``u`` (a tangential displacement, world frame) per contact, the
spring-based stick-slip model. While sticking the bristle stretches with the tangential slip
velocity ``v_t = v_p - (v_p . n) n`` and pulls back elastically::

    u <- P_n (u + v_t dt),      f_t = -K_t u - D_t v_t

and when ``|f_t| > mu f_n`` the contact slides: the force is capped on the Coulomb cone
``|f_t| = mu f_n`` and the bristle is shortened to match (``u = -f_t / K_t``). A loaded wheel
therefore does not creep at all under a constant tangential load below the cone (unlike a
regularised Coulomb law ``f_t = -mu f_n v_t / (|v_t| + eps)``). The bristle is released when
the wheel leaves the ground. ``mu`` is the terrain's friction layer, or
``RealityGap.slippery_friction`` on slippery cells.

Rolling is not a special case: an unlocked wheel spun by its servo at ``omega`` has a rim velocity
that cancels the axle's, so ``v_t = 0`` and no slip accumulates; a locked wheel is a foot. The
force acts on the wheel body; :meth:`WheelContacts.compute` returns the wrench in the wheel
joint's local frame, as ``pinocchio.aba`` wants it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.sim.bounds import is_number
from athlete_opt.terrain import Terrain

__all__ = ["ContactParams", "HeightField", "WheelContacts"]

# columns of the (6, 22) contact state: one row per wheel
_U, _N, _P, _F = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
_FN, _SLIDE, _SPEED, _MU, _SLIPPERY, _MUX, _MUY = 12, 13, 14, 15, 16, 17, 18
_STATE = 25  # + the cached cell (col, row) and its bilinear form (z00, dx, dy, dxy)
_DYN = 15  # the columns a step writes (the rest is the look-up cache: mu and the cell)
_ZERO3 = (0.0, 0.0, 0.0)
_ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ContactParams:
    """Penalty contact parameters.

    The defaults were tuned for the 850 kg robot at ``dt = 1 ms`` (see the simulator's module
    docstring): the static compression under a sixth of the weight is ``1390 / 2e5 = 7 mm``; the
    wheel-on-ground vertical mode of the ~20 kg fork+wheel is ``sqrt(2e5 / 20) = 100 rad/s``, well
    inside the stability limit ``2 / dt`` of semi-implicit Euler.

    Attributes:
        stiffness: normal stiffness ``K`` [N/m].
        damping: normal damping ``D`` [N s/m].
        tangential_stiffness: bristle stiffness ``K_t`` [N/m].
        tangential_damping: bristle damping ``D_t`` [N s/m].
        contact_threshold: normal force [N] above which a foot counts as "in contact" in the
            reported state.
    """

    stiffness: float = 2.0e5
    damping: float = 4.0e3
    tangential_stiffness: float = 1.5e5
    tangential_damping: float = 2.0e3
    contact_threshold: float = 50.0

    def __post_init__(self) -> None:
        for name in (
            "stiffness",
            "damping",
            "tangential_stiffness",
            "tangential_damping",
            "contact_threshold",
        ):
            v = getattr(self, name)
            if not is_number(v) or not np.isfinite(v) or v < 0:
                raise InvalidInput(f"ContactParams.{name} must be a finite number >= 0, got {v!r}")
        if self.stiffness <= 0 or self.tangential_stiffness <= 0:
            raise InvalidInput("ContactParams stiffnesses must be > 0 [N/m]")


class HeightField:
    """Fast bilinear height and normal lookups on a fully known terrain grid.

    Outside the map the border cells extend (the ground continues flat at the edge height).
    Slippery cells get the friction ``slippery_friction``.

    Args:
        terrain: the ground truth; every cell must be known.
        slippery_friction: Coulomb coefficient used on slippery cells [-].

    Raises:
        InvalidInput: the terrain has unknown (NaN) cells.
    """

    def __init__(self, terrain: Terrain, slippery_friction: float = 0.1) -> None:
        if not isinstance(terrain, Terrain):
            raise InvalidInput(
                f"terrain must be an athlete_opt.Terrain, got {type(terrain).__name__}"
            )
        if not terrain.known.all():
            n = int((~terrain.known).sum())
            raise InvalidInput(
                f"the simulated terrain is the ground truth and must be fully known; {n} cells "
                "are NaN (fill them, e.g. terrain.with_elevation(np.nan_to_num(z)))"
            )
        self.terrain = terrain
        self._z = np.ascontiguousarray(terrain.elevation, dtype=float)
        self._mu = np.where(terrain.slippery, float(slippery_friction), terrain.friction)
        self._slip = np.asarray(terrain.slippery, dtype=bool)
        self._res = float(terrain.resolution)
        self._ox, self._oy = (float(v) for v in terrain.origin)
        self._rows, self._cols = terrain.shape
        self._mu = np.ascontiguousarray(self._mu, dtype=float)
        self._slipf = self._slip.astype(float)
        # the highest ground of each block of cells, for quick "nothing can touch" checks
        b = self._block = 8
        nr, nc = -(-self._rows // b), -(-self._cols // b)
        pad = np.full((nr * b, nc * b), -np.inf)
        pad[: self._rows, : self._cols] = self._z
        self._block_max = pad.reshape(nr, b, nc, b).max(axis=(1, 3))
        self.max_height = float(self._z.max())  # the highest ground of the whole map [m]

    def max_height_near(self, x: float, y: float, radius: float) -> float:
        """An upper bound [m] of the ground height within ``radius`` [m] of ``(x, y)``.

        The highest cell of the blocks of 8 x 8 cells the disc touches (border cells extend:
        a disc off the map sees the border's blocks).
        """
        res, b = self._res, self._block
        c0 = int(min(max((x - radius - self._ox) / res, 0.0), self._cols - 1.0)) // b
        c1 = int(min(max((x + radius - self._ox) / res + 1.0, 0.0), self._cols - 1.0)) // b
        r0 = int(min(max((y - radius - self._oy) / res, 0.0), self._rows - 1.0)) // b
        r1 = int(min(max((y + radius - self._oy) / res + 1.0, 0.0), self._rows - 1.0)) // b
        return float(self._block_max[r0 : r1 + 1, c0 : c1 + 1].max())

    def _cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        fc = np.clip((x - self._ox) / self._res, 0.0, self._cols - 1.0)
        fr = np.clip((y - self._oy) / self._res, 0.0, self._rows - 1.0)
        c0 = np.minimum(fc.astype(np.intp), self._cols - 2)
        r0 = np.minimum(fr.astype(np.intp), self._rows - 2)
        return fc - c0, fr - r0, c0, r0

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Heights [m] at world points ``(x, y)`` (any matching shapes)."""
        tx, ty, c0, r0 = self._cells(x, y)
        z = self._z
        z00, z01 = z[r0, c0], z[r0, c0 + 1]
        z10, z11 = z[r0 + 1, c0], z[r0 + 1, c0 + 1]
        return (1.0 - ty) * ((1.0 - tx) * z00 + tx * z01) + ty * ((1.0 - tx) * z10 + tx * z11)

    def height_normal(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Heights ``(n,)`` [m] and unit upward normals ``(n, 3)`` of the bilinear surface."""
        tx, ty, c0, r0 = self._cells(xy[:, 0], xy[:, 1])
        z = self._z
        z00, z01 = z[r0, c0], z[r0, c0 + 1]
        z10, z11 = z[r0 + 1, c0], z[r0 + 1, c0 + 1]
        h = (1.0 - ty) * ((1.0 - tx) * z00 + tx * z01) + ty * ((1.0 - tx) * z10 + tx * z11)
        gx = ((1.0 - ty) * (z01 - z00) + ty * (z11 - z10)) / self._res
        gy = ((1.0 - tx) * (z10 - z00) + tx * (z11 - z01)) / self._res
        n = np.empty((len(h), 3))
        inv = 1.0 / np.sqrt(1.0 + gx * gx + gy * gy)
        n[:, 0] = -gx * inv
        n[:, 1] = -gy * inv
        n[:, 2] = inv
        return h, n

    def cell_values(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Friction ``(n,)`` [-] (slippery cells: the low value) and slippery flags at ``xy``."""
        c = np.clip(np.rint((xy[:, 0] - self._ox) / self._res), 0, self._cols - 1).astype(np.intp)
        r = np.clip(np.rint((xy[:, 1] - self._oy) / self._res), 0, self._rows - 1).astype(np.intp)
        return self._mu[r, c], self._slip[r, c]


def cell_of(
    px: float, py: float, res: float, ox: float, oy: float, cmax: float, rmax: float
) -> tuple[int, int, float, float]:
    """The grid cell ``(col, row)`` under ``(px, py)`` [m] and the point's place in it.

    Border cells extend beyond the map (the point is clamped to it); on the last grid line
    the cell is the one before. ``cmax``, ``rmax``: number of columns, rows minus one.

    Returns:
        ``(c0, r0, tx, ty)``, ``tx, ty`` in [0, 1] the point's fractions of the cell.
    """
    fc = (px - ox) / res
    fr = (py - oy) / res
    fc = 0.0 if fc < 0.0 else (cmax if fc > cmax else fc)
    fr = 0.0 if fr < 0.0 else (rmax if fr > rmax else fr)
    c0 = int(fc)
    r0 = int(fr)
    if c0 > cmax - 1.0:
        c0 -= 1
    if r0 > rmax - 1.0:
        r0 -= 1
    return c0, r0, fc - c0, fr - r0


def bilinear_form(z: np.ndarray, c0: int, r0: int) -> tuple[float, ...]:
    """Cell ``(c0, r0)`` of the elevation grid ``z`` as ``(c0, r0, z00, dx, dy, dxy)``.

    The height at fractions ``(tx, ty)`` of the cell is ``z00 + tx dx + ty dy + tx ty dxy``.
    """
    zi = z.item
    z00, z01 = zi(r0, c0), zi(r0, c0 + 1)
    z10, z11 = zi(r0 + 1, c0), zi(r0 + 1, c0 + 1)
    return (c0, r0, z00, z01 - z00, z10 - z00, z11 - z10 - z01 + z00)


def friction_at(
    mu_grid: np.ndarray,
    slip_grid: np.ndarray,
    px: float,
    py: float,
    res: float,
    ox: float,
    oy: float,
    cols: int,
    rows: int,
) -> tuple[float, float]:
    """Friction coefficient and slippery flag (1.0 / 0.0) of the cell nearest ``(px, py)``."""
    cc = round((px - ox) / res)
    rr = round((py - oy) / res)
    cc = 0 if cc < 0 else (cols - 1 if cc > cols - 1 else cc)
    rr = 0 if rr < 0 else (rows - 1 if rr > rows - 1 else rr)
    return mu_grid.item(rr, cc), slip_grid.item(rr, cc)


def rim_velocity(rot: Sequence, vel: Sequence, e: Sequence) -> tuple:
    """World velocity ``R (v_l + w_l x e_l)`` of the wheel's material point at ``e_l``.

    ``rot``: the wheel frame's rotation, 9 entries row by row; ``vel``: its body velocity
    ``[v_l; w_l]`` (wheel frame); ``e``: the point from the wheel centre (wheel frame). The
    same arithmetic on floats (the law) and on CasADi symbols (its compiled trace).
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    vl0, vl1, vl2, wl0, wl1, wl2 = vel
    exl, eyl, ezl = e
    a0 = vl0 + wl1 * ezl - wl2 * eyl
    a1 = vl1 + wl2 * exl - wl0 * ezl
    a2 = vl2 + wl0 * eyl - wl1 * exl
    return (
        r00 * a0 + r01 * a1 + r02 * a2,
        r10 * a0 + r11 * a1 + r12 * a2,
        r20 * a0 + r21 * a1 + r22 * a2,
    )


def _contact_law(
    rots: list[np.ndarray],
    centres: list[np.ndarray],
    vels: list[np.ndarray],
    radii: list[float],
    z: np.ndarray,
    mu_grid: np.ndarray,
    slip_grid: np.ndarray,
    prm: tuple[float, ...],
    sts: list[list[float]],
    outs: list[np.ndarray],
) -> bool:
    """One time step of the six contacts: see :meth:`WheelContacts.compute`.

    ``rots[i]`` ``(3, 3)`` and ``centres[i]`` ``(3,)`` are wheel ``i``'s joint placement (world
    frame), ``vels[i]`` ``(6,)`` its body velocity ``[v; w]`` in its joint frame (read only when
    the wheel touches the ground) -- views into Pinocchio's data in the simulator's loop;
    ``prm = (res, ox, oy, cols - 1, rows - 1, K, D, K_t, D_t, dt)``; ``sts`` is the per-wheel
    state (25 numbers: bristle, normal, point, force, f_n, sliding, slip speed, mu, slippery,
    mu's xy, the cell under the wheel and its bilinear form), updated in place; ``outs[i]``
    ``(6,)`` gets the wheel's wrench in its joint frame (left at zero while the wheel has no
    force). Returns whether a wheel slides.

    Plain Python floats on lists that live across steps: six contacts are too few for numpy's
    per-call overhead (a ``(6, 3)`` ufunc costs about as much as the whole scalar law of one
    contact). The rim geometry, the material-point velocity and the wrench are worked out in the
    wheel frame, where the axle is ``e_y`` (fewer products than in the world frame); the
    terrain, the normal force and the bristle in the world frame.
    """
    res, ox, oy, cmax, rmax, k, dmp, kt, dtn, dt = prm
    cols, rows = int(cmax) + 1, int(rmax) + 1
    sqrt = math.sqrt
    any_slide = False
    for i in range(6):
        s = sts[i]
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rots[i].tolist()
        cx, cy, cz = centres[i].tolist()
        # the last normal in the wheel frame: the rim point is along -(its part off the axle)
        nx, ny, nz = s[3], s[4], s[5]
        lx = r00 * nx + r10 * ny + r20 * nz
        lz = r02 * nx + r12 * ny + r22 * nz
        dn = sqrt(lx * lx + lz * lz)
        rad = radii[i]
        if dn < 1e-9:  # the axle along the normal (wheel flat on the ground): straight down
            exl, eyl, ezl = r20 * -rad, r21 * -rad, r22 * -rad
            ex, ey, ez = 0.0, 0.0, -rad
        else:
            sc = -rad / dn
            exl, eyl, ezl = sc * lx, 0.0, sc * lz  # p - c, wheel frame
            ex = r00 * exl + r02 * ezl
            ey = r10 * exl + r12 * ezl
            ez = r20 * exl + r22 * ezl
        px, py, pz = cx + ex, cy + ey, cz + ez
        # bilinear height and gradient of the cell under p (border cells extend)
        c0, r0, tx, ty = cell_of(px, py, res, ox, oy, cmax, rmax)
        if c0 != s[19] or r0 != s[20]:  # a new cell: its corner heights as a bilinear form
            s[19:25] = bilinear_form(z, c0, r0)
        bz, bx, by, bxy = s[21], s[22], s[23], s[24]
        h = bz + tx * bx + ty * by + tx * ty * bxy
        gx = (bx + ty * bxy) / res
        gy = (by + tx * bxy) / res
        inv = 1.0 / sqrt(1.0 + gx * gx + gy * gy)
        nx, ny, nz = -gx * inv, -gy * inv, inv
        s[3] = nx
        s[4] = ny
        s[5] = nz
        s[6] = px
        s[7] = py
        s[8] = pz
        pen = (h - pz) * nz
        if pen <= 0.0:
            if s[12] != 0.0 or s[13] != 0.0 or s[0] != 0.0 or s[1] != 0.0 or s[2] != 0.0:
                s[0:3] = _ZERO3
                s[9:15] = _ZERO6
                outs[i][:] = 0.0
            continue
        # material-point velocity R (v_l + w_l x e_l)
        rot = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
        vx, vy, vz = rim_velocity(rot, vels[i].tolist(), (exl, eyl, ezl))
        vn = vx * nx + vy * ny + vz * nz
        tvx, tvy, tvz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        fn = k * pen - dmp * vn
        if fn < 0.0:
            fn = 0.0
        # friction coefficient of the cell (re-read when the contact moved > 2 cm)
        if abs(px - s[17]) > 0.02 or abs(py - s[18]) > 0.02:
            s[15:19] = (*friction_at(mu_grid, slip_grid, px, py, res, ox, oy, cols, rows), px, py)
        ux, uy, uz = s[0] + tvx * dt, s[1] + tvy * dt, s[2] + tvz * dt
        un = ux * nx + uy * ny + uz * nz
        ux, uy, uz = ux - un * nx, uy - un * ny, uz - un * nz
        fx, fy, fz = -kt * ux - dtn * tvx, -kt * uy - dtn * tvy, -kt * uz - dtn * tvz
        fmag = sqrt(fx * fx + fy * fy + fz * fz)
        cap = s[15] * fn
        if fmag > cap:
            sl = cap / fmag
            fx, fy, fz = fx * sl, fy * sl, fz * sl
            ux, uy, uz = -fx / kt, -fy / kt, -fz / kt
            any_slide = True
            s[13] = 1.0
        else:
            s[13] = 0.0
        fx, fy, fz = fx + fn * nx, fy + fn * ny, fz + fn * nz
        s[0] = ux
        s[1] = uy
        s[2] = uz
        s[9] = fx
        s[10] = fy
        s[11] = fz
        s[12] = fn
        s[14] = sqrt(tvx * tvx + tvy * tvy + tvz * tvz)
        # the wrench in the wheel frame: R^T f and e_l x R^T f
        gx = r00 * fx + r10 * fy + r20 * fz
        gy = r01 * fx + r11 * fy + r21 * fz
        gz = r02 * fx + r12 * fy + r22 * fz
        outs[i][:] = (
            gx,
            gy,
            gz,
            eyl * gz - ezl * gy,
            ezl * gx - exl * gz,
            exl * gy - eyl * gx,
        )
    return any_slide


class WheelContacts:
    """Contact state and forces of the six wheels.

    Args:
        ground: the terrain sampler.
        radii: true rolling radius of each wheel ``(6,)`` [m].
        params: the penalty parameters.

    The state is 25 numbers per wheel (:attr:`state`): the 15 a step writes, in two buffers
    (the simulator's compiled step, :class:`~athlete_opt.sim.kernel.PhysicsKernel`, reads one
    and writes the other, then :meth:`flip`), and a look-up cache (friction, terrain cell) that
    only table look-ups write; the law on floats (:meth:`step`, :meth:`compute`) updates
    both. The attributes ``u``, ``normal``, ``point``, ``force`` (``(6, 3)``), ``fn``,
    ``slip_speed``, ``mu``, ``sliding`` and ``slippery`` (``(6,)``) are copies built from it
    when read.
    """

    def __init__(self, ground: HeightField, radii: np.ndarray, params: ContactParams) -> None:
        self.ground = ground
        self.radii = np.array(radii, dtype=float)
        self._radii = self.radii.tolist()
        self.params = params
        g = ground
        self._prm = (
            g._res,
            g._ox,
            g._oy,
            g._cols - 1.0,
            g._rows - 1.0,
            params.stiffness,
            params.damping,
            params.tangential_stiffness,
            params.tangential_damping,
        )
        self._prm_dt: tuple[float, ...] = ()
        self._wrench = np.zeros((6, 6))
        # two buffers of the state a step writes (a compiled step reads one and writes the
        # other, ``flip``) and one of the look-up cache (friction and terrain cell)
        self._states = (np.zeros((6, _DYN)), np.zeros((6, _DYN)))
        self._cache = np.zeros((6, _STATE - _DYN))
        self._cur = 0
        self.reset()

    def reset(self) -> None:
        """Release every bristle and forget the last normals."""
        row = [0.0] * _STATE
        row[5] = 1.0  # normal (0, 0, 1)
        row[_MU] = 0.8
        row[_MUX] = math.inf
        row[_MUY] = math.inf
        row[19] = row[20] = -1  # no cell cached
        for s in self._states:
            s[:] = row[:_DYN]
        self._cache[:] = row[_DYN:]
        self._cur = 0
        self._wrench[:] = 0.0
        self.any_sliding = False

    @property
    def state(self) -> np.ndarray:
        """The contact state ``(6, 25)`` (a copy; the columns of ``_contact_law``)."""
        return np.hstack([self._states[self._cur], self._cache])

    def _set_state(self, rows: list[list[float]]) -> None:
        arr = np.array(rows)
        self._states[self._cur][:] = arr[:, :_DYN]
        self._cache[:] = arr[:, _DYN:]

    def flip(self) -> None:
        """Make the other state buffer current (after a step that wrote it: the kernel's)."""
        self._cur = 1 - self._cur

    def _cols(self, cols: slice | int) -> np.ndarray:
        if isinstance(cols, int) and cols >= _DYN:
            return self._cache[:, cols - _DYN].copy()
        return self._states[self._cur][:, cols].copy()

    @property
    def u(self) -> np.ndarray:
        """Bristle displacements ``(6, 3)`` [m], world frame (a new array)."""
        return self._cols(_U)

    @property
    def normal(self) -> np.ndarray:
        """Terrain normals under the wheels ``(6, 3)`` (a new array)."""
        return self._cols(_N)

    @property
    def point(self) -> np.ndarray:
        """Contact points ``(6, 3)`` [m] (a new array)."""
        return self._cols(_P)

    @property
    def force(self) -> np.ndarray:
        """Ground reactions ``(6, 3)`` [N], world frame (a new array)."""
        return self._cols(_F)

    @property
    def fn(self) -> np.ndarray:
        """Normal forces ``(6,)`` [N] (a new array)."""
        return self._cols(_FN)

    @property
    def slip_speed(self) -> np.ndarray:
        """Tangential speed of each contact's material point ``(6,)`` [m/s] (a new array)."""
        return self._cols(_SPEED)

    @property
    def mu(self) -> np.ndarray:
        """Friction coefficient under each wheel ``(6,)`` [-] (a new array)."""
        return self._cols(_MU)

    def inside(self, xmin: float, xmax: float, ymin: float, ymax: float) -> bool:
        """Whether every contact point lies in the box ``[xmin, xmax] x [ymin, ymax]`` [m]."""
        p = self._states[self._cur][:, 6:8].tolist()
        return all(xmin <= x <= xmax and ymin <= y <= ymax for x, y in p)

    def any_loaded(self, threshold: float) -> bool:
        """Whether a wheel's normal force exceeds ``threshold`` [N]."""
        return bool(self._states[self._cur][:, _FN].max() > threshold)

    def normal_force(self, leg: int) -> float:
        """Normal force on wheel ``leg`` [N]."""
        return self._states[self._cur].item(leg, _FN)

    def add_slide(self, slide: list[float], dt: float) -> None:
        """Add ``slip speed * dt`` to ``slide[i]`` for every sliding wheel ``i``."""
        for i, s in enumerate(self._states[self._cur].tolist()):
            if s[_SLIDE] != 0.0:
                slide[i] += s[_SPEED] * dt

    @property
    def sliding(self) -> np.ndarray:
        """Whether each wheel slides ``(6,)`` bool."""
        return self._cols(_SLIDE) != 0.0

    @property
    def slippery(self) -> np.ndarray:
        """Whether each wheel is on a slippery cell ``(6,)`` bool."""
        return self._cols(_SLIPPERY) != 0.0

    @property
    def forces(self) -> np.ndarray:
        """Ground reaction on each wheel ``(6, 3)`` [N], world frame."""
        return self.force

    @property
    def normal_forces(self) -> np.ndarray:
        """Normal force on each wheel ``(6,)`` [N]."""
        return self.fn

    @property
    def points(self) -> np.ndarray:
        """Contact (lowest rim) point of each wheel ``(6, 3)`` [m]."""
        return self.point

    @property
    def normals(self) -> np.ndarray:
        """Terrain normal under each wheel ``(6, 3)``."""
        return self.normal

    @property
    def bristles(self) -> np.ndarray:
        """Bristle (elastic tangential) displacement of each wheel ``(6, 3)`` [m]."""
        return self.u

    @property
    def friction(self) -> np.ndarray:
        """Friction coefficient under each wheel ``(6,)`` [-]."""
        return self.mu

    def set_dt(self, dt: float) -> None:
        """The time step [s] :meth:`step` integrates the bristles over."""
        self._prm_dt = (*self._prm, float(dt))

    def bind(self, placements: list, velocities: list, wrenches: list) -> None:
        """Tie :meth:`step` to Pinocchio objects: the simulator's tight loop.

        Args:
            placements: the six wheel joint placements (``pinocchio.SE3`` references into the
                forward-kinematics data, world frame).
            velocities: the six wheel body velocities (``pinocchio.Motion`` references, local).
            wrenches: the six external forces (``pinocchio.Force`` references) ABA reads.

        The law reads and writes them through numpy views of their memory (no conversion per
        step), so the references must stay valid (the same Pinocchio ``Data``).
        """
        self._rots = [m.rotation for m in placements]
        self._centres = [m.translation for m in placements]
        self._vels = [w.vector for w in velocities]
        self._outs = [f.vector for f in wrenches]
        for f in self._outs:
            f[:] = 0.0

    def step(self) -> None:
        """One physics step on the objects of :meth:`bind`.

        Their contact wrenches are set (in the wheel joints' local frames) and the bristles
        advance by the step of :meth:`set_dt`.
        """
        g = self.ground
        sts = self.state.tolist()
        self.any_sliding = _contact_law(
            self._rots,
            self._centres,
            self._vels,
            self._radii,
            g._z,
            g._mu,
            g._slipf,
            self._prm_dt,
            sts,
            self._outs,
        )
        self._set_state(sts)

    def compute(self, hom: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
        """Contact wrenches for one time step, and advance the bristles by ``dt``.

        The same law as :meth:`step`, on arrays (copies: the simulator's loop uses
        :meth:`bind` and :meth:`step`). It runs on Python floats: six contacts are too few for
        numpy, where each ufunc call costs about a microsecond.

        Args:
            hom: wheel joint placements ``(6, 4, 4)`` (homogeneous, world frame).
            vel: wheel body spatial velocities ``(6, 6)`` ``[v; w]`` in the wheel joint frames.
            dt: time step [s].

        Returns:
            ``(6, 6)`` wrenches ``[f; tau]`` on each wheel body about its joint origin, in the
            wheel joint's local frame (the same array every call: copy it to keep it).
        """
        g = self.ground
        hom = np.asarray(hom, dtype=float)
        vel = np.asarray(vel, dtype=float)
        w = self._wrench
        sts = self.state.tolist()
        self.any_sliding = _contact_law(
            [hom[i, :3, :3] for i in range(6)],
            [hom[i, :3, 3] for i in range(6)],
            [vel[i] for i in range(6)],
            self._radii,
            g._z,
            g._mu,
            g._slipf,
            (*self._prm, float(dt)),
            sts,
            [w[i] for i in range(6)],
        )
        self._set_state(sts)
        return w
