"""Move planner: a leg whose joint limit stops every roll is stepped back towards its place.

The situation of base camp seeds 0 and 1 (a measured stance on rough ground, chassis tilted,
one leg's hip yaw just inside its limit; the roll levels the chassis, which would push that
hip yaw past its limit) on a small synthetic scene: flat ground, the chassis rolled by
0.05 rad, leg 5's foot turned about its hip yaw axis so that a level chassis needs its hip
yaw at -1.055 rad (URDF limit -1.05). Joint limits and hip yaw angles are checked here from
the URDF file itself (ElementTree) and plane geometry, not through the robot model.
"""

from __future__ import annotations

import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.moves import ChassisPath, MoveBudget, MovePlanner
from athlete_opt.moves.recentre import FREEING_SHIFT_BOUNDS, SAMPLED_SHIFTS
from athlete_opt.robot import _default_urdf

LEG = 5
TILT = 0.05  # chassis roll [rad] of the measured stance


@pytest.fixture(scope="module")
def urdf_joints() -> dict[str, dict]:
    """name -> {lower, upper, xyz, rpy} of every limited joint, from the URDF text."""
    out = {}
    for j in ET.parse(_default_urdf()).getroot().iter("joint"):
        lim, org = j.find("limit"), j.find("origin")
        if lim is None or org is None:
            continue
        out[j.get("name")] = {
            "lower": float(lim.get("lower")),
            "upper": float(lim.get("upper")),
            "xyz": np.array([float(v) for v in org.get("xyz").split()]),
            "rpy": np.array([float(v) for v in org.get("rpy").split()]),
        }
    return out


def level_hip_yaw(joints: dict, leg: int, pose: ao.Pose2, foot_xy: np.ndarray) -> float:
    """Hip yaw [rad] putting ``foot_xy`` in the leg's vertical plane from a level chassis."""
    j = joints[f"leg{leg}_hip_yaw"]
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    hip = pose.xy + np.array([c * j["xyz"][0] - s * j["xyz"][1], s * j["xyz"][0] + c * j["xyz"][1]])
    d = np.asarray(foot_xy) - hip
    a = math.atan2(d[1], d[0]) - pose.yaw - j["rpy"][2]
    return math.atan2(math.sin(a), math.cos(a))


def within_urdf_limits(robot, joints: dict, q: np.ndarray) -> list[str]:
    """Names of the joints of ``q`` outside their URDF limits (empty: all within)."""
    bad = []
    model = robot.model
    for jid in range(1, model.njoints):
        name = model.names[jid]
        if name not in joints or model.joints[jid].nq != 1:
            continue
        v = float(q[model.joints[jid].idx_q])
        if not joints[name]["lower"] - 1e-6 <= v <= joints[name]["upper"] + 1e-6:
            bad.append(f"{name}={v:.3f}")
    return bad


def hull_margin(stance) -> float:
    pts = stance.feet[stance.contacts, :2]
    hull = ConvexHull(pts)
    return float((-(hull.equations[:, :2] @ stance.com[:2] + hull.equations[:, 2])).min())


def tilted_stance(robot, terrain, level_yaw: float, tilt: float):
    """The nominal stance, chassis rolled by ``tilt``, leg 5's foot turned to ``level_yaw``."""
    nominal = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    hip = robot.hip_position(LEG, nominal.chassis)[:2]
    d = nominal.feet[LEG, :2] - hip
    c, s = math.cos(level_yaw), math.sin(level_yaw)
    feet = nominal.feet.copy()
    feet[LEG, :2] = hip + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
    chassis = pin.SE3(pin.rpy.rpyToMatrix(tilt, 0.0, 0.0), nominal.chassis.translation)
    return ao.Stance.from_feet(robot, chassis, feet)


@pytest.fixture(scope="module")
def flat_ground() -> ao.Terrain:
    return ao.Terrain.ledge(height=0.3, distance=30.0, size=(30.0, 24.0), center=(6.0, 0.0))


def test_a_leg_past_its_limit_in_the_roll_is_recentred_then_the_robot_rolls_on(
    robot, flat_ground, urdf_joints
):
    st = tilted_stance(robot, flat_ground, -1.055, TILT)
    lo = urdf_joints[f"leg{LEG}_hip_yaw"]["lower"]
    # the situation: the stance itself is within every limit, but a level chassis (what a
    # roll carries the feet with) needs leg 5's hip yaw past its lower limit
    assert within_urdf_limits(robot, urdf_joints, st.q) == []
    assert level_hip_yaw(urdf_joints, LEG, st.pose2, st.feet[LEG, :2]) < lo - 1e-3
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, 4.0, 9)]
    mp = MovePlanner(robot, flat_ground)
    plan = mp.plan(st, poses, max_moves=10, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    first_roll = next(k for k, c in enumerate(plan.commands) if isinstance(c, cmd.Roll))
    steps = [c for c in plan.commands[:first_roll] if isinstance(c, cmd.Step)]
    assert [c.leg for c in steps][-1:] == [LEG], plan.rationale  # recentred, then rolled
    target = np.asarray(steps[-1].target)
    assert lo < level_hip_yaw(urdf_joints, LEG, st.pose2, target[:2]) < -lo
    rolled = sum(c.distance for c in plan.commands if isinstance(c, cmd.Roll))
    assert rolled > 3.5
    for k, s in enumerate(plan.stances):
        assert within_urdf_limits(robot, urdf_joints, s.q) == [], k
        assert hull_margin(s) >= mp.margin - 1e-6, k
        # every stance after the recentring: leg 5 within its limit from a level chassis too
        if k >= first_roll - 1:
            yaw = level_hip_yaw(urdf_joints, LEG, s.pose2, s.feet[LEG, :2])
            assert lo - 1e-6 <= yaw <= -lo + 1e-6, (k, yaw)
    assert plan.final_stance.pose2.x == pytest.approx(4.0, abs=0.06)


def test_a_leg_inside_its_limit_does_not_step_before_the_roll(robot, flat_ground, urdf_joints):
    # the same foot turned to -1.0 rad, chassis level: the roll carries it within the limit,
    # so the plan rolls first (a recentring step is only for a leg that stops the roll)
    st = tilted_stance(robot, flat_ground, -1.0, 0.0)
    assert level_hip_yaw(urdf_joints, LEG, st.pose2, st.feet[LEG, :2]) == pytest.approx(-1.0)
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, 4.0, 9)]
    plan = MovePlanner(robot, flat_ground).plan(st, poses, max_moves=10, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    assert isinstance(plan.commands[0], cmd.Roll)
    assert plan.commands[0].distance > 3.5


# --------------------------------------------------------------------------- base camp stuck
# States captured from base camp closed loops where the move planner was stuck at progress 0
# on main (tests/data/make_recentre_fixtures.py): the stance, the local terrain (cropped), the
# chassis path and the commands the executive excluded, replayed as one plan call.
DATA = Path(__file__).resolve().parent / "data"
sys.path.insert(0, str(DATA))

from make_recentre_fixtures import stance_of  # noqa: E402


def stuck_call(robot, seed: int):
    """(stance, poses, terrain, exclude, margin) of the fixture of base camp ``seed``."""
    d = json.loads((DATA / f"recentre_seed{seed}.json").read_text())
    st = stance_of(d, robot)
    poses = [ao.Pose2(*p) for p in d["poses"]]
    terrain = ao.Terrain.load(DATA / f"recentre_seed{seed}_terrain.npz")
    return st, poses, terrain, cmd.from_json(json.dumps(d["exclude"])), d["margin"]


def highest_ground(terrain, xy: np.ndarray, radius: float) -> float:
    """Highest terrain [m] whose cell centre is within ``radius`` of ``xy`` (from the grid)."""
    gx, gy = np.meshgrid(terrain.x, terrain.y)
    near = np.hypot(gx - xy[0], gy - xy[1]) <= radius
    return float(np.nanmax(np.where(near, terrain.elevation, -np.inf)))


def check_plan(robot, urdf_joints, terrain, plan, margin: float) -> None:
    """Every planned stance within the URDF limits, its CoM ``margin`` inside the support
    polygon, its feet in contact on the terrain."""
    for k, s in enumerate(plan.stances):
        assert within_urdf_limits(robot, urdf_joints, s.q) == [], k
        assert hull_margin(s) >= margin - 1e-6, k
        on = s.contacts
        z = terrain.height_at(s.feet[on, :2])
        assert np.all(np.abs(s.feet[on, 2] - z) < 0.05), (k, s.feet[on, 2] - z)


def test_seed5_a_leg_at_its_hip_yaw_limit_is_freed_by_a_smaller_shift(robot, urdf_joints):
    st, poses, terrain, exclude, margin = stuck_call(robot, 5)
    leg = 4
    lo = urdf_joints[f"leg{leg}_hip_yaw"]["lower"]
    # the situation: leg 4's hip yaw at its lower limit, its foot 1.18 m from its place
    yaw = float(st.q[robot.model.joints[robot.model.getJointId(f"leg{leg}_hip_yaw")].idx_q])
    assert yaw == pytest.approx(lo, abs=2e-3)
    mp = MovePlanner(robot, terrain, margin=margin)
    # the planner's full-size shift (|dx|, |dy| <= 1 m) keeps the chassis clear of the highest
    # terrain within 1 m of its footprint: a rock there makes it infeasible
    full = mp.feasibility.shift(st, leg, direction=None, max_torque=mp.max_torque_ratio)
    assert full.status is not ao.Status.OK
    sh = mp.generator.recentring.shift(st, leg, direction=None)
    assert sh is not None and sh.status is ao.Status.OK
    d = np.asarray(sh.shift)
    # (the smallest bound the shift lies within: its clearance disk is inside any larger one)
    bound = min(b for b in FREEING_SHIFT_BOUNDS if np.all(np.abs(d[:2]) <= b + 1e-9))
    # independently: the shifted chassis clears the highest ground within the bound of its
    # footprint by the QP's 0.3 m, the stance with leg 4 lifted keeps the margin, and every
    # joint of the shifted stance is within its URDF limit
    radius, half = robot.leg.hip_radius, 0.175
    for g in robot.collision_model.geometryObjects:
        if g.name.startswith("chassis") and hasattr(g.geometry, "halfLength"):
            radius, half = float(g.geometry.radius), float(g.geometry.halfLength)
    ground = highest_ground(terrain, st.chassis.translation[:2], radius + bound)
    assert sh.stance.height - half - ground >= 0.3 - 1e-6
    assert within_urdf_limits(robot, urdf_joints, sh.stance.q) == []
    swing = sh.stance.with_contacts([i != leg for i in range(6)])
    assert hull_margin(swing) >= margin - 1e-6


def replay_rolls_on(robot, urdf_joints, seed: int, min_roll: float):
    """The fixture's plan call: it now starts with a chassis shift and rolls ``min_roll``."""
    st, poses, terrain, exclude, margin = stuck_call(robot, seed)
    mp = MovePlanner(robot, terrain, margin=margin)
    plan = mp.plan(st, poses, max_moves=10, max_nodes=150, exclude=exclude)
    assert plan.commands, plan.failed_goal
    assert isinstance(plan.commands[0], cmd.ShiftChassis), plan.rationale
    rolled = sum(c.distance for c in plan.commands if isinstance(c, cmd.Roll))
    assert rolled > min_roll, plan.rationale
    check_plan(robot, urdf_joints, terrain, plan, margin)
    # the robot flies the shift the planner proposed: the simulated robot placed in the
    # fixture's stance on its terrain runs it to the end, feet fixed
    sim = ao.sim.Simulator(robot, terrain, seed=seed)
    before = sim.reset(st)
    res = sim.execute(plan.commands[0])
    assert res.status is ao.Status.OK, res.message
    after = sim.state()
    assert np.max(np.linalg.norm(after.feet - before.feet, axis=1)) < 0.02
    moved = after.base.translation[:2] - before.base.translation[:2]
    assert np.linalg.norm(moved - plan.commands[0].delta[:2]) < 0.03
    return plan


def test_seed5_the_stuck_plan_rolls_on(robot, urdf_joints):
    plan = replay_rolls_on(robot, urdf_joints, 5, 2.0)
    assert plan.progress[-1] > 2.0


def test_seed5_plan_counts_the_recentring_qps(robot):
    """The plan's ``evaluations`` include the QPs of the wider recentring checks."""
    st, poses, terrain, exclude, margin = stuck_call(robot, 5)
    mp = MovePlanner(robot, terrain, margin=margin)
    plan = mp.plan(st, poses, max_moves=10, max_nodes=150, exclude=exclude)
    wider = mp.generator.recentring.counts
    assert wider["shift_qp"] > 0  # the freeing shift came from the bounded shift QPs
    for k, n in plan.evaluations.items():
        assert n == mp.feasibility.counts[k] + wider[k]


def test_seed2_the_first_move_puts_the_lifted_leg_down_away_from_its_failed_footholds(robot):
    st, poses, terrain, exclude, margin = stuck_call(robot, 2)
    leg = 5
    failed = [np.asarray(c.target) for c in exclude if isinstance(c, cmd.Step) and c.leg == leg]
    mp = MovePlanner(robot, terrain, margin=margin)
    path = ChassisPath(poses)
    moves = mp.select_good_moves(st, path, budget=MoveBudget(exclude=tuple(exclude)))
    assert moves
    first = moves[0].commands[0]
    assert isinstance(first, cmd.Step) and first.leg == leg, moves[0].rationale
    assert min(np.linalg.norm(np.asarray(first.target)[:2] - f[:2]) for f in failed) >= 0.15
    new = moves[0].stances[-1]
    assert new.contacts.all() and hull_margin(new) >= margin - 1e-6
    assert abs(new.feet[leg, 2] - float(terrain.height_at(new.feet[leg, :2]))) < 0.05


@pytest.mark.slow
def test_seed2_a_lifted_leg_whose_footholds_failed_is_put_down_elsewhere(robot, urdf_joints):
    st, poses, terrain, exclude, margin = stuck_call(robot, 2)
    leg = 5
    # the situation: leg 5 lifted (a roll lifted it over rough ground), and every one of the
    # foothold QP's p candidates for it within 0.15 m of a step of it that failed in execution
    assert not st.contacts[leg] and int(st.contacts.sum()) == 5
    failed = [np.asarray(c.target) for c in exclude if isinstance(c, cmd.Step) and c.leg == leg]
    assert failed
    mp = MovePlanner(robot, terrain, margin=margin)
    plan = mp.plan(st, poses, max_moves=10, max_nodes=150, exclude=exclude)
    assert plan.commands, plan.failed_goal
    assert plan.progress[-1] > 2.0, plan.rationale
    first = plan.commands[0]
    assert isinstance(first, cmd.Step) and first.leg == leg, plan.rationale
    # put down away from every failed target of that leg (the executive's exclusion radius)
    assert min(np.linalg.norm(np.asarray(first.target)[:2] - f[:2]) for f in failed) >= 0.15
    assert plan.stances[0].contacts.all()
    check_plan(robot, urdf_joints, terrain, plan, margin)
    # nothing the executive excluded is proposed again
    for c in plan.commands:
        if isinstance(c, cmd.Step):
            for e in exclude:
                if isinstance(e, cmd.Step) and e.leg == c.leg:
                    assert np.linalg.norm(np.asarray(e.target) - np.asarray(c.target)) >= 0.15


def test_seed7_a_folded_leg_at_its_hip_yaw_limit_is_freed_by_a_sampled_shift(robot, urdf_joints):
    st, poses, terrain, exclude, margin = stuck_call(robot, 7)
    leg = 2
    lo = urdf_joints[f"leg{leg}_hip_yaw"]["lower"]
    yaw = float(st.q[robot.model.joints[robot.model.getJointId(f"leg{leg}_hip_yaw")].idx_q])
    assert yaw == pytest.approx(lo, abs=1e-2)  # the situation: leg 2 at its hip yaw limit
    mp = MovePlanner(robot, terrain, margin=margin)
    rec = mp.generator.recentring
    # the shift QP's margined reach polygons count that foot out of reach: no QP shift at any
    # bound (the planner's and the smaller ones)
    assert mp.feasibility.shift(st, leg, direction=None).status is not ao.Status.OK
    for feas in rec._bounded:
        assert feas.shift(st, leg, direction=None).status is not ao.Status.OK
    sh = rec.sampled_shift(st, leg)
    assert sh is not None
    d = np.asarray(sh.shift)
    assert d[2] == 0.0 and 0.01 <= np.linalg.norm(d) <= max(SAMPLED_SHIFTS) + 1e-9
    # independently: the feet stayed, every joint within its URDF limit, and leg 2 lifted
    # 0.3 m straight up from the shifted chassis is within its URDF limits too
    assert np.allclose(sh.stance.feet, st.feet)
    assert within_urdf_limits(robot, urdf_joints, sh.stance.q) == []
    q_up = sh.stance.q.copy()
    q_up[robot.q_indices(leg)] = robot.leg_ik(leg, sh.stance.chassis, st.feet[leg] + [0, 0, 0.3])
    assert within_urdf_limits(robot, urdf_joints, q_up) == []
    swing = sh.stance.with_contacts([i != leg for i in range(6)])
    assert hull_margin(swing) >= margin - 1e-6


def test_seed7_the_stuck_plan_rolls_on(robot, urdf_joints):
    plan = replay_rolls_on(robot, urdf_joints, 7, 3.5)
    assert plan.status is ao.Status.OK, plan.failed_goal
