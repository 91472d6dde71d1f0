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
from dataclasses import dataclass

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain import Terrain

__all__ = ["ContactParams", "HeightField", "WheelContacts"]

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
            if not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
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
        # nested lists for fast scalar access in the contact loop
        self._zl = self._z.tolist()
        self._mul = self._mu.tolist()
        self._slipl = self._slip.tolist()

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


class WheelContacts:
    """Contact state and forces of the six wheels.

    Args:
        ground: the terrain sampler.
        radii: true rolling radius of each wheel ``(6,)`` [m].
        params: the penalty parameters.

    The state is kept in Python lists (see :meth:`compute`); the properties return numpy
    copies.
    """

    def __init__(self, ground: HeightField, radii: np.ndarray, params: ContactParams) -> None:
        self.ground = ground
        self.radii = [float(r) for r in np.asarray(radii, dtype=float)]
        self.params = params
        self._k = params.stiffness
        self._d = params.damping
        self._kt = params.tangential_stiffness
        self._dt = params.tangential_damping
        self.reset()

    def reset(self) -> None:
        """Release every bristle and forget the last normals."""
        self.u = [_ZERO3] * 6
        self.normal = [(0.0, 0.0, 1.0)] * 6
        self.point = [_ZERO3] * 6
        self.force = [_ZERO3] * 6
        self.fn = [0.0] * 6
        self.sliding = [False] * 6
        self.slip_speed = [0.0] * 6
        self.mu = [0.8] * 6
        self.slippery = [False] * 6
        self._mu_xy = [(math.inf, math.inf)] * 6
        self._wrench = [_ZERO6] * 6
        self.any_sliding = False

    @property
    def forces(self) -> np.ndarray:
        """Ground reaction on each wheel ``(6, 3)`` [N], world frame."""
        return np.array(self.force)

    @property
    def normal_forces(self) -> np.ndarray:
        """Normal force on each wheel ``(6,)`` [N]."""
        return np.array(self.fn)

    @property
    def points(self) -> np.ndarray:
        """Contact (lowest rim) point of each wheel ``(6, 3)`` [m]."""
        return np.array(self.point)

    @property
    def normals(self) -> np.ndarray:
        """Terrain normal under each wheel ``(6, 3)``."""
        return np.array(self.normal)

    @property
    def bristles(self) -> np.ndarray:
        """Bristle (elastic tangential) displacement of each wheel ``(6, 3)`` [m]."""
        return np.array(self.u)

    @property
    def friction(self) -> np.ndarray:
        """Friction coefficient under each wheel ``(6,)`` [-]."""
        return np.array(self.mu)

    def compute(self, hom: list, vel: list, dt: float) -> np.ndarray:
        """Contact wrenches for one time step, and advance the bristles by ``dt``.

        Written with Python scalars, wheel by wheel: for six contacts this is about four times
        faster than the same arithmetic on ``(6, 3)`` numpy arrays (measured: ~25 us vs ~110 us
        per step), and the contact model is the largest cost of a step after ABA.

        Args:
            hom: wheel joint placements, six nested lists ``4 x 4`` (homogeneous, world frame).
            vel: wheel body spatial velocities, six lists ``[v; w]`` in the wheel joint frames.
            dt: time step [s].

        Returns:
            ``(6, 6)`` wrenches ``[f; tau]`` on each wheel body about its joint origin, in the
            wheel joint's local frame.
        """
        g = self.ground
        zg, res, ox, oy = g._zl, g._res, g._ox, g._oy
        cmax, rmax = g._cols - 1.0, g._rows - 1.0
        k, dmp, kt, dtn = self._k, self._d, self._kt, self._dt
        normal, u, point, force = self.normal, self.u, self.point, self.force
        fn_out, slide_out, speed_out = self.fn, self.sliding, self.slip_speed
        out = self._wrench
        any_slide = False
        for i in range(6):
            h0, h1, h2 = hom[i][0], hom[i][1], hom[i][2]
            r00, r01, r02, cx = h0[0], h0[1], h0[2], h0[3]
            r10, r11, r12, cy = h1[0], h1[1], h1[2], h1[3]
            r20, r21, r22, cz = h2[0], h2[1], h2[2], h2[3]
            nx, ny, nz = normal[i]
            na = nx * r01 + ny * r11 + nz * r21
            dx, dy, dz = nx - na * r01, ny - na * r11, nz - na * r21
            dn = math.sqrt(dx * dx + dy * dy + dz * dz)
            if dn < 1e-9:
                dx, dy, dz, dn = 0.0, 0.0, 1.0, 1.0
            sc = -self.radii[i] / dn
            ex, ey, ez = sc * dx, sc * dy, sc * dz  # p - c
            px, py, pz = cx + ex, cy + ey, cz + ez
            # bilinear height and gradient of the cell under p (border cells extend)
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
            tx, ty = fc - c0, fr - r0
            row0, row1 = zg[r0], zg[r0 + 1]
            z00, z01, z10, z11 = row0[c0], row0[c0 + 1], row1[c0], row1[c0 + 1]
            h = (1.0 - ty) * ((1.0 - tx) * z00 + tx * z01) + ty * ((1.0 - tx) * z10 + tx * z11)
            gx = ((1.0 - ty) * (z01 - z00) + ty * (z11 - z10)) / res
            gy = ((1.0 - tx) * (z10 - z00) + tx * (z11 - z01)) / res
            inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
            nx, ny, nz = -gx * inv, -gy * inv, inv
            normal[i] = (nx, ny, nz)
            point[i] = (px, py, pz)
            pen = (h - pz) * nz
            if pen <= 0.0:
                if fn_out[i] != 0.0 or u[i] != _ZERO3:
                    u[i] = _ZERO3
                    force[i] = _ZERO3
                    fn_out[i] = 0.0
                    slide_out[i] = False
                    speed_out[i] = 0.0
                    out[i] = _ZERO6
                continue
            # material-point velocity: R v_l + (R w_l) x (p - c)
            vl0, vl1, vl2, wl0, wl1, wl2 = vel[i]
            wx = r00 * wl0 + r01 * wl1 + r02 * wl2
            wy = r10 * wl0 + r11 * wl1 + r12 * wl2
            wz = r20 * wl0 + r21 * wl1 + r22 * wl2
            vx = r00 * vl0 + r01 * vl1 + r02 * vl2 + wy * ez - wz * ey
            vy = r10 * vl0 + r11 * vl1 + r12 * vl2 + wz * ex - wx * ez
            vz = r20 * vl0 + r21 * vl1 + r22 * vl2 + wx * ey - wy * ex
            vn = vx * nx + vy * ny + vz * nz
            tvx, tvy, tvz = vx - vn * nx, vy - vn * ny, vz - vn * nz
            fn = k * pen - dmp * vn
            if fn < 0.0:
                fn = 0.0
            # friction coefficient of the cell (re-read when the contact moved > 2 cm)
            mxy = self._mu_xy[i]
            if abs(px - mxy[0]) > 0.02 or abs(py - mxy[1]) > 0.02:
                cc = int(round((px - ox) / res))
                rr = int(round((py - oy) / res))
                cc = 0 if cc < 0 else (g._cols - 1 if cc > g._cols - 1 else cc)
                rr = 0 if rr < 0 else (g._rows - 1 if rr > g._rows - 1 else rr)
                self.mu[i] = g._mul[rr][cc]
                self.slippery[i] = g._slipl[rr][cc]
                self._mu_xy[i] = (px, py)
            ux, uy, uz = u[i]
            ux, uy, uz = ux + tvx * dt, uy + tvy * dt, uz + tvz * dt
            un = ux * nx + uy * ny + uz * nz
            ux, uy, uz = ux - un * nx, uy - un * ny, uz - un * nz
            fx, fy, fz = -kt * ux - dtn * tvx, -kt * uy - dtn * tvy, -kt * uz - dtn * tvz
            fmag = math.sqrt(fx * fx + fy * fy + fz * fz)
            cap = self.mu[i] * fn
            sliding = fmag > cap
            if sliding:
                s = cap / fmag
                fx, fy, fz = fx * s, fy * s, fz * s
                ux, uy, uz = -fx / kt, -fy / kt, -fz / kt
                any_slide = True
            u[i] = (ux, uy, uz)
            fx, fy, fz = fx + fn * nx, fy + fn * ny, fz + fn * nz
            force[i] = (fx, fy, fz)
            fn_out[i] = fn
            slide_out[i] = sliding
            speed_out[i] = math.sqrt(tvx * tvx + tvy * tvy + tvz * tvz)
            # torque about c: (p - c) x f; then both to the local frame (R^T)
            mx, my, mz = ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx
            out[i] = (
                r00 * fx + r10 * fy + r20 * fz,
                r01 * fx + r11 * fy + r21 * fz,
                r02 * fx + r12 * fy + r22 * fz,
                r00 * mx + r10 * my + r20 * mz,
                r01 * mx + r11 * my + r21 * mz,
                r02 * mx + r12 * my + r22 * mz,
            )
        self.any_sliding = any_slide
        return out
