"""Terrain memory behind occluders: the cameras' lines of sight bound the ground they hid.

Every scene is seen through the simulator's own camera model (``sim.sensing.observe_terrain``:
the viewshed ray cast from six rim cameras, with stereo noise) from a chassis approaching it;
the checks compare the memory's map with the true terrain, and the old fill (nearest known
height, ``camera_height=None``) is the reference that shows each premise.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.executive import TerrainMemory
from athlete_opt.executive.terrain_memory import line_of_sight_bounds
from athlete_opt.sim.sensing import Cameras, observe_terrain

NOISE = (0.005, 0.0005)
BASE_HEIGHT = 1.3  # chassis frame over the ground [m], as the robot stands (cameras 0.35 higher)
APPROACH = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]


def scene(block) -> ao.Terrain:
    """Flat ground at z = 0 with ``block(x, y)`` heights added (0.1 m cells)."""
    t = ao.Terrain.flat(size=(40.0, 30.0), center=(8.0, 0.0), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    return t.with_elevation(block(xx, yy))


def seen_from(truth: ao.Terrain, places, camera_height=0.35):
    """The memory after observing ``truth`` from each chassis place (x, y), and its map."""
    mem = TerrainMemory(camera_height=camera_height)
    for i, (x, y) in enumerate(places):
        z = BASE_HEIGHT + float(truth.height_at([x, y]))
        base = pin.SE3(np.eye(3), np.array([x, y, z]))
        obs = observe_terrain(
            truth, Cameras(), base, np.zeros((0, 4)), np.random.default_rng(i), NOISE
        )
        mem.add(obs, base.translation)
    return mem, mem.local(obs)


def grid(local: ao.Terrain, truth: ao.Terrain):
    xx, yy = np.meshgrid(local.x, local.y)
    tz = truth.height_at(np.column_stack([xx.ravel(), yy.ravel()]), outside="nan")
    return xx, yy, np.asarray(local.elevation), np.asarray(tz).reshape(xx.shape)


def test_ground_behind_a_box_rock_is_filled_at_the_ground_not_at_the_rock_top():
    # a 0.9 m rock 1.2 m deep (x in [4, 5.2]) on flat ground; the cameras see its top and,
    # past a shadow of ~4 m, the ground beyond
    truth = scene(lambda x, y: np.where((np.abs(x - 4.6) < 0.6) & (np.abs(y) < 2.0), 0.9, 0.0))
    old, old_map = seen_from(truth, APPROACH, camera_height=None)
    mem, local = seen_from(truth, APPROACH)
    xx, yy, lz, tz = grid(local, truth)
    behind = (xx > 5.6) & (xx < 10.0) & (np.abs(yy) < 1.8)  # from 0.4 m behind its back face
    hidden = behind & mem.filled(local)
    assert hidden.sum() > 400  # the premise: a shadow the cameras did not see...
    assert np.asarray(old_map.elevation)[hidden].max() > 0.85  # ...the old fill raised to 0.9
    assert lz[hidden].max() <= tz[hidden].max() + 0.05  # now: the flat ground's height
    # the rock itself stays (its seen top), the fill is below every bound it has
    rock = (np.abs(xx - 4.6) < 0.45) & (np.abs(yy) < 1.8)
    assert np.median(lz[rock]) > 0.85 and np.percentile(lz[rock], 5) > 0.8
    bound = mem.bound(local)
    assert np.all(lz[hidden] <= bound[hidden] + 1e-12)
    assert np.all(np.isinf(mem.sigma(local)[hidden]))  # filled cells are priced as unseen


@pytest.mark.parametrize("height, depth", [(2.0, 1.0), (1.2, 2.0)])
def test_a_wall_seen_from_the_front_stays_a_wall(height, depth):
    # 2 m: higher than the cameras (1.65 m), nothing behind it is seen; 1.2 m: lower, its
    # top is seen from above
    x0 = 4.0 + depth / 2
    truth = scene(
        lambda x, y: np.where((np.abs(x - x0) < depth / 2) & (np.abs(y) < 4.0), height, 0.0)
    )
    old, old_map = seen_from(truth, APPROACH, camera_height=None)
    mem, local = seen_from(truth, APPROACH)
    xx, yy, lz, _ = grid(local, truth)
    wall = (np.abs(xx - x0) < depth / 2 - 0.15) & (np.abs(yy) < 3.0)
    assert mem.filled(local)[wall].any() or height < 1.65  # the tall wall's top is a blind spot
    np.testing.assert_array_equal(lz[wall], np.asarray(old_map.elevation)[wall])
    # (the 2 m wall's face is seen one cell deep: the 3 x 3 median of 0 m and 2 m cells
    # gives it 1 m, a step no wheel takes, and the fill behind it keeps that)
    assert lz[wall].min() > min(height, 1.0) - 0.1


@pytest.mark.parametrize("side", [0.0, 2.5])
def test_a_gap_between_two_rocks_stays_open_at_the_robots_width_and_no_wider(side):
    # two 0.9 m rocks with a 7 m gap (|y| <= 3.5; the robot is 5.5 m wide), approached on the
    # gap's centre line and 2.5 m off it
    truth = scene(
        lambda x, y: np.where((np.abs(x - 4.6) < 0.6) & (np.abs(y) > 3.5) & (np.abs(y) < 9), 0.9, 0)
    )
    old, old_map = seen_from(truth, [(x, side) for x, _ in APPROACH], camera_height=None)
    mem, local = seen_from(truth, [(x, side) for x, _ in APPROACH])
    xx, yy, lz, tz = grid(local, truth)
    corridor = (xx > 3.0) & (xx < 9.0) & (np.abs(yy) <= 2.75)
    assert lz[corridor].max() < 0.1  # open, at the robot's width
    rock = (np.abs(xx - 4.6) < 0.45) & (np.abs(yy) > 3.6) & (np.abs(yy) < 6.0)
    assert np.percentile(lz[rock], 5) > 0.8  # the rocks beside it stay: the gap is no wider
    # behind the rocks next to the gap, the shadows are the ground, not a rock-top plateau
    behind = mem.filled(local) & (xx > 5.8) & (xx < 9.0) & (np.abs(yy) > 3.6) & (np.abs(yy) < 6)
    assert behind.sum() > 150
    old_z = np.asarray(old_map.elevation)[behind]
    assert np.mean(lz[behind] > 0.3) < 0.02 and np.mean(old_z > 0.3) >= np.mean(lz[behind] > 0.3)


def test_a_pit_seen_from_its_rim_is_not_filled_flat_and_is_marked_filled():
    # a 1 m deep, 4 m wide pit past a flat rim: its near wall and floor are hidden
    truth = scene(lambda x, y: np.where((np.abs(x - 7.0) < 2.0) & (np.abs(y) < 2.0), -1.0, 0.0))
    old, old_map = seen_from(truth, APPROACH, camera_height=None)
    mem, local = seen_from(truth, APPROACH)
    xx, yy, lz, tz = grid(local, truth)
    pit = (np.abs(xx - 7.0) < 1.95) & (np.abs(yy) < 1.95)
    hidden = pit & mem.filled(local)
    assert hidden.sum() > 200
    bound = mem.bound(local)
    assert np.isfinite(bound[hidden]).mean() > 0.5  # the lines of sight crossed the pit
    assert np.all(tz[hidden] <= bound[hidden])  # ... and bound the truth there
    assert np.all(lz[hidden] <= bound[hidden] + 1e-12)
    # deeper than the old fill (which took the rim where nothing lower was near), not flat
    assert lz[hidden].mean() < np.asarray(old_map.elevation)[hidden].mean() - 0.1
    assert lz[hidden].mean() < -0.5 and np.median(lz[hidden]) < -0.5


def test_line_of_sight_bounds_hold_on_rough_ground_with_the_legs_occluding(robot):
    # every bound from every place (the simulator's cameras on the robot, its legs hiding
    # ground) is above the true height, within the stereo noise: the base camp's ridge seen
    # obliquely from both sides of its gap, and a boulder field
    sc = scenarios.base_camp(seed=5)
    rx, gy = sc.info["ridge_x"], sc.info["ridge_gap_y"]
    bf = scenarios.boulder_field(seed=1)
    cases = [
        (sc.terrain, [(rx - d, gy + s, 0.06 * s) for d in (8.0, 3.0) for s in (-5.0, 5.0)]),
        (bf.terrain, [(bf.start.x + d, bf.start.y, 0.0) for d in (0.0, 3.0)]),
    ]
    for truth, places in cases:
        sim = ao.sim.Simulator(robot, truth, seed=0)
        for x, y, yaw in places:
            sim.reset(robot.nominal_stance(ao.Pose2(x, y, yaw), truth))
            obs = sim.observe_terrain()
            vp = np.asarray(sim.measure().base.translation)
            bound = line_of_sight_bounds(obs, (vp[0], vp[1], vp[2] + 0.35), NOISE, 1.2)
            xx, yy = np.meshgrid(obs.x, obs.y)
            tz = truth.height_at(np.column_stack([xx.ravel(), yy.ravel()]), outside="nan")
            tz = np.asarray(tz).reshape(xx.shape)
            ok = np.isfinite(bound) & np.isfinite(tz)
            assert ok.sum() > 500, (x, y)
            assert np.all(tz[ok] <= bound[ok] + 0.05), (x, y, float((tz - bound)[ok].max()))


def test_the_base_camp_ridge_casts_a_lower_phantom_wall(robot):
    # the 0.9 m ridge of the base camp seen from its approach side, 2.5 m off the gap's centre
    # line (the robot's path at the gap's mouth), at 10 m down to 3 m: behind the rocks
    # beside the gap, the old fill raised the hidden ground to the rocks' top
    sc = scenarios.base_camp(seed=5)
    rx, gy = sc.info["ridge_x"], sc.info["ridge_gap_y"]
    sim = ao.sim.Simulator(robot, sc.terrain, seed=0)
    old, mem = TerrainMemory(camera_height=None), TerrainMemory()
    for x in np.arange(rx - 10.0, rx - 2.9, 1.0):
        sim.reset(robot.nominal_stance(ao.Pose2(float(x), gy - 2.5, 0.0), sc.terrain))
        obs = sim.observe_terrain()
        vp = np.asarray(sim.measure().base.translation)
        old.add(obs, vp)
        mem.add(obs, vp)
    before, after = old.local(obs), mem.local(obs)
    xx, yy, lz, tz = grid(after, sc.terrain)
    dy = np.abs(yy - gy)
    corridor = (xx > rx - 1.0) & (xx < rx + 3.6) & (dy <= 2.75)
    assert lz[corridor].max() - tz[corridor].max() < 0.1  # the gap's corridor stays open
    # within 3 m behind the rocks that flank the gap (up to 9 m from its centre)
    near = mem.filled(after) & (xx > rx + 0.65) & (xx < rx + 3.6) & (dy > 3.5) & (dy <= 9.0)
    old_excess = np.asarray(before.elevation)[near] - tz[near]
    new_excess = lz[near] - tz[near]
    assert near.sum() > 500
    assert np.mean(old_excess > 0.3) > 0.3  # the premise: a phantom wall
    assert np.mean(new_excess > 0.3) < 0.5 * np.mean(old_excess > 0.3)
    assert np.mean(new_excess) < 0.7 * np.mean(old_excess)
