"""Per-cell analysis of a terrain's grid: gradient, slope and roughness fields."""

from __future__ import annotations

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain._common import FloatArray, GridFields, _finite_float

__all__ = ["GridAnalysis"]


class GridAnalysis(GridFields):
    """The per-cell fields of :class:`~athlete_opt.terrain.Terrain` (a base of it, no state)."""

    __slots__ = ()

    def gradient_grid(self) -> tuple[FloatArray, FloatArray]:
        """Per-cell surface gradient by :func:`numpy.gradient` (central inside, one-sided at edges).

        Returns:
            ``(dz_dx, dz_dy)``, each ``(rows, cols)`` [m/m]; NaN next to unknown cells.
        """
        dz_dy, dz_dx = np.gradient(self._z, self._res)
        return dz_dx, dz_dy

    def slope_grid(self) -> FloatArray:
        """Per-cell slope angle [rad] from :meth:`gradient_grid`, ``(rows, cols)``."""
        gx, gy = self.gradient_grid()
        return np.arctan(np.hypot(gx, gy))

    def roughness(self, window: float = 0.5, min_known: float = 0.5) -> FloatArray:
        """Per-cell roughness [m]: residual std-dev of a least-squares plane over a window.

        For every cell, a plane ``z = a + b x + c y`` is fitted to the known cells of the square
        window of ``2k + 1`` cells per side around it, ``k = max(1, round(window / (2 res)))``
        (so the window's cell centres span ``window`` metres), truncated at the map border.
        The roughness is ``sqrt(sum(residual^2) / (n - 3))`` over the ``n`` known cells of the
        window: an unbiased estimate of the std-dev of noise around a plane. Slopes are thus not
        roughness; steps, rocks and noise are.

        The fit is closed-form from window sums of the moments of x, y and z (separable box
        filters, ``scipy.ndimage.correlate1d``), so a 400 x 400 grid takes a few tens of
        milliseconds. Residual variances below 1e-12 of the window's height variance (rounding
        error) are reported as 0, so exact planes and steps-free windows give exactly 0.

        Args:
            window: side of the square window [m], > 0.
            min_known: fraction of the window's on-map cells that must be known [-], in (0, 1];
                1.0 makes any unknown cell in the window give NaN.

        Returns:
            ``(rows, cols)`` roughness [m]; NaN at unknown cells, where less than ``min_known``
            of the window is known, and where the known cells do not determine a plane.

        Raises:
            InvalidInput: if ``window`` or ``min_known`` is out of range.
        """
        from scipy.ndimage import correlate1d

        window = _finite_float(window, "window [m]", positive=True)
        min_known = _finite_float(min_known, "min_known", positive=True)
        if min_known > 1.0:
            raise InvalidInput(f"min_known must be in (0, 1], got {min_known}")
        k = max(1, int(round(window / (2.0 * self._res))))
        size = 2 * k + 1
        rows, cols = self.shape
        known = self._known
        m = known.astype(float)
        cy, cx = np.mgrid[0:rows, 0:cols].astype(float)
        cx -= 0.5 * (cols - 1)
        cy -= 0.5 * (rows - 1)
        # Removing any global plane changes no local plane-fit residual but improves conditioning.
        z = np.where(known, self._z, 0.0)
        a = np.stack([np.ones(int(known.sum())), cx[known], cy[known]], axis=1)
        coef = np.linalg.lstsq(a, self._z[known], rcond=None)[0]
        z = np.where(known, z - (coef[0] + coef[1] * cx + coef[2] * cy), 0.0)
        x = cx * m
        y = cy * m

        ones = np.ones(size)

        def box(arr: FloatArray) -> FloatArray:
            # Direct window sums: unlike a running sum, the error does not grow with the grid.
            rows_summed = correlate1d(arr, ones, axis=0, mode="constant", cval=0.0)
            return correlate1d(rows_summed, ones, axis=1, mode="constant", cval=0.0)

        s1 = box(m)
        on_map = box(np.ones_like(m))
        with np.errstate(divide="ignore", invalid="ignore"):
            mx, my, mz = box(x) / s1, box(y) / s1, box(z) / s1
            cxx = box(x * cx) / s1 - mx * mx
            cyy = box(y * cy) / s1 - my * my
            cxy = box(x * cy) / s1 - mx * my
            cxz = box(x * z) / s1 - mx * mz
            cyz = box(y * z) / s1 - my * mz
            czz = box(z * z) / s1 - mz * mz
            det = cxx * cyy - cxy * cxy
            b = (cyy * cxz - cxy * cyz) / det
            c = (cxx * cyz - cxy * cxz) / det
            var = czz - b * cxz - c * cyz
            # Residuals below 1e-12 of the window's height variance are rounding: flush them.
            var = np.where(var <= 1e-12 * czz, 0.0, var)
            n = np.rint(s1)
            out = np.sqrt(var * n / (n - 3.0))
        ok = known & (n > 3.0) & (det > 1e-9) & (s1 >= min_known * on_map - 1e-12)
        return np.where(ok, out, np.nan)
