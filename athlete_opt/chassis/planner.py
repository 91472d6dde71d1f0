"""ChassisPlanner: A* over chassis poses with the six feet frozen in the nominal hexagon."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.chassis.cost import (
    ChassisCostModel,
    PlannerParams,
    TerrainMaps,
    n_samples,
    primitive_kernel,
)
from athlete_opt.chassis.goals import HEX, HorizonGoal, PoseGoal, goal_point
from athlete_opt.chassis.plan import N_LEGS, ChassisPlan, ElevationEvent, Primitive
from athlete_opt.chassis.search import LatticeSearch, LatticeSpec
from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.geometry import Pose2
from athlete_opt.reach_limits import (
    SHIPPED_FOOT_RADIUS,
    SHIPPED_HIP_HEIGHT,
    SHIPPED_LEG,
    ReachLimits,
    positive,
    reach_limits,
)
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = ["ChassisPlanner"]

FloatArray = NDArray[np.float64]

DEFAULT_CHASSIS_RADIUS = 1.15
"""The shipped robot's chassis cylinder radius [m]."""
DEFAULT_CHASSIS_HALF_THICKNESS = 0.175
"""The shipped robot's chassis cylinder half thickness [m]."""


class ChassisPlanner:
    """A* over chassis poses ``(x, y, yaw)`` with the feet frozen in the nominal hexagon.

    Args:
        robot: the robot (nominal hexagon, chassis size, leg reach). None uses the shipped
            robot's constants. For convenience ``ChassisPlanner(terrain)`` is accepted too.
        terrain: the local terrain (e.g. the cameras' view, ~0.1 m resolution).
        cost_model: :class:`ChassisCostModel`; default ``ChassisCostModel()``.
        step: lattice spacing of the translations [m].
        n_yaw: yaw bins per turn (a multiple of 6, so that 60 deg is a whole number of bins).
        directions: 8 (king moves) or 16 (plus knight moves) translation directions.
        limits: :class:`ReachLimits`; default :func:`reach_limits` of the robot.
        search_margin: margin [m] around the box spanned by the start and the goal region
            that the search may use (a detour wider than this is not found).
        max_expansions: default expansion budget of :meth:`plan`.
        time_limit: default wall-time budget of :meth:`plan` [s]; None (default): none, the
            expansion budget alone bounds a plan (the same answer on any machine).
        straight_tolerance: a straight plan (one lattice line from the start towards the goal,
            turns in place at one end) is returned instead of the optimum when it costs at
            most this fraction more (>= 0; 0 keeps the optimum). The grid makes terrain that
            is uniform across the travel direction (a ledge at an angle) vary by a few
            percent from one lattice line to the next; that is no reason to weave.

    Raises:
        InvalidInput: a parameter is out of range.
    """

    def __init__(
        self,
        robot: AthleteModel | Terrain | None,
        terrain: Terrain | None = None,
        *,
        cost_model: ChassisCostModel | None = None,
        step: float = 0.25,
        n_yaw: int = 24,
        directions: int = 16,
        limits: ReachLimits | None = None,
        search_margin: float = 6.0,
        max_expansions: int = 300_000,
        time_limit: float | None = None,
        straight_tolerance: float = 0.05,
    ) -> None:
        if isinstance(robot, Terrain) and terrain is None:
            robot, terrain = None, robot
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        if robot is not None and not hasattr(robot, "nominal_foot_xy"):
            raise InvalidInput(f"robot must be an AthleteModel or None, got {type(robot).__name__}")
        cm = ChassisCostModel() if cost_model is None else cost_model
        if not isinstance(cm, ChassisCostModel):
            raise InvalidInput(f"cost_model must be a ChassisCostModel, got {type(cm).__name__}")
        self._step = positive(step, "step [m]")
        if (
            isinstance(n_yaw, bool)
            or not isinstance(n_yaw, (int, np.integer))
            or n_yaw < 6
            or n_yaw % 6
        ):
            raise InvalidInput(f"n_yaw must be a positive multiple of 6, got {n_yaw!r}")
        self._n_yaw = int(n_yaw)
        if directions not in (8, 16):
            raise InvalidInput(f"directions must be 8 or 16, got {directions!r}")
        self._directions = int(directions)
        self._margin = positive(search_margin, "search_margin [m]", allow_zero=True)
        self._max_expansions = budget_int(max_expansions, "max_expansions")
        self._time_limit = None if time_limit is None else positive(time_limit, "time_limit [s]")
        self._straight_tol = positive(
            straight_tolerance, "straight_tolerance [fraction]", allow_zero=True
        )
        self._robot = robot
        if robot is not None:
            rf, hh = robot.NOMINAL_FOOT_RADIUS, robot.NOMINAL_HIP_HEIGHT
            wheel = robot.leg.wheel_radius
            cr, cht = chassis_cylinder(robot)
        else:
            rf, hh, wheel = SHIPPED_FOOT_RADIUS, SHIPPED_HIP_HEIGHT, SHIPPED_LEG["wheel_radius"]
            cr, cht = DEFAULT_CHASSIS_RADIUS, DEFAULT_CHASSIS_HALF_THICKNESS
        lim = reach_limits(robot) if limits is None else limits
        if not isinstance(lim, ReachLimits):
            raise InvalidInput(f"limits must be ReachLimits, got {type(lim).__name__}")
        self._prm = PlannerParams(
            foot_radius=rf,
            hip_height=hh,
            chassis_radius=cr,
            chassis_half_thickness=cht,
            wheel_radius=wheel,
            limits=lim,
            belly_limit=hh - cht - cm.belly_margin,
            event_height=0.5 * wheel if cm.event_height is None else cm.event_height,
            event_window=2.0 * wheel if cm.event_window is None else cm.event_window,
            merge_distance=4.0 * wheel if cm.merge_distance is None else cm.merge_distance,
            tan_roll=math.tan(cm.roll_slope),
            cost=cm,
            wall_height=lim.climb if cm.wall_clearance > 0 else math.inf,
            wall_radius=wheel + cm.wall_clearance if cm.wall_clearance > 0 else 0.0,
        )
        self._terrain = terrain
        self._maps_cache: dict[int, TerrainMaps] = {}
        # foot offsets of the nominal hexagon at yaw 0 (legs 0..5), from the robot's definition
        if robot is not None:
            self._hex0 = np.asarray(robot.nominal_foot_xy(Pose2(0.0, 0.0, 0.0)), dtype=float)
        else:
            ang = np.arange(N_LEGS) * HEX
            self._hex0 = np.column_stack([rf * np.cos(ang), rf * np.sin(ang)])

    # ------------------------------------------------------------------ properties
    @property
    def terrain(self) -> Terrain:
        """The default terrain of :meth:`plan`."""
        return self._terrain

    @property
    def limits(self) -> ReachLimits:
        """The feet's vertical reach (:func:`reach_limits`)."""
        return self._prm.limits

    @property
    def belly_limit(self) -> float:
        """Largest allowed (terrain max under the chassis disk - mean foot height) [m]."""
        return self._prm.belly_limit

    @property
    def chassis_radius(self) -> float:
        """Radius of the chassis disk checked for belly clearance [m]."""
        return self._prm.chassis_radius

    @property
    def foot_radius(self) -> float:
        """Nominal foot radius [m]."""
        return self._prm.foot_radius

    @property
    def cost_model(self) -> ChassisCostModel:
        """The cost model."""
        return self._prm.cost

    @property
    def event_params(self) -> dict[str, float]:
        """``event_height``, ``event_window`` [m], ``roll_slope`` [rad], ``merge_distance`` [m]."""
        return {
            "event_height": self._prm.event_height,
            "event_window": self._prm.event_window,
            "roll_slope": math.atan(self._prm.tan_roll),
            "merge_distance": self._prm.merge_distance,
        }

    @property
    def step(self) -> float:
        """Lattice spacing [m]."""
        return self._step

    @property
    def yaw_step(self) -> float:
        """Rotation primitive [rad]."""
        return 2.0 * math.pi / self._n_yaw

    def sample_spacing(self, terrain: Terrain | None = None) -> float:
        """Target spacing ``delta`` [m] of the track samples on ``terrain``.

        ``delta = min(max(resolution, 0.05), event_window / 2)``.
        """
        t = self._terrain if terrain is None else terrain
        return min(max(t.resolution, 0.05), 0.5 * self._prm.event_window)

    def with_terrain(self, terrain: Terrain) -> ChassisPlanner:
        """A planner with the same robot and parameters on ``terrain`` (maps cache shared)."""
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        new = object.__new__(ChassisPlanner)
        new.__dict__.update(self.__dict__)
        new._terrain = terrain
        return new

    def _maps(self, terrain: Terrain) -> TerrainMaps:
        key = id(terrain)
        m = self._maps_cache.get(key)
        if m is None or m.terrain is not terrain:
            m = TerrainMaps(
                terrain,
                self.sample_spacing(terrain),
                self._prm.chassis_radius,
                self._prm.cost.undesirable_slope,
                self._prm.foot_radius + 2.0 * self._prm.event_window + 2.3 * self._step,
                self._prm.wall_radius,
                (self._prm.event_height, self._prm.event_window, self._prm.tan_roll),
            )
            if len(self._maps_cache) >= 4:
                self._maps_cache.pop(next(iter(self._maps_cache)))
            self._maps_cache[key] = m
        return m

    def foot_xy(self, pose: Pose2) -> FloatArray:
        """The six nominal foot positions ``(6, 2)`` [m] at ``pose``."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        h = self._hex0
        return np.column_stack(
            [pose.x + c * h[:, 0] - s * h[:, 1], pose.y + s * h[:, 0] + c * h[:, 1]]
        )

    # ------------------------------------------------------------------ evaluation
    def check_pose(self, pose: Pose2, terrain: Terrain | None = None) -> dict[str, Any]:
        """Constraints at one pose (on the conservative envelopes the planner uses).

        Returns:
            ``{"feasible": bool, "violations": [str, ...], "feet_z": (6,) [m]}``.

        Raises:
            InvalidInput: ``pose`` is not a Pose2.
        """
        if not isinstance(pose, Pose2):
            raise InvalidInput(f"pose must be a Pose2, got {type(pose).__name__}")
        t = self._terrain if terrain is None else terrain
        maps = self._maps(t)
        feet = self.foot_xy(pose)
        px = np.repeat(feet[:, 0:1], 2, axis=1)
        py = np.repeat(feet[:, 1:2], 2, axis=1)
        if not t.contains(pose.xy):
            raise OffMap(f"pose {pose} is off the terrain map (bounds {t.bounds} m)")
        out = primitive_kernel(
            maps,
            self._prm,
            px[..., None],
            py[..., None],
            np.full((2, 1), pose.x),
            np.full((2, 1), pose.y),
            0.0,
            0,
            True,
        )
        v = []
        if not out["on"]:
            v.append("a foot is off the map")
        if not out["reach_ok"]:
            v.append("a foot is beyond the legs' vertical reach (ReachLimits rise/drop)")
        if not out["spread_ok"]:
            v.append("the feet's height spread exceeds ReachLimits.spread")
        if not out["belly_ok"]:
            v.append("terrain under the chassis is too high for the belly clearance")
        if not out["wall_ok"]:
            v.append(
                "a wheel is beside a face higher than the robot climbs "
                "(ChassisCostModel.wall_clearance)"
            )
        return {"feasible": bool(out["feasible"][0]), "violations": v, "feet_z": out["h"][:, 0, 0]}

    def evaluate(self, poses: Sequence[Pose2], terrain: Terrain | None = None) -> ChassisPlan:
        """Cost, constraints and elevation events of any pose sequence.

        Consecutive poses must differ by a pure translation (same yaw) or a pure rotation
        (same position), e.g. a straight fixed-orientation baseline. The result's status is
        ``OK`` when every primitive is feasible, else ``INFEASIBLE`` (``message`` lists the
        offending primitives, whose cost is ``inf``).

        Raises:
            InvalidInput: fewer than one pose, or two consecutive poses that are neither a
                translation nor a rotation.
        """
        t0 = time.perf_counter()
        t = self._terrain if terrain is None else terrain
        poses = list(poses)
        if not poses or not all(isinstance(p, Pose2) for p in poses):
            raise InvalidInput("poses must be a non-empty sequence of Pose2")
        plan = self._assemble(poses, t, goal=None)
        plan.solve_time = time.perf_counter() - t0
        return plan

    def _primitive_samples(
        self, a: Pose2, b: Pose2, delta: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, int, str]:
        dyaw = b.yaw - a.yaw
        dx, dy = b.x - a.x, b.y - a.y
        rf = self._prm.foot_radius
        if abs(dyaw) <= 1e-12:
            length = math.hypot(dx, dy)
            n, n_ext = n_samples(length, delta, self._prm.event_window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            feet = self.foot_xy(a)
            px = feet[:, 0:1] + tq[None, :] * dx
            py = feet[:, 1:2] + tq[None, :] * dy
            cx = a.x + tq[n_ext : n_ext + n + 1] * dx
            cy = a.y + tq[n_ext : n_ext + n + 1] * dy
            return px, py, cx, cy, length, n_ext, "translate"
        if math.hypot(dx, dy) <= 1e-9:
            length = rf * abs(dyaw)
            n, n_ext = n_samples(length, delta, self._prm.event_window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            base = np.arctan2(self._hex0[:, 1], self._hex0[:, 0])
            ang = a.yaw + base[:, None] + tq[None, :] * dyaw
            px = a.x + rf * np.cos(ang)
            py = a.y + rf * np.sin(ang)
            return px, py, np.full(n + 1, a.x), np.full(n + 1, a.y), length, n_ext, "rotate"
        raise InvalidInput(
            f"poses {a} -> {b} are neither a translation (same yaw) nor a rotation in place "
            "(same position)"
        )

    def _assemble(self, poses: list[Pose2], terrain: Terrain, goal: Any) -> ChassisPlan:
        """Evaluate a pose sequence: primitives, tracks, events (status OK or INFEASIBLE)."""
        maps = self._maps(terrain)
        prm = self._prm
        delta = self.sample_spacing(terrain)
        prims: list[Primitive] = []
        tracks_x, tracks_y, tracks_h, cxs, cys, prim_of = [], [], [], [], [], []
        terms = dict.fromkeys(("distance", "elevation", "events", "adjacent", "terrain"), 0.0)
        infeasible = []
        for p in poses:
            if not terrain.contains(p.xy):
                raise OffMap(f"pose {p} is off the terrain map (bounds {terrain.bounds} m)")
        for k, (a, b) in enumerate(zip(poses[:-1], poses[1:], strict=True)):
            px, py, cx, cy, length, n_ext, kind = self._primitive_samples(a, b, delta)
            out = primitive_kernel(
                maps,
                prm,
                px[..., None],
                py[..., None],
                cx[:, None],
                cy[:, None],
                length,
                n_ext,
                True,
            )
            out = {key: np.asarray(val)[..., 0] for key, val in out.items()}
            px, py = px[:, n_ext : px.shape[1] - n_ext], py[:, n_ext : py.shape[1] - n_ext]
            steep, und = out["steep"], out["und"]
            if not out["feasible"]:
                infeasible.append(k)
            cost = float(out["cost"]) if out["feasible"] else math.inf
            prims.append(
                Primitive(
                    kind=kind,
                    dx=b.x - a.x if kind == "translate" else 0.0,
                    dy=b.y - a.y if kind == "translate" else 0.0,
                    dyaw=b.yaw - a.yaw if kind == "rotate" else 0.0,
                    cost=cost,
                    distance=N_LEGS * length,
                    elevation=float(out["tv"].sum()),
                    event_legs=tuple(int(i) for i in np.flatnonzero(steep)),
                    undesirable_legs=tuple(int(i) for i in np.flatnonzero(und)),
                    adjacent_pairs=int(out["adj"]),
                )
            )
            terms["distance"] += N_LEGS * length
            terms["elevation"] += prm.cost.elevation_weight * float(out["tv"].sum())
            terms["events"] += float(out["c_events"])
            terms["adjacent"] += float(out["c_adjacent"])
            terms["terrain"] += float(out["c_terrain"])
            s = 0 if k == 0 else 1
            tracks_x.append(px[:, s:])
            tracks_y.append(py[:, s:])
            tracks_h.append(out["h"][:, s:])
            cxs.append(cx[s:])
            cys.append(cy[s:])
            prim_of.append(np.full(px.shape[1] - s, k))
        if prims:
            fx = np.concatenate(tracks_x, axis=1)
            fy = np.concatenate(tracks_y, axis=1)
            fh = np.concatenate(tracks_h, axis=1)
            ctr = np.column_stack([np.concatenate(cxs), np.concatenate(cys)])
            pidx = np.concatenate(prim_of)
        else:
            feet = self.foot_xy(poses[0])
            fx, fy = feet[:, 0:1], feet[:, 1:2]
            fh = maps.lookup(fx, fy)[0]
            ctr = np.array([[poses[0].x, poses[0].y]])
            pidx = np.zeros(1, dtype=int)
        events = tuple(
            tuple(self._events(leg, fx[leg], fy[leg], fh[leg], pidx)) for leg in range(N_LEGS)
        )
        cost = float(sum(p.cost for p in prims))
        status = Status.OK if not infeasible else Status.INFEASIBLE
        msg = "" if not infeasible else f"primitives {infeasible[:10]} violate a constraint"
        return ChassisPlan(
            status=status,
            poses=list(poses),
            primitives=prims,
            cost=cost,
            expansions=0,
            solve_time=0.0,
            events=events,
            foot_tracks=np.stack([fx, fy, fh], axis=-1),
            center_track=ctr,
            cost_terms=terms,
            goal=goal,
            message=msg,
            terrain=terrain,
            foot_radius=prm.foot_radius,
        )

    def _events(
        self, leg: int, x: FloatArray, y: FloatArray, h: FloatArray, pidx: NDArray[np.int_]
    ) -> list[ElevationEvent]:
        """Elevation events along one continuous foot track (see :class:`ElevationEvent`)."""
        n = len(h)
        if n < 2:
            return []
        prm = self._prm
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        mark = np.zeros(n + 1, dtype=int)
        rise = np.zeros(n)
        lag = 1
        while lag < n:
            ds = s[lag:] - s[:-lag]
            valid = ds <= prm.event_window + 1e-9
            if lag == 1:
                valid = np.ones_like(valid)  # a single interval always counts
            if not valid.any():
                break
            d = np.abs(h[lag:] - h[:-lag])
            with np.errstate(invalid="ignore"):
                hit = valid & (d - ds * prm.tan_roll > prm.event_height)
            for i in np.flatnonzero(hit):
                mark[i] += 1
                mark[i + lag + 1] -= 1
                rise[i] = max(rise[i], d[i])
            lag += 1
        steep = np.cumsum(mark)[:n] > 0
        if not steep.any():
            return []
        idx = np.flatnonzero(steep)
        breaks = np.flatnonzero(np.diff(idx) > 1)
        runs = [
            (idx[a], idx[b])
            for a, b in zip(np.r_[0, breaks + 1], np.r_[breaks, len(idx) - 1], strict=True)
        ]
        merged: list[list[int]] = []
        for a, b in runs:
            if merged and s[a] - s[merged[-1][1]] < prm.merge_distance:
                merged[-1][1] = b
            else:
                merged.append([a, b])
        out = []
        for a, b in merged:
            out.append(
                ElevationEvent(
                    leg=leg,
                    first_primitive=int(pidx[a]),
                    last_primitive=int(pidx[b]),
                    s_start=float(s[a]),
                    s_end=float(s[b]),
                    xy_start=(float(x[a]), float(y[a])),
                    xy_end=(float(x[b]), float(y[b])),
                    rise=float(rise[a : b + 1].max()),
                )
            )
        return out

    # ------------------------------------------------------------------ planning
    def plan(
        self,
        start: Pose2,
        goal: Pose2 | PoseGoal | HorizonGoal,
        *,
        tolerance: float | None = None,
        yaw_tolerance: float | None = None,
        symmetric: bool = False,
        terrain: Terrain | None = None,
        allow_rotation: bool = True,
        max_expansions: int | None = None,
        time_limit: float | None = None,
    ) -> ChassisPlan:
        """Plan chassis moves from ``start`` to ``goal``.

        Args:
            start: the current chassis pose (the lattice is anchored on it).
            goal: a :class:`~athlete_opt.geometry.Pose2` (made a :class:`PoseGoal` with
                ``tolerance`` / ``yaw_tolerance`` / ``symmetric``), a :class:`PoseGoal` or a
                :class:`HorizonGoal`.
            tolerance: position tolerance [m] for a Pose2 goal; default the lattice step.
            yaw_tolerance: yaw tolerance [rad] for a Pose2 goal; ``>= pi`` accepts any final
                yaw; default half a yaw bin.
            symmetric: for a Pose2 goal, compare yaws modulo 60 deg.
            terrain: plan on this terrain instead of the planner's (replanning).
            allow_rotation: False forbids rotations (a fixed-orientation plan).
            max_expansions: expansion budget (default the planner's) -> ``NODE_LIMIT``.
            time_limit: wall-time budget [s] (default the planner's, none unless set) ->
                ``TIMEOUT``.

        Returns:
            A :class:`ChassisPlan`.

        Raises:
            OffMap: the start's feet, or a Pose2 goal's, are off the terrain map.
            InvalidInput: malformed start, goal, tolerances or budgets.
        """
        t0 = time.perf_counter()
        if not isinstance(start, Pose2):
            raise InvalidInput(f"start must be a Pose2, got {type(start).__name__}")
        finite_pose(start, "start")
        for flag, name in ((symmetric, "symmetric"), (allow_rotation, "allow_rotation")):
            if not isinstance(flag, (bool, np.bool_)):
                raise InvalidInput(f"{name} must be True or False, got {flag!r}")
        if isinstance(goal, Pose2):
            finite_pose(goal, "goal")
            if yaw_tolerance is not None and (
                isinstance(yaw_tolerance, bool)
                or not isinstance(yaw_tolerance, (int, float, np.integer, np.floating))
                or not math.isfinite(yaw_tolerance)
                or yaw_tolerance < 0
            ):
                raise InvalidInput(
                    f"yaw_tolerance must be a finite angle >= 0 [rad] (math.pi or more accepts "
                    f"any final yaw; None: half a yaw bin), got {yaw_tolerance!r}"
                )
            if tolerance is not None and (
                isinstance(tolerance, bool)
                or not isinstance(tolerance, (int, float, np.integer, np.floating))
                or not math.isfinite(tolerance)
                or tolerance <= 0
            ):
                raise InvalidInput(
                    f"tolerance must be a finite distance > 0 [m] (None: the lattice step "
                    f"{self._step:g} m), got {tolerance!r}"
                )
            goal = PoseGoal(
                goal,
                tolerance=self._step if tolerance is None else tolerance,
                yaw_tolerance=(0.5 * self.yaw_step + 1e-9)
                if yaw_tolerance is None
                else yaw_tolerance,
                symmetric=bool(symmetric),
            )
        elif isinstance(goal, (PoseGoal, HorizonGoal)):
            if tolerance is not None or yaw_tolerance is not None:
                raise InvalidInput(
                    "tolerance / yaw_tolerance apply to a Pose2 goal; set them on the goal object"
                )
        else:
            raise InvalidInput(
                f"goal must be a Pose2, PoseGoal or HorizonGoal, got {type(goal).__name__}"
            )
        t = self._terrain if terrain is None else terrain
        if not isinstance(t, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(t).__name__}")
        budget = (
            self._max_expansions
            if max_expansions is None
            else budget_int(max_expansions, "max_expansions")
        )
        tlim = self._time_limit if time_limit is None else positive(time_limit, "time_limit [s]")
        feet = self.foot_xy(start)
        if not np.all(t.contains(feet)):
            raise OffMap(
                f"start {start}: feet {np.flatnonzero(~t.contains(feet)).tolist()} are off the "
                f"terrain map (bounds {tuple(round(b, 3) for b in t.bounds)} m): start with "
                f"every foot (within {self._prm.foot_radius:.3g} m of the centre) on the map, "
                "or plan on a terrain that holds them"
            )
        if isinstance(goal, PoseGoal) and not t.contains(goal.pose.xy):
            raise OffMap(
                f"goal {goal.pose} is off the terrain map (bounds "
                f"{tuple(round(b, 3) for b in t.bounds)} m): give a goal on the map, or plan on "
                "a terrain that holds it"
            )
        maps = self._maps(t)
        t_maps = time.perf_counter() - t0

        def fail(status: Status, message: str, expansions: int = 0) -> ChassisPlan:
            plan = self._empty(start, t, goal, status, message)
            plan.expansions = expansions
            plan.solve_time = time.perf_counter() - t0
            plan.setup_time = t_maps
            return plan

        check = self.check_pose(start, t)
        if not check["feasible"]:
            return fail(
                Status.NO_PATH, f"start {start} is infeasible: " + "; ".join(check["violations"])
            )
        spec = LatticeSpec(
            step=self._step,
            n_yaw=self._n_yaw,
            directions=self._directions,
            margin=self._margin,
            prm=self._prm,
            hex0=self._hex0,
            delta=self.sample_spacing(t),
        )
        search = LatticeSearch(spec, maps, start, goal, t, allow_rotation, budget, tlim, t0)
        if search.empty_goal:
            return fail(
                Status.NO_PATH,
                "no lattice pose in the search area satisfies the goal (off the map, outside the "
                "search margin, or no accepted yaw)",
            )
        path, status, expansions = search.run()
        setup = t_maps + search.tile_time
        if path is None:
            msg = {
                Status.NO_PATH: "the goal cannot be reached: every path violates a constraint or"
                " leaves the search area",
                Status.NODE_LIMIT: f"expansion budget {budget} exhausted",
                Status.TIMEOUT: f"time budget {tlim} s exhausted",
            }[status]
            best = search.best_path()
            plan = self._assemble(best, t, goal) if status is not Status.NO_PATH else None
            if plan is None:
                return fail(status, msg, expansions)
            plan.status = status
            plan.message = msg + "; poses lead to the explored pose closest to the goal"
        else:
            plan = self._assemble(path, t, goal)
            if plan.status is not Status.OK:  # cannot happen: the search used the same kernel
                plan.message = "internal: re-evaluation disagrees with the search; " + plan.message
            plan.message = plan.message or (
                f"{len(path) - 1} primitives, {plan.n_events} elevation events on legs "
                f"{list(plan.legs_with_events)}"
            )
            line = self._straight(search, path, t, goal)
            if line is not None and line.cost <= plan.cost * (1.0 + self._straight_tol) + 1e-9:
                line.message = (
                    f"straight: {len(line.poses) - 1} primitives, cost {line.cost:.2f} m within "
                    f"{100 * self._straight_tol:g}% of the optimum {plan.cost:.2f} m; "
                    f"{line.n_events} elevation events on legs {list(line.legs_with_events)}"
                )
                plan = line
        plan.expansions = expansions
        plan.setup_time = setup
        plan.tiles = search.n_tiles
        plan.yaw_symmetric = search.symmetric
        plan.lattice_heading = search.heading
        plan.solve_time = time.perf_counter() - t0
        return plan

    def _straight(
        self, search: LatticeSearch, path: list[Pose2], terrain: Terrain, goal: Any
    ) -> ChassisPlan | None:
        """The cheapest feasible straight lattice plan to the goal, or None.

        Translations along the lattice's first axis from the start until the goal accepts the
        centre, with the optimum's net rotation done in place before or after them (or none,
        when the goal accepts the start's yaw). Only when the optimum itself is not straight.
        """
        start = path[0]
        turns = round((path[-1].yaw - start.yaw) / search.dth)
        if len(path) <= 2:
            return None
        s = search.s
        tx, ty = goal_point(goal)
        n_max = int(math.ceil((math.hypot(tx - start.x, ty - start.y) + goal.tolerance) / s)) + 2
        k = np.arange(n_max + 1)
        xs = start.x + k * s * search.cph
        ys = start.y + k * s * search.sph
        if search.heading == 0.0:
            xs, ys = start.x + k * s, np.full(len(k), start.y)
        inside = goal.contains_xy(xs, ys)
        if not inside.any():
            return None
        n = int(np.argmax(inside))
        if n == 0:
            return None
        candidates = []
        spins = {turns}
        if goal.yaw_free or bool(goal.accepts_yaw(start.yaw)):
            spins.add(0)
        for spin in sorted(spins, key=abs):
            yaw_end = start.yaw + spin * search.dth
            turn = [start.yaw + q * search.dth * np.sign(spin) for q in range(1, abs(spin) + 1)]
            for first in (True, False) if spin else (True,):
                yaw_line = start.yaw if first else yaw_end
                line = [
                    Pose2(float(x), float(y), yaw_line)
                    for x, y in zip(xs[: n + 1], ys[: n + 1], strict=True)
                ]
                if not first:
                    poses = [start] + [Pose2(start.x, start.y, float(a)) for a in turn] + line[1:]
                else:
                    poses = line + [Pose2(line[-1].x, line[-1].y, float(a)) for a in turn]
                if poses == path or not goal.contains(poses[-1]):
                    continue
                candidates.append(poses)
        best = None
        for poses in candidates:
            try:
                plan = self._assemble(poses, terrain, goal)
            except OffMap:
                continue
            if plan.status is Status.OK and (best is None or plan.cost < best.cost):
                best = plan
        return best

    def _empty(
        self, start: Pose2, terrain: Terrain, goal: Any, status: Status, msg: str
    ) -> ChassisPlan:
        plan = self._assemble([start], terrain, goal)
        plan.status = status
        plan.message = msg
        plan.cost = math.inf
        return plan

    def __repr__(self) -> str:
        return (
            f"ChassisPlanner(step={self._step:g} m, n_yaw={self._n_yaw}, directions="
            f"{self._directions}, terrain={self._terrain.shape} at {self._terrain.resolution:g} m)"
        )


def budget_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInput(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def chassis_cylinder(robot: AthleteModel) -> tuple[float, float]:
    """Radius and half thickness [m] of the robot's chassis collision cylinder.

    :meth:`AthleteModel.chassis_shape` read from the URDF; without a chassis cylinder there,
    the shipped robot's (the chassis planner's fallback, not the body-reach one of
    ``chassis_shape``).
    """
    shape = robot.chassis_shape()
    if shape.from_urdf:
        return shape.radius, shape.half_height
    return DEFAULT_CHASSIS_RADIUS, DEFAULT_CHASSIS_HALF_THICKNESS


def finite_pose(pose: Pose2, name: str) -> None:
    """Raise :class:`InvalidInput` naming ``name`` unless the pose's numbers are finite."""
    vals = (getattr(pose, "x", None), getattr(pose, "y", None), getattr(pose, "yaw", None))
    if not all(isinstance(v, float) and math.isfinite(v) for v in vals):
        raise InvalidInput(
            f"{name} must be a Pose2 of finite x, y [m] and yaw [rad], got {vals!r}: build it "
            "with Pose2(x, y, yaw)"
        )
