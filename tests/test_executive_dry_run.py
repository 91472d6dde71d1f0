"""The operator sees the physics: each suggestion is dry-run before review (``dry_run=True``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive import Executive, ScriptedOperator, Suggestion, TokenStatus
from athlete_opt.executive.reactors import Cause, CommandsGoal, cspace
from athlete_opt.stability import support_margin


@pytest.fixture(scope="module")
def field():
    return ao.Terrain.flat(size=(16.0, 12.0), center=(1.0, 0.0), resolution=0.05)


def make(robot, terrain, tmp_path, **kw):
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain))
    ex = Executive(robot, sim, log_path=tmp_path / "plan.jsonl", plan_trajectories=False, **kw)
    return sim, ex


def test_a_suggestion_that_fails_in_the_physics_is_replanned_unseen(robot, field, tmp_path):
    # a real move plan with a step 4 m out appended: beyond any leg's reach, so the dry run
    # stops there; the outcome says so, the step is excluded from the next move plan, the
    # operator is never asked, and the log holds the failed dry run
    sim, ex = make(robot, field, tmp_path, dry_run=True)
    ctx = ex.context
    ctx.begin(field.coarsen(10))
    local = ctx.observe()
    start = ctx.stance(local)
    mp = ao.MovePlanner(robot, local)
    poses = [ao.Pose2(0.0, 0.0, 0.0), ao.Pose2(0.5, 0.0, 0.0)]
    plan = mp.plan(start, poses, max_moves=4, max_nodes=50)
    assert plan.commands
    far = cmd.Step(leg=1, target=tuple(start.feet[1] + np.array([4.0, 0.0, 0.0])))
    bad = dataclasses.replace(
        plan,
        commands=[*plan.commands, far],
        stances=[*plan.stances, plan.stances[-1]],
        rationale=[*plan.rationale, "a step no leg can reach"],
    )
    tok = ctx.db.post("frame", "at", {}, owner="chassis")
    op = ScriptedOperator([])
    ctx.operator = op
    out = cspace.achieve(ctx, CommandsGoal(tok.id, bad, local))
    assert out.cause is Cause.DRY_RUN_FAILED and not out.achieved
    assert "STEP leg 1" in out.reason and "fails in the dry run" in out.reason
    assert op.seen == [] and ctx.executed == []  # nothing shown, nothing run
    assert far in ctx.failed
    assert ctx.dry_runs == {"suggestions": 1, "failed": 1, "commands_failed": 1}
    logged = ctx.db.tokens(timeline="commands", predicate="dry_run")
    assert len(logged) == 1 and logged[0].status is TokenStatus.FAILED
    assert logged[0].params["run"] == len(plan.commands) + 1  # the good commands ran first
    # the robot did not move
    assert np.linalg.norm(np.asarray(sim.state().q[:2])) < 0.02


def test_the_review_shows_the_dry_run_and_it_agrees_with_execution(robot, field, tmp_path):
    op = ScriptedOperator([])
    sim, ex = make(robot, field, tmp_path, dry_run=True, operator=op)
    out = ex.run((2.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    moves = [s for s in op.seen if s.level == "move"]
    assert moves
    for s in moves:
        assert isinstance(s, Suggestion) and len(s.physics) == len(s.commands)
        lines = s.lines()
        assert sum("dry run:" in ln for ln in lines) == len(s.commands)
        for o in s.physics:
            assert o.success and not o.slip
            assert 0.0 < float(np.max(o.max_torque_ratio)) <= 1.0
            # the margin of the dry run's final stance is the statics of that stance
            assert 0.0 < o.min_margin <= support_margin(o.stance) + 0.05
    assert out.dry_runs["suggestions"] >= len(moves) and out.dry_runs["failed"] == 0
    assert out.summary()["dry_runs"] == out.dry_runs
    # every command the operator approved after a clean dry run also ran clean on the robot
    assert all(r.status.success for r in out.results)


def test_dry_run_is_checked(robot, field, tmp_path):
    sim, _ = make(robot, field, tmp_path)
    with pytest.raises(ao.errors.InvalidInput, match="dry_run"):
        Executive(robot, sim, dry_run="yes")
