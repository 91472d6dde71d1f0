"""Executive: the closed loop on the simulator, replanning, the operator, the plan log."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive import (
    Action,
    AutoApprove,
    Decision,
    Executive,
    ScriptedOperator,
    TokenStatus,
    replay,
)
from athlete_opt.executive.reactors import cspace
from athlete_opt.executive.reactors import route as route_reactor


@pytest.fixture(scope="module")
def field():
    return ao.Terrain.flat(size=(30.0, 20.0), center=(5.0, 0.0), resolution=0.05)


def make(robot, terrain, tmp_path, operator=None, faults=None, seed=0):
    sim = ao.sim.Simulator(robot, terrain, seed=seed, faults=faults)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain))
    ex = Executive(
        robot,
        sim,
        operator=operator or AutoApprove(),
        log_path=tmp_path / "plan.json",
        plan_trajectories=False,
    )
    return sim, ex


def arrived(sim, goal, tol):
    return np.linalg.norm(np.asarray(sim.state().q[:2]) - goal) <= tol + 1e-9


def test_closed_loop_reaches_the_goal_and_logs(robot, field, tmp_path):
    sim, ex = make(robot, field, tmp_path)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    assert arrived(sim, (4.0, 0.0), ex.goal_tolerance)
    assert out.commands and all(isinstance(c, cmd.Command) for c in out.commands)
    assert sim.state().contacts.all()
    assert out.max_torque_ratio <= 1.0
    # every executed command is a token on the commands timeline, achieved, with telemetry
    toks = out.db.tokens(timeline="commands", status=TokenStatus.ACHIEVED)
    ok = sum(r.status.success for r in out.results)
    assert len([t for t in toks if t.predicate != "review"]) == ok
    assert len(out.results) == len(out.commands)
    assert len(out.db.tokens(timeline="telemetry", predicate="state")) == len(out.commands)
    # the route goal is achieved; the log on disk replays to the same database
    assert out.db.tokens(timeline="route", predicate="goto")[0].status is TokenStatus.ACHIEVED
    assert replay(out.log_path).snapshot() == out.db.snapshot()
    summary = out.summary()
    json.dumps(summary)
    assert summary["success"] and summary["commands_by_kind"]


def test_injected_command_failure_is_recovered(robot, field, tmp_path):
    sim, ex = make(robot, field, tmp_path)
    real = sim.execute
    calls = {"n": 0}

    def flaky(c):
        calls["n"] += 1
        sim.faults.failure_probability = 1.0 if calls["n"] == 1 else 0.0
        return real(c)

    sim.execute = flaky
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    assert out.results[0].status is ao.Status.FAILED
    assert any(r.cause == "command_failed" and r.level == "move" for r in out.replans)
    assert out.db.tokens(timeline="commands", status=TokenStatus.FAILED)


def test_sensor_drift_is_recovered_with_recalibrate(robot, field, tmp_path):
    sim, ex = make(robot, field, tmp_path, faults=ao.sim.Faults())
    sim.faults.inject_refusal(after_n_commands=0)  # the force sensors have drifted
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    assert out.results[0].status is ao.Status.REFUSED
    kinds = [c.kind for c in out.commands]
    assert "recalibrate" in kinds
    k = kinds.index("recalibrate")
    assert out.commands[k + 1] == out.commands[0]  # the refused command, retried
    assert any(r.cause == "refused" for r in out.replans)
    # only the drifted leg is lifted, and its sensor is zeroed again
    drifted = out.results[0].legs
    assert len(drifted) == 1 and out.commands[k] == cmd.Recalibrate(legs=drifted)
    assert abs(sim.faults.bias[drifted[0]]) < sim.faults.refuse_threshold


class _StuckLeg:
    """The real simulator, but recalibration never clears the drift (a leg that cannot be
    spared): every Recalibrate runs and then reports a tracking error, the sensor re-drifts."""

    def __init__(self, sim):
        self._sim = sim

    def __getattr__(self, name):
        return getattr(self._sim, name)

    def execute(self, c):
        res = self._sim.execute(c)
        if isinstance(c, cmd.Recalibrate):
            self._sim.faults.inject_refusal(after_n_commands=0)
            return dataclasses.replace(
                res, status=ao.Status.TRACKING_ERROR, message="leg did not come up (test)"
            )
        return res


def test_recalibration_that_keeps_failing_stops_the_run(robot, field, tmp_path):
    sim, _ = make(robot, field, tmp_path, faults=ao.sim.Faults())
    sim.faults.inject_refusal(after_n_commands=0)
    ex = Executive(robot, _StuckLeg(sim), log_path=tmp_path / "p.json", plan_trajectories=False)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.FAILED
    assert "recalibrate it by hand" in out.message and "RECALIBRATE legs" in out.message
    recal = [c for c in out.commands if c.kind == "recalibrate"]
    assert len(recal) == ex.max_retries + 1  # tried, then stopped: no endless loop
    # nothing but the recalibrations moved the robot, and it never tipped
    assert {r.status for r in out.results if r.command.kind != "recalibrate"} == {ao.Status.REFUSED}
    assert ao.Status.TIPPED not in {r.status for r in out.results}


def test_operator_rejection_is_respected_and_recorded(robot, field, tmp_path):
    op = ScriptedOperator([Decision.reject("too close to the rocks")])
    sim, ex = make(robot, field, tmp_path, operator=op)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    # nothing ran before the second review: the rejected suggestion was not executed then
    assert len(op.seen) >= 2
    assert any(r.cause == "operator" for r in out.replans)
    assert out.db.events.index(next(e for e in out.db.events if e.get("predicate") == "review"))
    reviews = out.db.tokens(timeline="commands", predicate="review")
    assert reviews[0].params["action"] == Action.REJECT.value
    assert reviews[0].params["reason"] == "too close to the rocks"


def test_operator_edit_is_executed(robot, field, tmp_path):
    edit = [cmd.Roll(distance=1.0, heading=0.0)]
    op = ScriptedOperator([Decision.modify(edit, "shorter roll first")])
    sim, ex = make(robot, field, tmp_path, operator=op)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    assert out.commands[0] == edit[0]
    assert out.db.tokens(timeline="commands", predicate="review")[0].params["action"] == "modify"


def test_operator_changes_the_goal(robot, field, tmp_path):
    op = ScriptedOperator([Decision.change_goal("science target", goal_xy=(0.0, 3.0))])
    sim, ex = make(robot, field, tmp_path, operator=op)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    assert arrived(sim, (0.0, 3.0), ex.goal_tolerance)
    assert any(r.level == "route" and r.cause == "operator" for r in out.replans)


def test_bad_input(robot, field, tmp_path):
    sim, ex = make(robot, field, tmp_path)
    with pytest.raises(ao.errors.InvalidInput):
        ex.run((float("nan"), 0.0))
    with pytest.raises(ao.errors.InvalidInput):
        Executive(robot, object())
    for kw in (
        {"max_cycles": "x"},
        {"max_cycles": 2.5},
        {"max_cycles": 0},
        {"reroute_gain": "x"},
        {"reroute_gain": 1.0},
        {"reroute_gain": None},
        {"waypoint_tolerance": 0.0},
        {"waypoint_tolerance": float("inf")},
        {"margin": float("nan")},
        {"margin": -1.0},
        {"goal_tolerance": float("nan")},
        {"goal_tolerance": -1.0},
        {"move_horizon": float("nan")},
        {"move_horizon": 0.0},
        {"max_retries": -1},
        {"max_retries": 1.5},
        {"horizon": float("inf")},
        {"plan_trajectories": "yes"},
        {"progress": "loud"},
        {"operator": object()},
        {"memory": "map"},
        {"resume": True},  # without a log to resume
        {"resume": "yes", "log_path": tmp_path / "r.jsonl"},
        {"log_path": 5},
    ):
        with pytest.raises(ao.errors.InvalidInput):
            Executive(robot, sim, **kw)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]  # nothing else written
    for goal in ("home", (1.0,), (1.0, float("inf")), None):
        with pytest.raises(ao.errors.InvalidInput, match="goal_xy"):
            ex.run(goal)
    with pytest.raises(ao.errors.InvalidInput, match="waypoint"):
        ex.run((1.0, 0.0), waypoints=[(1.0, float("nan"))])
    with pytest.raises(ao.errors.InvalidInput, match="cell_size"):
        ex.run((1.0, 0.0), cell_size=-2.0)
    with pytest.raises(ao.errors.InvalidInput, match="satellite"):
        ex.run((1.0, 0.0), satellite="map")
    # a log path that is a directory: a typed error and no stray file
    folder = tmp_path / "logs"
    folder.mkdir()
    with pytest.raises(ao.errors.InvalidInput, match="directory"):
        Executive(robot, sim, log_path=folder)
    assert list(folder.iterdir()) == []
    # an existing log is refused and left as it was; resume=True opens it
    before = (tmp_path / "plan.json").read_bytes()
    with pytest.raises(ao.executive.PlanLogExists):
        Executive(robot, sim, log_path=tmp_path / "plan.json")
    assert (tmp_path / "plan.json").read_bytes() == before
    again = Executive(robot, sim, log_path=tmp_path / "plan.json", resume=True)
    assert again.db.resumed and (tmp_path / "plan.json").read_bytes().startswith(before)


def test_a_second_run_reports_only_itself(robot, field, tmp_path):
    sim, ex = make(robot, field, tmp_path)
    first = ex.run((3.0, 0.0))
    assert first.status is ao.Status.OK, first.message
    second = ex.run((6.0, 0.0))
    assert second.status is ao.Status.OK, second.message
    assert arrived(sim, (6.0, 0.0), ex.goal_tolerance)
    assert second.commands and len(second.results) == len(second.commands)
    end_of_first = first.results[-1].telemetry.t[-1]
    assert all(r.telemetry.t[0] >= end_of_first - 1e-9 for r in second.results)
    assert second.simulated_time == pytest.approx(sum(r.duration for r in second.results))
    assert len(ex.db.tokens(timeline="route", predicate="goto")) == 2  # one database


def test_ledge_climb_end_to_end(robot, tmp_path):
    # the paper's ledge, closed loop: cameras, all four planners, C-space trajectories, the
    # Pinocchio simulator; every fact below is read from the simulator's own state and logs
    from athlete_opt import scenarios

    scene = scenarios.ledge(height=0.5, distance=3.0)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=0)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    # a generous chassis wall-clock limit: the lattice's node budget bounds the search, and a
    # busy machine must not decide the test
    ex = Executive(robot, sim, log_path=tmp_path / "ledge.json", chassis_time_limit=120.0)
    out = ex.run(scene.goal_xy, satellite=scene.satellite)
    assert out.status is ao.Status.OK, out.message
    st = sim.state()
    assert st.contacts.all()
    # all six feet on top of the ledge (edge at x = 3 m, top at z = 0.5 m), wheels on it
    assert np.all(st.feet[:, 0] > 3.0 + robot.leg.wheel_radius * 0.5), st.feet
    np.testing.assert_allclose(st.feet[:, 2], 0.5, atol=0.03)
    # never tipped and never over a joint limit, sample by sample
    kinds = {c.kind for c in out.commands}
    assert {"roll", "joint_move"} <= kinds  # rolled and stepped (steps as trajectories)
    lim = robot.effort_limit[6:]
    for r in out.results:
        tel = r.telemetry
        tilt = np.hypot(tel.base_rpy[:, 0], tel.base_rpy[:, 1])
        assert np.degrees(tilt).max() < 10.0
        assert np.all(np.abs(tel.tau[:, 6:]) <= lim * (1.0 + 1e-6)), r.command.describe()
    # the front leg went first, lifted over the edge during the first roll (as in the paper)
    first = out.commands[0]
    assert first.kind == "roll" and first.schedule[0].leg == 0
    assert first.schedule[0].action == "lift"
    assert replay(out.log_path).snapshot() == out.db.snapshot()


def test_impossible_chassis_goal_reroutes(robot, tmp_path):
    # a tall rock the satellite map does not show, right where the route's first chassis goal
    # falls: the chassis planner fails, the failure goes up to the route, which plans around
    t = ao.Terrain.flat(size=(40.0, 24.0), center=(8.0, 0.0), resolution=0.05)
    satellite = t.coarsen(10)
    z = np.array(t.elevation)
    xx, yy = np.meshgrid(t.x, t.y)
    z[(xx - 8.0) ** 2 + yy**2 <= 1.6**2] = 2.0
    rock = t.with_elevation(z)
    sim, ex = make(robot, rock, tmp_path)
    out = ex.run((14.0, 0.0), satellite=satellite)
    assert out.status is ao.Status.OK, out.message
    assert arrived(sim, (14.0, 0.0), ex.goal_tolerance)
    reroutes = [r for r in out.replans if r.level == "route" and r.cause == "goal_failed"]
    assert reroutes and "chassis" in reroutes[0].detail
    routes = out.db.tokens(timeline="route", predicate="route")
    assert len(routes) >= 2 and routes[0].status is TokenStatus.FAILED
    assert out.db.tokens(timeline="chassis", status=TokenStatus.DISALLOWED)
    # the robot never went over the rock: every executed stance keeps its feet off it
    for r in out.results:
        feet = r.telemetry.feet.reshape(-1, 3)
        assert np.all(np.hypot(feet[:, 0] - 8.0, feet[:, 1]) > 1.6)


def test_route_replans_when_the_cameras_show_a_wall_the_satellite_missed(robot, tmp_path):
    # a 2 m wall across the straight route, beyond the first chassis goal: the satellite map
    # does not show it; the first camera terrain does, the refined route map makes the rest of
    # the route impassable, and the route reactor reroutes before any lower planner fails
    t = ao.Terrain.flat(size=(36.0, 36.0), center=(10.0, 0.0), resolution=0.05)
    satellite = t.coarsen(10)
    z = np.array(t.elevation)
    xx, yy = np.meshgrid(t.x, t.y)
    in_wall = (np.abs(xx - 12.5) < 0.5) & (np.abs(yy) < 5.0)
    z[in_wall] = 2.0
    sim, ex = make(robot, t.with_elevation(z), tmp_path)
    out = ex.run((22.0, 0.0), satellite=satellite)
    assert out.status is ao.Status.OK, out.message
    assert arrived(sim, (22.0, 0.0), ex.goal_tolerance)
    causes = [(r.level, r.cause) for r in out.replans]
    assert causes.index(("route", "map_changed")) >= 0
    assert ("chassis", "goal_failed") not in causes and ("route", "goal_failed") not in causes
    routes = out.db.tokens(timeline="route", predicate="route")
    assert len(routes) >= 2 and "superseded" in routes[0].reason
    # the first route crossed the wall, the refined route map says so, the robot kept off it
    first = np.array(routes[0].params["xy"])
    assert np.any((np.abs(first[:, 0] - 12.5) < 2.5) & (np.abs(first[:, 1]) < 5.0))
    assert ex.route_map.observed_mask.any()
    for r in out.results:
        feet = r.telemetry.feet.reshape(-1, 3)
        on_wall = (np.abs(feet[:, 0] - 12.5) < 0.5) & (np.abs(feet[:, 1]) < 5.0)
        assert not on_wall.any() and feet[:, 2].max() < 0.5, r.command.describe()
    # the figure draws every route the database holds and the executed path
    import matplotlib

    matplotlib.use("Agg")
    executed = np.array([r.state.q[:2] for r in out.results])
    ax = ao.viz.plot_route_history(
        ex.route_map, [t.params["xy"] for t in routes], executed, colorbar=False
    )
    drawn = [np.asarray(line.get_xydata()) for line in ax.get_lines()]
    for t in routes:
        assert any(
            d.shape == np.shape(t.params["xy"]) and np.allclose(d, t.params["xy"]) for d in drawn
        )
    assert any(d.shape == executed.shape and np.allclose(d, executed) for d in drawn)
    ax.figure.savefig(tmp_path / "route_map.png")
    assert (tmp_path / "route_map.png").stat().st_size > 10_000


def test_a_start_the_chassis_model_rejects_is_left_by_a_lead_in(robot, tmp_path):
    # the robot stands with its front foot pulled in beside a 1 m block that the nominal
    # hexagon (the chassis planner's model) puts that foot on: the model rejects the start
    # itself, so the chassis plan starts from a nearby pose it accepts and the move planner
    # gets there from the real stance
    t = ao.Terrain.flat(size=(24.0, 16.0), center=(-3.0, 0.0), resolution=0.05)
    z = np.array(t.elevation)
    xx, yy = np.meshgrid(t.x, t.y)
    z[(np.abs(xx - 2.5) < 0.3) & (np.abs(yy) < 0.3)] = 1.0
    terrain = t.with_elevation(z)
    start = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t).with_foot(0, np.array([1.9, 0, 0]))
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(start)
    ex = Executive(robot, sim, log_path=tmp_path / "p.json", plan_trajectories=False)
    cp = ao.ChassisPlanner(robot, terrain)
    assert not cp.check_pose(ao.Pose2(0.0, 0.0, 0.0))["feasible"]  # the premise
    out = ex.run((-6.0, 0.0), satellite=t.coarsen(10))
    assert out.status is ao.Status.OK, out.message
    assert arrived(sim, (-6.0, 0.0), ex.goal_tolerance)
    assert ("chassis", "start_infeasible") in [(r.level, r.cause) for r in out.replans]
    for r in out.results:  # no foot ever went onto the block
        assert r.telemetry.feet[..., 2].max() < 0.3, r.command.describe()


def test_chassis_goals_lie_ahead_on_the_route_and_in_view(robot, field, tmp_path):
    sim, ex = make(robot, field, tmp_path)
    # the default horizon keeps the target's hexagon inside the cameras' range
    assert ex.horizon + robot.NOMINAL_FOOT_RADIUS + robot.leg.wheel_radius <= (
        sim.cameras.max_range
    )
    route = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 20.0], [30.0, 20.0]])
    goal = route[-1]
    for here in ([12.0, 5.0], [9.0, 18.0], [20.0, 19.0], [0.5, 0.5]):
        here = np.asarray(here)
        target = route_reactor.horizon_point(route, here, goal, ex.horizon)
        assert np.linalg.norm(target - here) == pytest.approx(ex.horizon, abs=1e-6)

        # the target is further along the polyline than the point of the route nearest here
        def arc(p):
            best, s_best, s = np.inf, 0.0, 0.0
            for a, b in zip(route[:-1], route[1:], strict=True):
                ab = b - a
                u = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
                d = np.linalg.norm(a + u * ab - p)
                if d < best:
                    best, s_best = d, s + u * np.linalg.norm(ab)
                s += np.linalg.norm(ab)
            return s_best

        assert arc(target) > arc(here)
    near = goal - np.array([1.0, 0.0])
    np.testing.assert_allclose(route_reactor.horizon_point(route, near, goal, ex.horizon), goal)


def test_strained_legs_are_released(robot, field, tmp_path):
    # a stance whose measured torques exceed the threshold on legs 4 and 1 (internal forces
    # from rolling): those legs, most strained first, are lifted and put down (Recalibrate)
    from types import SimpleNamespace

    sim, ex = make(robot, field, tmp_path)
    lim = np.asarray(robot.effort_limit, dtype=float)
    tau = np.zeros(robot.model.nv)
    tau[robot.v_indices(4)[1]] = 0.9 * lim[robot.v_indices(4)[1]]
    tau[robot.v_indices(1)[0]] = -0.7 * lim[robot.v_indices(1)[0]]
    tau[robot.v_indices(2)[2]] = 0.5 * lim[robot.v_indices(2)[2]]
    state = SimpleNamespace(tau=tau, contacts=np.ones(6, bool))
    assert [i for i, _ in cspace.strained_legs(ex.context, state)] == [4, 1]
    state.contacts = np.array([True] * 5 + [False])  # a leg in the air: not a standing strain
    assert cspace.strained_legs(ex.context, state) == []
    tok = ex.db.post("route", "goto", {}, owner="operator")
    n = len(ex.context.executed)
    res = SimpleNamespace(state=SimpleNamespace(tau=tau, contacts=np.ones(6, bool)))
    cspace.unstrain(ex.context, tok.id, res)
    assert ex.context.executed[n:] == [cmd.Recalibrate(legs=(4, 1))]
    assert sim.state().contacts.all()
    with pytest.raises(ao.errors.InvalidInput):
        Executive(robot, sim, strain_threshold=0.0)


class _RefusesOnce:
    """The real simulator, but the first motion command is refused before moving the way the
    simulator's checks refuse one (``InvalidInput``: here, as if its duration were past the
    cap); everything after it runs on the simulator."""

    def __init__(self, sim):
        self._sim = sim
        self.refused = []

    def __getattr__(self, name):
        return getattr(self._sim, name)

    def execute(self, c):
        if not self.refused and isinstance(c, (cmd.Roll, cmd.Step)):
            self.refused.append(c)
            raise ao.errors.InvalidInput(
                f"{c.describe()} would take 1138 s of simulated time, more than the cap of "
                "600 s (Limits.max_duration): split it into shorter commands"
            )
        return self._sim.execute(c)


def test_a_command_the_robot_refuses_before_moving_is_replanned(robot, field, tmp_path):
    sim, _ = make(robot, field, tmp_path)
    link = _RefusesOnce(sim)
    ex = Executive(robot, link, log_path=tmp_path / "p.json", plan_trajectories=False)
    q0 = np.asarray(sim.state().q, dtype=float).copy()
    out = ex.run((4.0, 0.0))
    assert arrived(sim, (4.0, 0.0), ex.goal_tolerance)
    # with the 4 m roll excluded, the move plan rolls the chassis there ahead of its feet
    # (a 0.97 m shift before the roll): OK only when the feet are settled at the goal, else
    # PARTIAL naming each leg left behind, as far behind as the simulator has it
    assert out.status in (ao.Status.OK, ao.Status.PARTIAL), out.message
    st = sim.state()
    a = np.arange(6) * np.pi / 3.0 + float(st.base_rpy[2])
    place = np.asarray(st.q[:2])[None, :] + 2.5 * np.column_stack([np.cos(a), np.sin(a)])
    lag = place[:, 0] - np.asarray(st.feet)[:, 0]  # behind along the travel, +x
    named = {
        int(m[0]): float(m[1]) for m in re.findall(r"leg (\d) (\d+\.\d+) m behind", out.message)
    }
    if out.status is ao.Status.OK:
        assert np.all(lag <= 0.6 + 0.02), lag
    else:
        assert named and set(named) == {i for i in range(6) if lag[i] > 0.6}, (named, lag)
        for i, d in named.items():
            assert d == pytest.approx(lag[i], abs=0.03)
    (refused,) = link.refused
    # the refused command is a failed suggestion: logged, replanned around, not run again
    assert any(r.cause == "invalid_command" and r.level == "move" for r in out.replans)
    assert refused not in out.commands
    bad = [t for t in out.db.tokens(timeline="commands", status=TokenStatus.FAILED)]
    assert any("refused before moving" in t.reason for t in bad)
    assert np.linalg.norm(np.asarray(sim.state().q[:2]) - q0[:2]) > 3.0


def test_a_robot_that_refuses_every_motion_ends_the_run_with_a_reason(robot, field, tmp_path):
    # the real simulator with a 1 s cap on a command's simulated time: every roll and step
    # (several seconds each) is refused before moving; the executive replans a bounded number
    # of times and stops with a status and the robot's reason, never an exception
    limits = ao.sim.Limits(max_duration=1.0)
    sim = ao.sim.Simulator(robot, field, seed=0, limits=limits)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), field))
    q0 = np.asarray(sim.state().q, dtype=float).copy()
    ex = Executive(
        robot,
        sim,
        log_path=tmp_path / "p.json",
        plan_trajectories=False,
        max_cycles=2,
        max_retries=0,
    )
    out = ex.run((4.0, 0.0))
    assert out.status in (ao.Status.NO_PATH, ao.Status.TIMEOUT), out.message
    assert "InvalidInput" not in out.message
    refused = ex.context.refused
    assert refused and all("Limits.max_duration" in why for _, why in refused)
    # bounded by the reactors' retries: per chassis goal (2 at most) the chassis reactor tries
    # max_retries + 1 plans, the move reactor max_retries + 1 move plans for each
    assert len(refused) <= 2 * (ex.max_retries + 1) ** 2
    # nothing moved
    np.testing.assert_allclose(np.asarray(sim.state().q[:3]), q0[:3], atol=0.02)


def test_a_leg_the_stance_cannot_spare_is_not_lifted(robot, field, tmp_path, monkeypatch):
    from athlete_opt.stability import contact_forces

    sim, ex = make(robot, field, tmp_path, faults=ao.sim.Faults())
    ctx = ex.context
    # the nominal stance spares every leg: the best distribution with one lifted, computed here
    # independently, stays under the limit
    q = np.asarray(sim.state().q, dtype=float)
    st = robot.stance_from_q(q, np.ones(6, bool))
    for leg in range(6):
        lifted = st.with_contacts([i != leg for i in range(6)])
        assert contact_forces(robot, lifted, q=q).max_utilization < cspace.SPARE_UTILIZATION
    assert cspace.cannot_spare(ctx, tuple(range(6))) == ""
    u0 = contact_forces(robot, st.with_contacts([False] + [True] * 5), q=q).max_utilization
    why = cspace.cannot_spare(ctx, (0,), limit=0.5 * u0)
    assert "lifting leg 0" in why and f"{u0:.2f}" in why
    # a drifted sensor on a stance that cannot spare the leg: the run stops at once, with
    # the reason, and nothing is lifted (no recalibration is sent)
    monkeypatch.setattr(cspace, "RECALIBRATE_UTILIZATION", 0.5 * u0)
    sim.faults.inject_refusal(after_n_commands=0)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.FAILED
    assert "cannot spare" in out.message and "recalibrate by hand" in out.message
    assert [c.kind for c in out.commands] == [out.commands[0].kind]  # the refused command only
    assert out.results[0].status is ao.Status.REFUSED
    np.testing.assert_allclose(np.asarray(sim.state().q), q, atol=1e-9)
