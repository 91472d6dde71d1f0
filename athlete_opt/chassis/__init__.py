"""Chassis planner: A* over chassis poses with the six feet frozen in the nominal hexagon.

The chassis planner (paper, "Chassis planner") plans within the cameras' view: the robot is a
rigid hexagon of seven points, the chassis centre and six feet at the nominal foot radius
(:meth:`~athlete_opt.robot.AthleteModel.nominal_foot_xy`), and it moves by translations in many
directions (it is omnidirectional) and rotations in place.

Lattice
    States are chassis poses ``(x0, y0) + R(phi) (i s, j s)`` with yaw ``yaw0 + k dtheta``,
    anchored at the start pose ``(x0, y0, yaw0)``, the lattice's first axis along the heading
    ``phi`` from the start towards the goal (:attr:`ChassisPlan.lattice_heading`): the
    straight line to the goal is a lattice line. ``s = step`` (0.25 m) and ``dtheta = 2 pi /
    n_yaw`` (15 deg). The primitives are translations to the 8 (or 16, adding the "knight"
    moves ``(2, 1)``, ...) neighbouring lattice points, independent of the yaw, and rotations
    in place by ``+-dtheta``. Every output pose is exactly one primitive from the previous one.

    The hexagon is invariant under a 60 deg rotation (the legs are permuted), and every cost
    and constraint below is a symmetric function of the six feet. When the goal accepts any
    yaw (``yaw_tolerance >= pi``) or compares yaw modulo 60 deg (``symmetric=True``), the search
    therefore merges yaw ``k`` and ``k + n_yaw / 6`` (6x fewer states); the output poses still
    carry the actual, continuous yaw (``yaw0`` plus the sum of the rotations, not wrapped) and
    the per-leg events are those of the actual legs.

Cost of a primitive [m]
    ``sum over the six feet of (distance travelled + elevation_weight * elevation change
    + event_penalty * (the foot's share of elevation events) + terrain_penalty * (metres of
    track in undesirable terrain)) + adjacent_penalty * sum over adjacent pairs of the smaller
    share`` (``adjacent_penalty`` is 0 by default: it would make a plan weave to put adjacent
    feet abreast of a straight face at different times). The elevation change is the total
    variation ``sum |h_{q+1} - h_q|`` of the
    terrain height (bilinear, as :meth:`~athlete_opt.terrain.Terrain.height_at`) sampled along
    the foot's track (segment or arc) every ``delta = min(max(resolution, 0.05), event_window /
    2)`` metres or less. Undesirable terrain: slope above ``undesirable_slope``, slippery, or
    unknown cells, at the samples after the first. Every term is additive along a straight
    run, so a straight run costs the same however it is cut into primitives: nothing but the
    terrain makes a plan weave. A straight lattice plan within ``straight_tolerance`` (5 %)
    of the optimum's cost is returned instead of the optimum (grid artefacts of a ledge at an
    angle are no reason to weave).

Elevation events
    A rise or drop the wheel cannot roll over: two samples of a foot's track at most
    ``event_window`` (the wheel diameter, 0.5 m) apart along it whose height difference
    exceeds ``event_height + gap * tan(roll_slope)`` (``event_height`` = half the wheel radius,
    0.125 m: a wheel rolls over a bump of half its radius and up ramps of ``roll_slope``,
    25 deg). In the search (:func:`~athlete_opt.chassis.cost.event_shares`) whether a place
    is a face is a property of the terrain (:func:`~athlete_opt.chassis.cost.face_cells`:
    cells on the segment between two cells at most ``event_window`` apart, along the axes,
    diagonals and knight directions, whose heights differ by more than ``event_height + gap
    * tan(roll_slope)``), so a face near the threshold is a face whatever the direction a
    track crosses it in and however its samples fall on the grid (tested along the track
    instead, a 0.15 m step at 0.05 m was an event head-on and none at 26.6 deg, and plans
    dog-legged across it). On a track a face is a run of intervals with an end on a face cell,
    at least one of them steeper than ``roll_slope``; it counts as one event, shared by the
    primitives that cross it in proportion to the rise each one holds (every interval of the
    run, steep or not; the track is extended by one window
    each way along the primitive's own direction to see the whole face). A straight run pays
    exactly one event per face, and a turn cannot hide a face that the track beyond it climbs
    the rest of. In a plan,
    :attr:`ChassisPlan.events` are the maximal runs of such samples along each foot's whole
    continuous track, runs closer than ``merge_distance`` (1 m) being one event (one lift
    carries the wheel over a rock).

Hard constraints, on conservative height envelopes so that they hold at every intermediate pose
    * belly: the highest terrain under the chassis disk (radius :attr:`ChassisPlanner.
      chassis_radius`, the chassis cylinder's) minus the mean foot height must stay below
      ``belly_limit = hip_height - chassis_half_thickness - belly_margin`` (1.025 m: the chassis
      rides level at the nominal hip height above the mean foot height);
    * reach: every foot's height minus the mean foot height must lie within
      ``[limits.drop, limits.rise]`` (:func:`reach_limits`, -1.19 / +0.75 m), which implies
      that any two feet differ by at most ``limits.spread`` (1.94 m); the spread is checked too.
    The envelopes: terrain height anywhere within ``delta`` of a sample lies between the min and
    max of the cells within ``e = floor(1.5 + delta / resolution)`` cells of the sample's
    nearest cell; each foot's envelope over a primitive is the min / max over its samples, and
    the constraints are checked on the worst combination of those per-foot bounds (e.g.
    ``hi_m - (hi_m + sum_{n != m} lo_n) / 6 <= rise``). Under the chassis, the max over cells
    within ``chassis_radius + delta / 2 + 2.12 resolution`` of the centre samples' nearest
    cells bounds the terrain under the disk anywhere along the primitive. Feet on fully
    unknown ground are left out of the constraints (they are penalised instead); feet and
    centre must stay on the map.

Heuristic (admissible and consistent)
    ``h(pose) = 6 * d(centre, goal region)``, where ``d`` is a lower bound of the distance from
    the chassis centre to any centre the goal accepts. Proof: every cost term is >= 0 except
    the distance term, so a path's cost is at least the total distance travelled by the feet.
    The chassis centre is the centroid of the six feet (regular hexagon, any yaw), so over any
    path ``sum_m |travel of foot m| >= sum_m |p_m(end) - p_m(start)| >= |sum_m (p_m(end) -
    p_m(start))| = 6 |c(end) - c(start)| >= 6 d(c(start), goal)``; rotations in place move the
    feet but not the centre, which only makes the bound looser. Each primitive costs at least
    ``6 |delta c|`` and ``d`` is 1-Lipschitz, so ``h`` is also consistent (no node is re-opened).

Replanning
    Per-terrain maps (packed bilinear corners, elevation envelopes, the belly max filter, flags)
    are cached per terrain object (the last four), and primitive costs are computed lazily,
    vectorised over tiles of 8 x 8 lattice states of one yaw class, only where the search goes.
    A new :meth:`ChassisPlanner.plan` from a new pose on new terrain (``terrain=`` or
    :meth:`ChassisPlanner.with_terrain`) costs the maps (~10-50 ms for 260 x 260 cells) plus
    the search: 0.02-0.8 s for a 10 m horizon on 0.1 m boulder fields
    (``benchmarks/bench_chassis.py``).
"""

from __future__ import annotations

from athlete_opt.chassis.cost import ChassisCostModel
from athlete_opt.chassis.goals import HorizonGoal, PoseGoal
from athlete_opt.chassis.plan import ChassisPlan, ElevationEvent, Primitive
from athlete_opt.chassis.planner import ChassisPlanner
from athlete_opt.reach_limits import ReachLimits, reach_limits

__all__ = [
    "ChassisCostModel",
    "ChassisPlan",
    "ChassisPlanner",
    "ElevationEvent",
    "HorizonGoal",
    "PoseGoal",
    "Primitive",
    "ReachLimits",
    "reach_limits",
]
