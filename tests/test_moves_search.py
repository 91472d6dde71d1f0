"""The move search's structure: what it ranks and what it prunes, checked on real ledges."""

from __future__ import annotations

import math

import numpy as np

import athlete_opt as ao
import athlete_opt.moves.search as search
from athlete_opt import commands as cmd
from athlete_opt.moves import MovePlanner
from athlete_opt.moves import generate as gen
from athlete_opt.moves.search import Node

TOL = 0.6  # the planner's default settle tolerance [m]


def atlas_problem(robot, height, distance, angle_deg, past=3.5):
    """A ledge of the move atlas: terrain, start stance, straight chassis poses."""
    a = math.radians(angle_deg)
    t = ao.Terrain.ledge(height=height, distance=distance, angle=a, size=(30, 24), center=(6, 0))
    x_goal = (distance + past) / math.cos(a)
    n = int(math.ceil(x_goal / 0.5))
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, n + 1)]
    return t, robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t), poses


def test_steps_that_settle_a_foot_at_the_end_are_searched_once(robot, monkeypatch):
    # At the end of the plan no roll follows, so two sibling steps of a foot that both bring
    # it within the settle tolerance of its final hexagon place pass the goal test alike:
    # the search tries the second only if the first's subtree did not fail. On a real 30 deg
    # drop that reaches the end with feet left behind, every pair the search compares at the
    # end is called twins exactly when both are steps of one foot (heights within 5 cm)
    # that end within the tolerance of its place, computed here from the geometry.
    t, st, poses = atlas_problem(robot, -0.1, 4.1, 30.0)
    calls = []
    real = search.settle_twins

    def spy(robot_, path, tol, a, b):
        out = real(robot_, path, tol, a, b)
        calls.append((tol, a, b, out))
        return out

    monkeypatch.setattr(search, "settle_twins", spy)
    MovePlanner(robot, t).plan(st, poses, max_moves=40, max_nodes=50)
    assert calls, "the search compared no sibling moves at the end"
    end = np.array(poses[-1].xy) - np.array(poses[-2].xy)
    end /= np.linalg.norm(end)
    for tol, a, b, out in calls:
        assert tol == TOL
        ca, cb = a.commands[0], b.commands[0]
        steps = len(a.commands) == len(b.commands) == 1 and all(
            isinstance(c, cmd.Step) for c in (ca, cb)
        )
        want = False
        if steps and ca.leg == cb.leg and abs(ca.target[2] - cb.target[2]) < 0.05:
            place = robot.nominal_foot_xy(poses[-1])[ca.leg]
            want = all(float((place - m.stances[-1].feet[ca.leg, :2]) @ end) <= tol for m in (a, b))
        assert out == want, (ca.describe(), cb.describe())


def test_a_free_step_that_no_sibling_can_take_first_is_searched(robot, monkeypatch):
    # Free steps at one progress commute, so after a free step of leg L the search skips
    # the free steps of the legs below L: a sibling branch takes them first. That holds only
    # for a leg that has a step at the parent: a leg with none there (every candidate failed
    # its checks, or it needs a shift first) is listed in the step's ``alone``, and its step
    # after L's is searched. On a real 30 deg ledge: every leg listed has no step among the
    # node's moves, and the rule lets exactly those legs step below L.
    t, st, poses = atlas_problem(robot, -0.1, 4.1, 30.0)
    mp = MovePlanner(robot, t)
    nodes: list[list] = []
    real = gen.MoveGenerator.select_good_moves

    def spy(self, stance, s, path, budget):
        moves: list = []
        nodes.append(moves)
        for mv in real(self, stance, s, path, budget):
            moves.append(mv)
            yield mv

    monkeypatch.setattr(gen.MoveGenerator, "select_good_moves", spy)
    plan = mp.plan(st, poses, max_moves=40, max_nodes=25)
    listed = 0
    for moves in nodes:
        stepped = {m.leg for m in moves if m.target is not None}
        for m in moves:
            if m.free and m.target is not None:
                assert not (m.alone & stepped), (m.leg, m.alone, stepped)
                listed += len(m.alone)
    assert listed, "no free step had a leg without a step beside it: the case tests nothing"
    assert plan.nodes_expanded <= 25
    # the rule itself, on a node reached by a free step of leg 5 where leg 0 had no step
    free0 = next(m for moves in nodes for m in moves if m.free and m.leg == 0)
    free2 = next((m for moves in nodes for m in moves if m.free and m.leg in (1, 2, 3, 4)), None)
    node = Node(stance=st, s=free0.s_after, depth=1, free_leg=5, free_alone=frozenset({0}))
    assert not node.redundant(free0)
    if free2 is not None:
        node2 = Node(stance=st, s=free2.s_after, depth=1, free_leg=5, free_alone=frozenset({0}))
        assert node2.redundant(free2)
