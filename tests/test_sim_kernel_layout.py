"""The memory layout the compiled physics step reads (athlete_opt.sim.kernel.pinocchio_block).

The kernel reads Pinocchio's joint placements and velocities in place, as one ``(count,
stride)`` array; ``pinocchio_block`` must give exactly that view when the memory is laid out
so (checked on plain numpy buffers, and on Pinocchio's own ``Data`` after forward kinematics:
each row is the rotation column-major, then the translation), and refuse any other layout.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pinocchio as pin
import pytest

from athlete_opt.sim import Simulator
from athlete_opt.sim.kernel import pinocchio_block


def test_a_contiguous_layout_gives_a_view_of_the_same_memory():
    buf = np.arange(4 * 6, dtype=float)
    items = [(k, buf[6 * k : 6 * k + 6], 0) for k in range(4)]
    block = pinocchio_block(buf[0:6], 4, 6, items)
    assert block is not None and block.shape == (4, 6)
    assert np.array_equal(block, buf.reshape(4, 6))
    buf[13] = -1.0  # the same memory, not a copy
    assert block[2, 1] == -1.0
    block[3, 5] = 42.0
    assert buf[23] == 42.0


def test_any_other_layout_is_refused():
    buf = np.arange(40, dtype=float)
    shifted = [(k, buf[6 * k + (1 if k == 2 else 0) :][:6], 0) for k in range(4)]
    assert pinocchio_block(buf[0:6], 4, 6, shifted) is None  # element 2 is one double off
    strided = np.arange(80, dtype=float)[::2]  # every other double: not contiguous
    items = [(k, strided[6 * k : 6 * k + 6], 0) for k in range(4)]
    assert pinocchio_block(strided[0:6], 4, 6, items) is None
    # an offset inside the element is checked too
    assert pinocchio_block(buf[0:6], 4, 6, [(1, buf[9:12], 3)]) is not None
    assert pinocchio_block(buf[0:6], 4, 6, [(1, buf[9:12], 2)]) is None


def test_pinocchios_placements_are_rows_of_rotation_then_translation(robot):
    m = robot.model
    d = m.createData()
    q = pin.neutral(m)
    q[7:] = np.random.default_rng(2).uniform(-0.3, 0.3, m.nq - 7)
    pin.forwardKinematics(m, d, q)
    nj = m.njoints
    items = [(k, d.oMi[k].rotation, 0) for k in range(nj)]
    items += [(k, d.oMi[k].translation, 9) for k in range(nj)]
    block = pinocchio_block(d.oMi[0].rotation, nj, 12, items)
    if block is None:
        pytest.skip("this Pinocchio build does not lay out oMi contiguously (the floats run)")
    for k in (1, 5, nj - 1):
        rot = np.array(d.oMi[k].rotation)
        assert np.array_equal(block[k, :9], rot.ravel(order="F"))
        assert np.array_equal(block[k, 9:], np.array(d.oMi[k].translation))


def test_a_kernel_cannot_be_copied_or_pickled(robot, flat):
    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    if sim._kernel is None:
        pytest.skip("no compiled step on this Pinocchio build")
    for copier in (copy.copy, pickle.dumps):
        with pytest.raises(TypeError, match="cannot be copied"):
            copier(sim._kernel)
