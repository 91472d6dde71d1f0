"""The explicit forces of one physics step as one compiled expression graph (CasADi SX).

The simulator's step is ``a = ABA(q, v, tau, f_ext)`` and a semi-implicit Euler step, with the
wheel contact wrenches ``f_ext`` (:mod:`athlete_opt.sim.contacts`) and the servo torques ``tau``
(:mod:`athlete_opt.sim.servos`) worked out before ABA. Written on Python floats those two laws
cost about as much as the rest of the step together: Python's per-operation overhead, not the
arithmetic (six wheels of ~150 operations each, 42 servos). :class:`PhysicsKernel` traces the
*same* operations, in the same order, into one CasADi ``SX`` function and evaluates it through
CasADi's low-overhead ``FunctionBuffer`` on buffers fixed once:

* inputs: the joint placements ``oMi`` and body velocities ``v`` of Pinocchio's ``Data``
  (read in place: their memory is contiguous, one placement every 12 doubles -- the rotation
  column-major then the translation --, one velocity every 6; checked when the kernel is
  built), the contact state and its look-up cache, the contact and terrain parameters,
  ``q``, ``v`` and the servo tick's coefficients;
* outputs: the new contact state, the six wheel wrenches (written in place into the
  ``StdVec_Force`` ABA reads), the torque vector, the saturation mask and flags.

The contact law picks the terrain cell under each wheel from a per-wheel cache (the bilinear
form of the last cell) and re-reads the friction coefficient when the contact point moved more
than 2 cm; both are table look-ups the graph cannot do. The graph therefore *flags* a wheel
whose point left its cached cell (or whose friction must be re-read); :meth:`PhysicsKernel.step`
then updates that cache in Python and, if a number the evaluation used changed, evaluates
again (the state in is untouched, so the evaluation is repeatable). A wheel rolling at
0.25 m/s over 5 cm cells crosses a cell every 200 steps, and on flat ground or uniform friction
the look-up changes nothing the step used. The result is the law on floats' to rounding (the
same IEEE operations in the same order; the clamps as ``fmin`` / ``fmax``, which differ at most
in the sign of a zero): the tests compare the two, step by step and over whole commands.

Branches become ``if_else`` (both sides evaluated, one kept): the law is branch-free arithmetic
plus the two look-ups above. Building the graph takes ~0.1 s; it is built once per robot
structure (the wheel joints and the sizes) and cached, every number a simulator sets (terrain
origin and resolution, contact gains, radii, ``dt``, servo gains and limits) being an input.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import pinocchio as pin

from athlete_opt.sim.contacts import bilinear_form, cell_of, friction_at, rim_velocity

if TYPE_CHECKING:
    from athlete_opt.sim.contacts import WheelContacts

__all__ = ["PhysicsKernel", "pinocchio_block"]

NS = 25  # contact state per wheel, see athlete_opt.sim.contacts
ND = 15  # of which a step writes the first ND (the rest: the look-up cache)
NP = 16  # contact parameters: res, ox, oy, cmax, rmax, K, D, K_t, D_t, dt, radii (6)
NF = 15  # flags: any look-up, any saturated, any sliding, cell miss (6), friction miss (6)


def _wheel(
    mm: ca.SX, vv: ca.SX, s: list, prm: list, rad: ca.SX, j: int
) -> tuple[list, list, ca.SX, ca.SX, ca.SX]:
    """One wheel of :func:`athlete_opt.sim.contacts._contact_law`, traced.

    Returns the new state (its first ``ND`` numbers), the wrench (6), the cell-miss,
    friction-miss and sliding flags. A branch of the law becomes ``if_else`` or, where the
    result is the same number, ``fmin`` / ``fmax`` (clamps: they differ at most in the sign
    of a zero).
    """
    res, ox, oy, cmax, rmax, k, dmp, kt, dtn, dt = prm
    b = 12 * j
    r00, r10, r20, r01, r11, r21, r02, r12, r22 = (mm[b + i] for i in range(9))
    cx, cy, cz = mm[b + 9], mm[b + 10], mm[b + 11]
    nx, ny, nz = s[3], s[4], s[5]
    lx = r00 * nx + r10 * ny + r20 * nz
    lz = r02 * nx + r12 * ny + r22 * nz
    dn = ca.sqrt(lx * lx + lz * lz)
    flat = dn < 1e-9
    sc = -rad / dn
    exl = ca.if_else(flat, r20 * -rad, sc * lx)
    eyl = ca.if_else(flat, r21 * -rad, 0.0)
    ezl = ca.if_else(flat, r22 * -rad, sc * lz)
    ex = ca.if_else(flat, 0.0, r00 * exl + r02 * ezl)
    ey = ca.if_else(flat, 0.0, r10 * exl + r12 * ezl)
    ez = ca.if_else(flat, -rad, r20 * exl + r22 * ezl)
    px, py, pz = cx + ex, cy + ey, cz + ez
    fc = ca.fmin(ca.fmax((px - ox) / res, 0.0), cmax)
    fr = ca.fmin(ca.fmax((py - oy) / res, 0.0), rmax)
    c0 = ca.fmin(ca.floor(fc), cmax - 1.0)  # int(fc), one less on the last grid line
    r0 = ca.fmin(ca.floor(fr), rmax - 1.0)
    cell_miss = ca.logic_or(c0 != s[19], r0 != s[20])
    tx, ty = fc - s[19], fr - s[20]
    bz, bx, by, bxy = s[21], s[22], s[23], s[24]
    h = bz + tx * bx + ty * by + tx * ty * bxy
    gx = (bx + ty * bxy) / res
    gy = (by + tx * bxy) / res
    inv = 1.0 / ca.sqrt(1.0 + gx * gx + gy * gy)
    nx, ny, nz = -gx * inv, -gy * inv, inv
    pen = (h - pz) * nz
    on = pen > 0.0
    rot = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
    vx, vy, vz = rim_velocity(rot, [vv[6 * j + i] for i in range(6)], (exl, eyl, ezl))
    vn = vx * nx + vy * ny + vz * nz
    tvx, tvy, tvz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    fn = ca.fmax(k * pen - dmp * vn, 0.0)
    mu_miss = ca.logic_and(on, ca.logic_or(ca.fabs(px - s[17]) > 0.02, ca.fabs(py - s[18]) > 0.02))
    ux, uy, uz = s[0] + tvx * dt, s[1] + tvy * dt, s[2] + tvz * dt
    un = ux * nx + uy * ny + uz * nz
    ux, uy, uz = ux - un * nx, uy - un * ny, uz - un * nz
    fx, fy, fz = -kt * ux - dtn * tvx, -kt * uy - dtn * tvy, -kt * uz - dtn * tvz
    fmag = ca.sqrt(fx * fx + fy * fy + fz * fz)
    cap = s[15] * fn
    slide = fmag > cap
    scale = ca.if_else(slide, cap / fmag, 1.0)  # x * 1.0 is x
    fx, fy, fz = fx * scale, fy * scale, fz * scale
    ux = ca.if_else(slide, -fx / kt, ux)
    uy = ca.if_else(slide, -fy / kt, uy)
    uz = ca.if_else(slide, -fz / kt, uz)
    fx, fy, fz = fx + fn * nx, fy + fn * ny, fz + fn * nz
    speed = ca.sqrt(tvx * tvx + tvy * tvy + tvz * tvz)
    wx = r00 * fx + r10 * fy + r20 * fz
    wy = r01 * fx + r11 * fy + r21 * fz
    wz = r02 * fx + r12 * fy + r22 * fz
    wrench = [wx, wy, wz, eyl * wz - ezl * wy, ezl * wx - exl * wz, exl * wy - eyl * wx]
    wrench = [ca.if_else(on, w, 0.0) for w in wrench]
    live = [ux, uy, uz, nx, ny, nz, px, py, pz, fx, fy, fz, fn, slide, speed]
    out = [v if 3 <= i < 9 else ca.if_else(on, v, 0.0) for i, v in enumerate(live)]
    return out, wrench, cell_miss, mu_miss, ca.logic_and(on, slide)


@lru_cache(maxsize=8)
def _function(njoints: int, wheels: tuple[int, ...], nq: int, nv: int) -> ca.Function:
    """The step function for a model of this structure (see the module docstring)."""
    nj = nv - 6
    mm = ca.SX.sym("oMi", 12 * njoints)
    vv = ca.SX.sym("v_joints", 6 * njoints)
    ss = ca.SX.sym("state", ND * 6)
    cache = ca.SX.sym("cache", (NS - ND) * 6)
    pp = ca.SX.sym("params", NP)
    q = ca.SX.sym("q", nq)
    v = ca.SX.sym("v", nv)
    sv = ca.SX.sym("servo", 6 * nj + 1)
    prm = [pp[i] for i in range(10)]
    states, wrenches, cell, fric, slid = [], [], [], [], []
    for i, j in enumerate(wheels):
        s = [ss[ND * i + c] for c in range(ND)] + [cache[(NS - ND) * i + c] for c in range(NS - ND)]
        out, wrench, cm, fm, sld = _wheel(mm, vv, s, prm, pp[10 + i], j)
        states += out
        wrenches.append(ca.vertcat(*wrench))
        cell.append(cm)
        fric.append(fm)
        slid.append(sld)
    # the servo law of ServoTick.torque: c1 k + c0 - kp q - (kp dt + kd) v, clipped
    c0, c1, kp, kdd, lim, neg = (sv[i * nj : (i + 1) * nj] for i in range(6))
    kk = sv[6 * nj]
    te = c1 * kk + c0 - kp * q[7:] - kdd * v[6:]
    sat = ca.fabs(te) >= lim
    te = ca.fmax(ca.fmin(te, lim), neg)
    tau = ca.vertcat(ca.SX.zeros(6), te)
    n_look = sum(cell) + sum(fric)
    flags = ca.vertcat(n_look > 0, ca.sum1(sat) > 0, sum(slid) > 0, *cell, *fric)
    outs = [ca.vertcat(*states), *wrenches, tau, sat, flags]
    names = ["state_next", *(f"wrench_{i}" for i in range(len(wheels))), "tau", "saturated"]
    return ca.Function(
        "physics_step",
        [mm, vv, ss, cache, pp, q, v, sv],
        [ca.densify(e) for e in outs],
        ["oMi", "v_joints", "state", "cache", "params", "q", "v", "servo"],
        [*names, "flags"],
    )


def pinocchio_block(first: np.ndarray, count: int, stride: int, items: list) -> np.ndarray | None:
    """A ``(count, stride)`` float array over Pinocchio's memory, or None if not contiguous.

    Args:
        first: a numpy view of the first element's data (``oMi[0].rotation``, ``v[0].vector``).
        count: number of elements.
        stride: doubles per element.
        items: ``(k, view, offset)``: element ``k``'s view is expected ``offset`` doubles into
            its block (checks the layout the array assumes).
    """
    base = first.__array_interface__["data"][0]
    for k, view, off in items:
        if not (view.flags.c_contiguous or view.flags.f_contiguous):
            return None
        if view.__array_interface__["data"][0] != base + 8 * (stride * k + off):
            return None
    raw = (ctypes.c_double * (count * stride)).from_address(base)
    return np.frombuffer(raw, dtype=float).reshape(count, stride)


class PhysicsKernel:
    """The contact and servo laws of one physics step on a simulator's buffers.

    Args:
        model: the Pinocchio model (its ``njoints``, ``nq``, ``nv``).
        data: the ``Data`` whose kinematics the step reads (``oMi``, ``v``; read in place).
        fext: the external forces ABA reads (written in place).
        wheels: the six wheel joint ids.
        params: ``(16,)`` contact parameters ``(res, ox, oy, cols - 1, rows - 1, K, D, K_t,
            D_t, dt, radii...)``.
        servo: ``(6 nj + 1,)`` servo buffer ``[c0, c1, kp, kp dt + kd, limit, -limit, k]``
            (the caller sets ``c0``, ``c1`` per tick and ``k`` per step).
        q, v: the configuration and velocity buffers the step reads (updated in place by the
            caller).
        tau: ``(nv,)`` torque buffer the step writes.
        states: two ``(6, 15)`` buffers of the contact state a step writes (it reads one and
            writes the other).
        cache: ``(6, 10)`` the contact look-up cache (friction, terrain cell), read.

    Raises:
        ValueError: Pinocchio's data is not laid out as the kernel reads it (use the law on
            floats instead).
    """

    def __init__(
        self,
        model: pin.Model,
        data: pin.Data,
        fext: pin.StdVec_Force,
        wheels: list[int],
        params: np.ndarray,
        servo: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        states: tuple[np.ndarray, np.ndarray],
        cache: np.ndarray,
    ) -> None:
        nj = model.njoints
        rot = [(k, data.oMi[k].rotation, 0) for k in range(nj)]
        trans = [(k, data.oMi[k].translation, 9) for k in range(nj)]
        self.oMi = pinocchio_block(data.oMi[0].rotation, nj, 12, rot + trans)
        self.vel = pinocchio_block(
            data.v[0].vector, nj, 6, [(k, data.v[k].vector, 0) for k in range(nj)]
        )
        self.forces = pinocchio_block(
            fext[0].vector, nj, 6, [(k, fext[k].vector, 0) for k in range(nj)]
        )
        if self.oMi is None or self.vel is None or self.forces is None:
            raise ValueError("Pinocchio's data is not contiguous as the kernel reads it")
        if not data.oMi[0].rotation.flags.f_contiguous:
            raise ValueError("Pinocchio's rotations are not column-major")
        f = _function(nj, tuple(wheels), model.nq, model.nv)
        self.flags = np.zeros(NF)
        self.saturated = np.zeros(model.nv - 6)
        self._keep = (data, fext)  # the memory the buffers point into
        self._evals = []
        wrenches = [self.forces[j] for j in wheels]
        for a, b in ((0, 1), (1, 0)):
            buf, ev = f.buffer()
            ins = (self.oMi, self.vel, states[a], cache, params, q, v, servo)
            outs = (states[b], *wrenches, tau, self.saturated, self.flags)
            for i, arr in enumerate(ins):
                buf.set_arg(i, memoryview(arr.reshape(-1)))
            for i, arr in enumerate(outs):
                buf.set_res(i, memoryview(arr.reshape(-1)))
            self._evals.append((buf, ev))

    def __reduce__(self) -> tuple:
        raise TypeError(
            "a PhysicsKernel reads and writes one Pinocchio Data's memory and cannot be copied "
            "or pickled: build a new Simulator instead of copying one"
        )

    def step(self, contacts: WheelContacts) -> None:
        """One step's contact wrenches, torques and contact state (``contacts`` flipped).

        Reads the current state buffer of ``contacts`` and writes the other; a wheel whose
        cached terrain cell or friction coefficient is stale has it looked up (into the
        cache) and the step is evaluated again.
        """
        cur = contacts._cur
        self._evals[cur][1]()
        if self.flags[0]:
            self._look_up(contacts, cur)
        contacts._cur = 1 - cur

    def _look_up(self, contacts: WheelContacts, cur: int) -> None:
        """Refresh the flagged cells and friction coefficients; evaluate again if needed.

        Cells first (the penetration, hence the friction flags, need them), then the friction.
        A look-up that changes no number the evaluation used keeps its outputs (bitwise what a
        new evaluation gives): on flat or uniformly sloped ground most cells are alike, and
        the friction of most maps is uniform.
        """
        g = contacts.ground
        prm = contacts._prm
        size = (int(prm[3]) + 1, int(prm[4]) + 1)  # columns, rows
        cache, s_out = contacts._cache, contacts._states[1 - cur]
        fl = self.flags.tolist()
        for _ in range(2):
            if not fl[0]:
                return
            changed = False
            for i in range(6):
                if fl[3 + i]:
                    old = cache[i, 4:10].tolist()
                    c0, r0, _, _ = cell_of(s_out.item(i, 6), s_out.item(i, 7), *prm[:5])
                    new = bilinear_form(g._z, c0, r0)
                    cache[i, 4:10] = new
                    _, _, _, bx, by, bxy = new
                    # the step read the old cell's form at the point's place in the old cell
                    changed = changed or (
                        new[2:] != tuple(old[2:])
                        or (c0 != old[0] and (bx != 0.0 or bxy != 0.0))
                        or (r0 != old[1] and (by != 0.0 or bxy != 0.0))
                    )
            if changed:  # the friction flags depend on the penetration: evaluate again
                self._evals[cur][1]()
                fl = self.flags.tolist()
                continue
            for i in range(6):
                if fl[9 + i]:
                    px, py = s_out.item(i, 6), s_out.item(i, 7)
                    mu, slip = friction_at(g._mu, g._slipf, px, py, *prm[:3], *size)
                    changed = changed or mu != cache.item(i, 0)
                    cache[i, 0:4] = (mu, slip, px, py)
            if changed:
                self._evals[cur][1]()  # the cells are right: no look-up is left
            return
        raise RuntimeError("the contact look-ups did not settle")  # p does not depend on them
