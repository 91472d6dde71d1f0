"""The search's owed-feet rules on real atlas ledges, checked against geometry computed here.

A foot is *owed* a step when it is further behind its place at the plan's end than the
settle tolerance plus the progress left (a roll moves it at most that far). A chassis shift
moves no foot but uses up progress, so it is the one move that makes feet owed; the search
then tries that foot's step before the shift (nothing is dropped, only reordered). The
dead-roll memo tells rolls apart by the feet they leave owed: a roll whose subtree failed
because a foot was left behind is tried again once that foot has stepped, and that subtree
is solvable (the memo without that distinction pruned a feasible subtree).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

import athlete_opt as ao
import athlete_opt.moves.search as search
from athlete_opt import commands as cmd
from athlete_opt.moves import MovePlanner
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.settings import MoveBudget
from tests.test_moves_search import atlas_problem

TOL = 0.6  # the planner's default settle tolerance [m]


def owed_here(robot, poses, stance, s):
    """The owed feet, from the straight chassis poses: x-lag behind the last hexagon."""
    place = robot.nominal_foot_xy(poses[-1])
    lag = place[:, 0] - stance.feet[:, 0]  # the poses run along +x
    left = poses[-1].x - poses[0].x - s
    return {int(i) for i in np.flatnonzero(lag > TOL + max(0.0, left) + 1e-9)}


def lifts(robot, stance, leg, margin=0.1, ratio=0.7):
    """``leg`` can be lifted: scipy's hull of the other feet keeps the CoM ``margin`` [m]
    inside, and the best contact forces stay within ``ratio`` of every torque limit."""
    if not stance.contacts[leg]:
        return True
    swing = stance.with_contacts([bool(c) and i != leg for i, c in enumerate(stance.contacts)])
    pts = swing.feet[swing.contacts, :2]
    hull = ConvexHull(pts)
    inside = -(hull.equations[:, :2] @ swing.com[:2] + hull.equations[:, 2])
    if float(inside.min()) < margin - 1e-9:
        return False
    fr = ao.stability.contact_forces(robot, swing, mu=0.5)
    return fr.status is ao.Status.OK and fr.max_utilization <= ratio + 1e-9


def test_a_shift_that_strands_a_foot_goes_after_that_foots_step(robot, monkeypatch):
    # On a 0.4 m drop met at 30 deg the chassis reaches the edge with feet still to step;
    # a forward shift there leaves some of them owed a step and unable to lift. Every node's
    # moves come out of the reordering in the generator's order but for such shifts, each a
    # shift leaving a foot newly owed (computed here from the poses) that cannot be lifted
    # after it (scipy's hull, the contact-force QP), which comes right after that foot's
    # step (or once the generator ran dry).
    t, st, poses = atlas_problem(robot, -0.4, 4.1, 30.0)
    seen = []
    real = search.steps_before_stranding

    def spy(moves, robot_, node, path, tol, liftable):
        given, out = [], []
        seen.append((node, given, out))

        def tap():
            for m in moves:
                given.append(m)
                yield m

        for m in real(tap(), robot_, node, path, tol, liftable):
            out.append(m)
            yield m

    monkeypatch.setattr(search, "steps_before_stranding", spy)
    plan = MovePlanner(robot, t).plan(st, poses, max_moves=40, max_nodes=40)
    assert plan.status is ao.Status.OK, plan.failed_goal
    held = 0
    for node, given, out in seen:
        # nothing made up; at most the moves still held when the search left the node
        assert all(any(m is g for g in given) for m in out)
        order = [next(i for i, g in enumerate(given) if g is m) for m in out]
        for k, m in enumerate(out):
            if not any(order[j] > order[k] for j in range(k)):
                continue  # not moved behind a move yielded after it
            held += 1
            assert any(isinstance(c, cmd.ShiftChassis) for c in m.commands)
            stepped = {c.leg for c in m.commands if isinstance(c, cmd.Step)}
            stranded = owed_here(robot, poses, m.stances[-1], m.s_after) - owed_here(
                robot, poses, node.stance, node.s
            )
            # ... and one of those feet cannot be lifted from the shifted stance
            assert any(not lifts(robot, m.stances[-1], leg) for leg in stranded - stepped)
            # released by a step of a foot it strands, or once the generator ran dry
            before = out[k - 1]
            dry = all(any(g is x for x in out[:k]) for g in given[order[k] + 1 :])
            assert dry or (before.target is not None and before.leg in stranded - stepped)
    assert held, "no shift was held back: the case tests nothing"


def test_a_roll_that_left_a_foot_behind_is_tried_again_once_it_stepped(robot, monkeypatch):
    # On a 0.1 m drop met at 30 deg a roll to the end of the plan fails first with the front
    # foot left behind (owed a step: no shift lets it lift there). After a sibling branch
    # has stepped that foot, the same roll (same chassis pose, end and contacts: the old
    # memo's key) leaves a different set of owed feet, so it is tried again; re-solved
    # here from that node with a small budget and no memo, its subtree reaches the goal:
    # the memo without the owed feet pruned a feasible subtree.
    t, st, poses = atlas_problem(robot, -0.1, 4.1, 30.0)
    mp = MovePlanner(robot, t)
    tried = []
    real_child = search.Node.child

    def child(self, mv):
        c = real_child(self, mv)
        sig = search.roll_signature(self.stance, mv)
        if sig is not None:
            tried.append((sig, self, mv, c))  # the old memo key, parent, roll, child
        return c

    monkeypatch.setattr(search.Node, "child", child)
    plan = mp.plan(st, poses, max_moves=40, max_nodes=60)
    assert plan.status is ao.Status.OK, plan.failed_goal
    again = [
        (a, b)
        for i, a in enumerate(tried)
        for b in tried[i + 1 :]
        if a[0] == b[0] and a[3].stance is not b[3].stance
    ]
    assert again, "no roll was tried twice with the same old key: the case tests nothing"
    monkeypatch.setattr(search.Node, "child", real_child)
    path = ChassisPath(poses)
    solved = 0
    for (_, _, ma, _), (_, _, mb, cb) in again:
        # the owed feet differ (computed here) at the two rolls' ends
        oa = owed_here(robot, poses, ma.stances[-1], ma.s_after)
        ob = owed_here(robot, poses, mb.stances[-1], mb.s_after)
        assert oa != ob or not np.allclose(
            ma.stances[-1].feet[sorted(oa)], mb.stances[-1].feet[sorted(ob)], atol=1e-9
        )
        root = search.Node(cb.stance, cb.s, 0)
        budget = MoveBudget(max_moves=10, max_nodes=15, settle_tolerance=TOL)
        out = search.depth_first(robot, mp.generator, root, path, budget)
        solved += out.found
    assert solved, "no twice-tried roll's subtree is solvable"
