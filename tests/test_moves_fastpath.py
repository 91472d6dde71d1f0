"""The move planner's per-node fast paths return exactly what the plain computations return.

Each fast path is checked on the inputs a real plan hands it (an atlas ledge at 0 deg, its
nodes' stances, legs and targets, recorded while planning): the step timing that shares one
IK call per heading set between its wrap test and its timing, the lift height shared by
stances that differ only in another leg, and the chassis-shift QP with a per-stance memo
(its linearization, ground and reach rows looked up, not rebuilt).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import footholds
from athlete_opt.footholds.problem import StanceMemo, stance_bytes
from athlete_opt.moves import feasibility as feas


def _copy(st: ao.Stance) -> ao.Stance:
    """A new stance object with the same fields (bitwise)."""
    out = ao.Stance(st.chassis, st.feet, st.contacts, st.q, st.com, st.normals, st.robot)
    assert out is not st and stance_bytes(out) == stance_bytes(st)
    return out


def _plain_bound(robot, stance, leg, target, lift) -> float:
    """step_duration_bound as composed before the fast path: four separate IK paths."""
    up, swing = feas._step_lines(stance, leg, target, lift)
    headings = [feas.wheel_heading(robot, stance, leg)] + [
        stance.pose2.yaw + a for a in feas.STEP_HEADINGS
    ]
    if feas.wrist_wraps(robot, stance, leg, target, lift, headings):
        return math.inf
    t_swing = 0.0
    if swing is not None:
        t_swing = feas._path_time(robot, stance, leg, swing, None, 0.5)
        for t_h in feas._path_times(robot, stance, leg, swing, headings, 0.5):
            t_swing = max(t_swing, t_h)
    return 3.0 * feas._path_time(robot, stance, leg, up, None, 1.0) + t_swing + 2.5


@pytest.fixture(scope="module")
def robot() -> ao.AthleteModel:
    return ao.AthleteModel.load()


@pytest.fixture(scope="module")
def recorded(robot):
    """A 0.3 m ledge 4.1 m ahead planned; the lift-height and shift calls it made."""
    terrain = ao.Terrain.ledge(height=0.3, distance=4.1, size=(30.0, 24.0), center=(6.0, 0.0))
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, 7.6, 17)]
    lifts, shifts = [], []
    mp = pytest.MonkeyPatch()
    plain_lift, plain_shift = feas.step_lift_height, footholds.solve_shift

    def lift(robot_, st, leg, target):
        lifts.append((st, leg, np.array(target, dtype=float)))
        return plain_lift(robot_, st, leg, target)

    def shift(robot_, st, **kw):
        shifts.append((st, kw))
        return plain_shift(robot_, st, **kw)

    mp.setattr(feas, "step_lift_height", lift)
    mp.setattr(footholds, "solve_shift", shift)
    try:
        plan = ao.MovePlanner(robot, terrain).plan(stance, poses, max_moves=40, max_nodes=150)
    finally:
        mp.undo()
    assert plan.status is ao.Status.OK
    assert len(lifts) >= 5 and len(shifts) >= 4
    return terrain, lifts, shifts


def test_step_timing_shares_its_ik_exactly(robot, recorded) -> None:
    """step_duration_bound equals the four-path composition, bitwise, on every recorded step."""
    _, lifts, _ = recorded
    checked = 0
    for st, leg, target in lifts:
        heights = feas.LIFT_HEIGHTS if not st.contacts[leg] else feas.LIFT_HEIGHTS[:1]
        for lift in heights:
            feas._BOUNDS.clear()  # the fast path computed, not remembered
            fast = feas.step_duration_bound(robot, st, leg, target, lift)
            assert fast == _plain_bound(robot, st, leg, target, lift)
            up, swing = feas._step_lines(st, leg, target, lift)
            heads = [feas.wheel_heading(robot, st, leg), 0.3, -1.2]
            assert feas._wraps(
                feas._wrist_path(robot, st, leg, target, up, swing, heads)
            ) == feas.wrist_wraps(robot, st, leg, target, lift, heads)
            checked += 1
    assert checked >= 5


def test_lift_height_depends_on_the_legs_own_part_only(robot, recorded) -> None:
    """Stances with the same swing_key give the same lift height (a sibling's other leg moved)."""
    terrain, lifts, _ = recorded
    for st, leg, target in lifts[:4]:
        other = next(j for j in range(6) if j != leg and st.contacts[j])
        moved = st.with_foot(other, st.feet[other] + np.array([0.05, 0.02, 0.0]))
        assert feas.swing_key(robot, moved, leg) == feas.swing_key(robot, st, leg)
        assert not np.array_equal(moved.q, st.q)
        feas._BOUNDS.clear()
        fresh = feas.step_lift_height(robot, moved, leg, target)
        feas._BOUNDS.clear()
        assert fresh == feas.step_lift_height(robot, st, leg, target)
        # the planner's memo answers the sibling from the first stance's computation
        checks = feas.Feasibility(robot, terrain, ao.MovePlanner(robot, terrain).settings)
        assert checks.lift_height(st, leg, target) == fresh
        assert checks.lift_height(moved, leg, target) == fresh
        assert len(checks._lift_exact) == 1 and len(checks._lift) == 2
        # the leg's own foot moved: another key
        own = st.with_foot(leg, st.feet[leg] + np.array([0.03, 0.0, 0.0]))
        assert feas.swing_key(robot, own, leg) != feas.swing_key(robot, st, leg)


def test_shift_with_a_memo_is_the_solve_without(robot, recorded) -> None:
    """solve_shift with a StanceMemo gives bitwise the answer without, and the memo is used."""
    _, _, shifts = recorded
    memo = StanceMemo(size=64, by_value=True)  # as the planner keeps it
    for n, (st, kw) in enumerate(shifts):
        kw = {k: v for k, v in kw.items() if k != "memo"}
        plain = footholds.solve_shift(robot, st, **kw)
        if n % 2:  # another object with the same fields finds the entries too
            st = _copy(st)
        fast = footholds.solve_shift(robot, st, memo=memo, **kw)
        assert fast.status is plain.status
        assert fast.message == plain.message
        assert fast.iterations == plain.iterations
        assert np.array_equal(fast.shift, plain.shift)
        assert np.array_equal(fast.stance.q, plain.stance.q)
        assert fast.margin == plain.margin or (math.isnan(fast.margin) and math.isnan(plain.margin))
        if plain.problem is not None:
            for name in ("P", "q", "G", "h", "lb", "ub"):
                assert np.array_equal(getattr(fast.problem, name), getattr(plain.problem, name))
    assert memo.hits > 0


def test_support_margin_kept_on_the_stance_is_the_computed_one(robot, recorded) -> None:
    """The margin a stance keeps is the hull's signed distance of its own feet and CoM."""
    from athlete_opt.geometry import hull_signed_distance
    from athlete_opt.stability import support_margin

    _, lifts, _ = recorded
    for st, leg, _ in lifts[:6]:
        feet = st.feet[st.contacts, :2]
        plain = hull_signed_distance(feet, st.com.tolist())
        assert support_margin(st) == plain
        assert support_margin(st) == plain  # kept: the same answer
        # a stance derived from it (a leg's contact dropped) computes its own
        fewer = st.with_contacts([bool(c) and j != leg for j, c in enumerate(st.contacts)])
        assert support_margin(fewer) == hull_signed_distance(
            st.feet[fewer.contacts, :2], st.com.tolist()
        )
        # an explicit CoM is never the kept value
        com = st.com + np.array([0.3, 0.0, 0.0])
        assert support_margin(st, com) == hull_signed_distance(feet, com[:2])


def test_stance_memo_by_value_keys_on_every_field(robot, recorded) -> None:
    """A by-value memo answers an equal stance object; one bit off in any field is a miss."""
    _, lifts, _ = recorded
    st = lifts[0][0]
    memo = StanceMemo(size=8, by_value=True)
    calls = []
    assert memo.get(st, "k", lambda: calls.append(1) or 1.0) == 1.0
    assert memo.get(_copy(st), "k", lambda: calls.append(2) or 2.0) == 1.0
    assert calls == [1] and memo.hits == 1
    feet = st.feet.copy()
    feet[3, 0] = np.nextafter(feet[3, 0], np.inf)
    off = ao.Stance(st.chassis, feet, st.contacts, st.q, st.com, st.normals, robot)
    assert memo.get(off, "k", lambda: 3.0) == 3.0
    flags = ~st.contacts if st.contacts.all() else np.ones(6, bool)
    assert memo.get(st.with_contacts(flags), "k", lambda: 4.0) == 4.0
    # by object (the default): an equal object is another entry
    memo_id = StanceMemo(size=8)
    memo_id.get(st, "k", lambda: 1.0)
    assert memo_id.get(_copy(st), "k", lambda: 5.0) == 5.0
