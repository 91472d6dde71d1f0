"""The terrain B-spline look-up of the step NLP as a small compiled C loop (ctypes).

The generated ipopt solver reads the terrain's heights and slopes through a callback, about 25
times a step, at every stage's clearance points (a few hundred points a call). In numpy that is
about twenty vectorized operations on small arrays, about 1 ms a call; this C loop does the
same arithmetic (the uniform bicubic B-spline of
:class:`~athlete_opt.trajectory.solver.TerrainWindow`, de Boor 1978) in about 10 us. It is
compiled once per machine into the disk cache of :mod:`~athlete_opt.trajectory.compiled`
(``cc -O2``; ``ATHLETE_OPT_COMPILE=0`` turns it off). Without a compiler
:func:`spline_kernel` returns None and the caller keeps the numpy path; the two agree to
rounding (a few 1e-16 m: the sums run in another order).
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from athlete_opt.trajectory import compiled

__all__ = ["SOURCE", "evaluate", "spline_kernel"]

#: ``terrain_spline(table, w, ox, oy, cell, xy, k, out)``: ``out[3 p .. 3 p + 2]`` = height
#: [m] and slopes ``dz/dx``, ``dz/dy`` at point ``xy[2 p], xy[2 p + 1]`` [m] of the window with
#: ``w x w`` nodes from ``(ox, oy)`` every ``cell`` [m] (its cells' 16 control points each in
#: ``table``, see ``TerrainWindow.table``).
SOURCE = r"""
#include <math.h>

static void basis(double u, double *b, double *d) {
    double u2 = u * u, u3 = u2 * u, m = 1.0 - u;
    b[0] = m * m * m / 6.0;
    b[1] = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0;
    b[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
    b[3] = u3 / 6.0;
    d[0] = -m * m / 2.0;
    d[1] = (9.0 * u2 - 12.0 * u) / 6.0;
    d[2] = (-9.0 * u2 + 6.0 * u + 3.0) / 6.0;
    d[3] = u2 / 2.0;
}

void terrain_spline(const double *table, int w, double ox, double oy, double cell,
                    const double *xy, long k, double *out) {
    double top = (double)(w - 2);
    for (long p = 0; p < k; ++p) {
        double sx = (xy[2 * p] - ox) / cell, sy = (xy[2 * p + 1] - oy) / cell;
        double fx = floor(sx), fy = floor(sy);
        fx = fx > 0.0 ? (fx < top ? fx : top) : 0.0;
        fy = fy > 0.0 ? (fy < top ? fy : top) : 0.0;
        double bu[4], du[4], bv[4], dv[4];
        basis(sx - fx, bu, du);
        basis(sy - fy, bv, dv);
        const double *c = table + 16L * ((long)fx + (long)(w - 1) * (long)fy);
        double z = 0.0, zu = 0.0, zv = 0.0;
        for (int b = 0; b < 4; ++b) {
            const double *r = c + 4 * b;
            double row = r[0] * bu[0] + r[1] * bu[1] + r[2] * bu[2] + r[3] * bu[3];
            double drow = r[0] * du[0] + r[1] * du[1] + r[2] * du[2] + r[3] * du[3];
            z += row * bv[b];
            zu += drow * bv[b];
            zv += row * dv[b];
        }
        out[3 * p] = z;
        out[3 * p + 1] = zu / cell;
        out[3 * p + 2] = zv / cell;
    }
}
"""

_KERNEL: list[Any] = []  # [function or None], loaded once per process


def spline_kernel() -> Any:
    """The compiled ``terrain_spline`` (a ctypes function), or None without a C compiler."""
    if not _KERNEL:
        lib = compiled.compiled_library(SOURCE, "terrain-spline")
        fn = None
        if lib is not None:
            fn = lib.terrain_spline
            fn.restype = None
            fn.argtypes = [
                ctypes.c_void_p,
                ctypes.c_int,
                ctypes.c_double,
                ctypes.c_double,
                ctypes.c_double,
                ctypes.c_void_p,
                ctypes.c_long,
                ctypes.c_void_p,
            ]
        _KERNEL.append(fn)
    return _KERNEL[0]


def evaluate(fn: Any, window: Any, nodes: int, xy: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` ``(3 k,)`` from the points ``xy`` ``(2 k,)`` (x, y alternating) with ``fn``.

    ``window`` is a :class:`~athlete_opt.trajectory.solver.TerrainWindow` of ``nodes`` nodes a
    side; both arrays must be C-contiguous float64 (they are passed as pointers).
    """
    ox, oy = window.origin
    fn(
        window.table.ctypes.data,
        int(nodes),
        float(ox),
        float(oy),
        float(window.cell),
        xy.ctypes.data,
        xy.size // 2,
        out.ctypes.data,
    )
