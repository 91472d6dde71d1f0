r"""Where to put one foot: the foothold QP of paper Fig. 8 (R, S, D, X) and its verification.

For leg ``i`` of a stance, with the chassis fixed:

- **R** reachable: the foot inside the leg's reach polygon at the region's height
  (:meth:`AthleteModel.reach_polygon`, intersected at the lowest and highest point of the
  region's plane);
- **S** stable: after touch-down the CoM is inside the support polygon with ``margin``
  (:func:`~athlete_opt.footholds.stable.stable_set`: linear in the foot position);
- **D** desirable: progress ``d . (p - p_now) >= min_progress`` along the unit ``direction``;
- **X** acceptable terrain: inside one convex region of
  :class:`~athlete_opt.footholds.regions.RegionMap`, on its fitted plane.

One QP per region near the leg, decision variable the foot position ``p = (x, y, z)`` [m]:

.. math::

    \min_p\ & -d^\top p_{xy} + \tfrac{w}{2}\,|p - p_{\text{nom}}|^2 \\
    \text{s.t.}\ & a x + b y - z = -c \quad\text{(on the region's plane } z = ax + by + c) \\
    & A_X p_{xy} \le b_X,\ A_R p_{xy} \le b_R,\ -d^\top p_{xy} \le -d^\top p_{\text{now}}
      - \text{min\_progress},\ A_S p_{xy} \le b_S

(``p_nom``: the leg's nominal foothold for the current chassis pose, lifted onto the region's
plane, ``w = pull``; the isotropic pull keeps the QP well conditioned). The region's
feasible polygon ``X ∩ R ∩ D ∩ S`` is computed first by clipping, so a region that cannot
contain the foot costs no solve. Regions are examined lazily: R's cheap tests (distance,
vertices, bounding boxes) run on all of them at once, each remaining region gets a lower
bound of its objective, and a region is clipped and solved only while its bound could still
beat the optima handed to the verification; so the ranking below is that of solving every
region, and the regions never needed keep the stage ``"skipped"``. The optima are ranked by
their objective (Algorithm 1's "X's": progress, less the pull, so of two footholds with equal
progress the one nearer the nominal place comes first; with the default weak pull this is the
order of progress) and verified in that order until ``p`` pass: the foot is put on the terrain
(``z = terrain.height_at(xy)``), the leg's IK must succeed, the stance after touch-down must
keep the CoM margin (exactly, with the CoM of that stance) and be torque-feasible
(:func:`~athlete_opt.stability.contact_forces`).

Before any of this the leg must be liftable: the CoM of the stance with the leg raised by
``lift_height`` must be inside the polygon of the other feet by ``swing_margin`` and that
stance torque-feasible; otherwise the status is ``NEEDS_SHIFT``
(see :func:`~athlete_opt.footholds.shift.solve_shift`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from qpsolvers import Problem, Solution

from athlete_opt._checks import check_stance, finite, unit_direction
from athlete_opt.errors import InvalidInput, Unreachable
from athlete_opt.footholds.problem import (
    DEFAULT_LIFT_HEIGHT,
    FootholdProblem,
    StanceMemo,
    nominal_xy,
)
from athlete_opt.footholds.reach import (
    ReachMemo,
    clip_polygon_groups,
    reach_halfspaces,
    reach_polygon_range,
)
from athlete_opt.footholds.regions import Region, RegionArrays, RegionMap
from athlete_opt.footholds.stable import StableSet, stable_set
from athlete_opt.qp import QPOutcome, StackedWarmStart, check_solver, confirmed, solve_stacked
from athlete_opt.stability.forces import ForceResult, solve_contact_forces
from athlete_opt.stability.lookup import GridLookup
from athlete_opt.stability.problem import ContactForceProblem, feet_friction
from athlete_opt.stability.support import support_margin
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

__all__ = [
    "FootholdAttempt",
    "FootholdCandidate",
    "FootholdProblem",
    "FootholdResult",
    "build_foothold_qp",
    "solve_foothold",
    "solve_foothold_problem",
]

QPSolve = Callable[[Problem], QPOutcome]

#: Default position of an attempt not solved (read-only, shared; solved ones get their own).
_NAN3 = np.full(3, np.nan)
_NAN3.flags.writeable = False
_EMPTY2 = np.zeros((0, 2))
_EMPTY2.flags.writeable = False

#: Extra margin [m] S is built with: the CoM moves a little with the leg (verified exactly).
_COM_ALLOWANCE = 0.02


@dataclass
class FootholdCandidate:
    """One verified foothold.

    Attributes:
        position: ``(3,)`` foot contact point [m], world; ``z = terrain.height_at(xy)``.
        stance: the stance AFTER touch-down (chassis unchanged, this foot at ``position`` and
            in contact, its normal the terrain's).
        margin: CoM margin [m] of that stance's support polygon
            (:func:`~athlete_opt.stability.support_margin`).
        progress: ``d . (position - foot now)`` [m] along the unit direction.
        region_index: index of its region in :attr:`FootholdResult.regions`.
        torque_utilization: max ``|tau| / limit`` of that stance (:func:`contact_forces`).
        normal: ``(3,)`` terrain normal at the foot.
        forces: the :class:`~athlete_opt.stability.ForceResult` of that stance.
        problem: the region's QP; ``solution``: its solution.
    """

    position: np.ndarray
    stance: Stance
    margin: float
    progress: float
    region_index: int
    torque_utilization: float
    normal: np.ndarray
    forces: ForceResult = field(repr=False)
    problem: Problem = field(repr=False)
    solution: Solution = field(repr=False)

    def __repr__(self) -> str:
        return (
            f"FootholdCandidate(position={np.round(self.position, 3).tolist()}, "
            f"progress={self.progress:.3f} m, margin={self.margin:.3f} m, "
            f"torque={self.torque_utilization:.2f}, region={self.region_index})"
        )


@dataclass
class FootholdAttempt:
    """What happened to one nearby region.

    Attributes:
        region_index: index in :attr:`FootholdResult.regions`.
        stage: how far it got: ``"reach"`` (R ∩ X empty), ``"progress"`` (D cut it),
            ``"stable"`` (S cut it), ``"qp"`` (the solve failed), ``"ik"``, ``"terrain"`` (no
            height there), ``"margin"``, ``"torque"`` (failed that verification),
            ``"candidate"`` (accepted), ``"unused"`` (solved, not needed: ``p`` were accepted
            with more progress), ``"skipped"`` (not examined: ``p`` were accepted before a
            lower bound of its objective could beat theirs, so it was neither clipped nor
            solved).
        feasible_polygon: ``(k, 2)`` X ∩ R ∩ D ∩ S for this region (empty if cut).
        reach_polygon: ``(m, 2)`` R at this region's heights.
        position: QP optimum ``(3,)`` (NaN if not solved).
        progress: its progress [m] (NaN if not solved).
        objective: its QP objective ``-d . p + pull/2 |p - p_nom|^2`` up to a constant
            (NaN if not solved; lower is better: the verification order).
        problem: the QP (None if not built), ``solution``: its solution.
        message: details of a failure.
    """

    region_index: int
    stage: str
    feasible_polygon: np.ndarray
    reach_polygon: np.ndarray
    position: np.ndarray = field(default_factory=lambda: _NAN3)
    progress: float = math.nan
    objective: float = math.nan
    problem: Problem | None = field(default=None, repr=False)
    solution: Solution | None = field(default=None, repr=False)
    message: str = ""


@dataclass
class FootholdResult:
    """Answer of :func:`solve_foothold`, with what ``ao.viz`` needs to draw paper Fig. 8.

    Attributes:
        status: ``OK`` (at least one candidate); ``NEEDS_SHIFT`` (the leg cannot be lifted:
            CoM outside the other feet's polygon by ``swing_margin`` or that stance not
            torque-feasible); ``NO_REGION`` (no acceptable terrain in reach in the desired
            direction); ``UNSTABLE`` (regions in reach, none keeps the margin);
            ``UNREACHABLE`` / ``TORQUE_LIMIT`` (every QP optimum failed that verification);
            ``INFEASIBLE`` / ``SOLVER_ERROR`` (the QPs failed).
        candidates: up to ``p`` :class:`FootholdCandidate`, best objective first (most
            progress, ties to the one nearest the nominal foothold).
        leg: the leg.
        stance: the stance the solve started from.
        swing_stance: the stance with the leg lifted (the five-foot stance of the swing).
        swing_margin: CoM margin [m] of ``swing_stance`` (in the other feet's polygon).
        swing_forces: :class:`ForceResult` of ``swing_stance`` (None if not checked).
        direction: unit ``(2,)`` direction of progress.
        origin: ``(2,)`` current foot xy (progress is measured from it).
        nominal: ``(2,)`` nominal foothold the objective pulls to.
        margin: requested margin after touch-down [m].
        regions: the nearby :class:`Region` objects considered (X).
        attempts: one :class:`FootholdAttempt` per region.
        reach_polygon: R at the height of the best candidate (else of the current foot).
        stable: the :class:`StableSet` S, built at the current CoM with a 2 cm allowance for
            the CoM moving with the leg (``stable.active`` False: every point is stable).
        problem: the QP of the best candidate (None if none).
        build_time: time spent building the QPs, the region lookup and the clipping [s].
        solve_time: total backend time of the QPs [s].
        verify_time: time spent in IK, margins and contact forces [s].
        total_time: wall-clock time of the whole call [s].
        message: why the status is not OK (empty when OK).
    """

    status: Status
    candidates: list[FootholdCandidate]
    leg: int
    stance: Stance = field(repr=False)
    swing_stance: Stance | None = field(repr=False)
    swing_margin: float
    swing_forces: ForceResult | None = field(repr=False)
    direction: np.ndarray
    origin: np.ndarray
    nominal: np.ndarray
    margin: float
    regions: list[Region] = field(repr=False)
    attempts: list[FootholdAttempt] = field(repr=False)
    reach_polygon: np.ndarray = field(repr=False)
    stable: StableSet | None = field(repr=False)
    problem: Problem | None = field(default=None, repr=False)
    build_time: float = 0.0
    solve_time: float = 0.0
    verify_time: float = 0.0
    total_time: float = 0.0
    message: str = ""

    @property
    def success(self) -> bool:
        """True only when ``status`` is OK."""
        return self.status.success

    @property
    def best(self) -> FootholdCandidate | None:
        """The candidate with the most progress (None if none)."""
        return self.candidates[0] if self.candidates else None

    @property
    def problems(self) -> list[Problem]:
        """Every QP built: one per examined region with a non-empty feasible polygon."""
        return [a.problem for a in self.attempts if a.problem is not None]

    @property
    def counts(self) -> dict[str, int]:
        """How many regions ended at each stage (see :attr:`FootholdAttempt.stage`)."""
        out: dict[str, int] = {}
        for a in self.attempts:
            out[a.stage] = out.get(a.stage, 0) + 1
        return out

    def summary(self) -> str:
        """One line per candidate plus the status."""
        lines = [
            f"foothold leg {self.leg}: {self.status.name}, {len(self.candidates)} candidate(s), "
            f"{len(self.regions)} regions near, {len(self.problems)} QPs, "
            f"total {1e3 * self.total_time:.1f} ms (QP {1e3 * self.solve_time:.1f} ms)"
        ]
        lines += [f"  {c!r}" for c in self.candidates]
        if self.message:
            lines.append(f"  {self.message}")
        return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------------------------


# ---------------------------------------------------------------------------------------------
# the QP of one region
# ---------------------------------------------------------------------------------------------


@dataclass
class _RegionQP:
    problem: Problem | None
    feasible: np.ndarray
    reach: np.ndarray
    stage: str  # "ok" or the stage that emptied it
    #: the QP's rows stacked ``[G; A]``, ``[h; b]`` (``problem``'s arrays are views of them)
    stacked: np.ndarray | None = None
    bound: np.ndarray | None = None


def _objective(
    direction: np.ndarray, nominal: np.ndarray, region: Region, pull: float
) -> tuple[np.ndarray, np.ndarray]:
    """``P, q`` of ``-d . p_xy + pull/2 |p - p_nom|^2`` with ``p_nom`` on the region's plane."""
    a, b, c = region.plane.tolist()
    nx, ny = float(nominal[0]), float(nominal[1])
    nz = a * nx + b * ny + c  # region.height(nominal)
    P = np.zeros((3, 3))
    P[0, 0] = P[1, 1] = P[2, 2] = pull
    return P, np.array(
        [-float(direction[0]) - pull * nx, -float(direction[1]) - pull * ny, -pull * nz]
    )


def _region_qp(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    region: Region,
    direction: np.ndarray,
    origin: np.ndarray,
    nominal: np.ndarray,
    stable: StableSet,
    min_progress: float | None,
    pull: float,
    reach_margin: float,
    memo: ReachMemo | None = None,
) -> _RegionQP:
    if memo is None:
        memo = ReachMemo(robot, leg, stance.chassis, reach_margin)
    z_lo, z_hi = region.z_range
    reach, a_r, b_r, (rx0, rx1, ry0, ry1) = memo.get(z_lo, z_hi)
    if reach.shape[0] < 3:
        return _RegionQP(None, np.zeros((0, 2)), reach, "reach")
    x0, x1, y0, y1 = region.bbox
    if x1 < rx0 or x0 > rx1 or y1 < ry0 or y0 > ry1:
        return _RegionQP(None, np.zeros((0, 2)), reach, "reach")
    a_x, b_x = region.halfspaces
    # R, then D, then S: the same polygons as clipping by each in turn
    groups = [(a_r, b_r)]
    stages = ["reach"]
    if min_progress is not None:
        groups.append((-direction[None, :], np.array([-(direction @ origin) - min_progress])))
        stages.append("progress")
    if stable.active:
        groups.append((stable.A, stable.b))
        stages.append("stable")
    poly, cut = clip_polygon_groups(region.polygon, groups)
    if cut >= 0:
        return _RegionQP(None, poly, reach, stages[cut])
    # the rows [X; R; D; S] and the plane row, in one array (G and A are views of it)
    rows = a_x.shape[0] + sum(a.shape[0] for a, _ in groups)
    pa, pb, pc = region.plane.tolist()
    M = np.zeros((rows + 1, 3))
    M[:rows, :2] = np.concatenate([a_x, *(a for a, _ in groups)])
    M[rows, 0] = pa
    M[rows, 1] = pb
    M[rows, 2] = -1.0
    bound = np.concatenate([b_x, *(b for _, b in groups), [-pc]])
    P, q = _objective(direction, nominal, region, pull)
    problem = Problem(P, q, M[:rows], bound[:rows], M[rows:], bound[rows:])
    return _RegionQP(problem, poly, reach, "ok", M, bound)


def build_foothold_qp(
    robot: AthleteModel,
    stance: Stance,
    leg: int | str,
    region: Region,
    direction: Sequence[float] | np.ndarray,
    margin: float = 0.1,
    *,
    com: np.ndarray | None = None,
    min_progress: float | None = 0.0,
    pull: float = 0.2,
    reach_margin: float = 0.05,
    nominal: Sequence[float] | np.ndarray | None = None,
) -> Problem:
    """The foothold QP of ``leg`` on one ``region`` (see the module docstring).

    Decision variable ``x = (px, py, pz)`` [m], world frame: ``min 1/2 x'Px + q'x`` s.t.
    ``Gx <= h`` (rows: region X, reach R, progress D, stability S) and ``Ax = b`` (the
    region's plane).

    Args:
        robot: the robot model.
        stance: the current stance (chassis fixed).
        leg: the leg to place.
        region: an acceptable region (from :class:`RegionMap`).
        direction: ``(2,)`` direction of progress (normalised here).
        margin: CoM margin after touch-down [m], >= 0.
        com: CoM after touch-down to build S with (default ``stance.com``).
        min_progress: D's lower bound [m] on progress (None: no D row).
        pull: weight ``w`` [1/m] of the pull to the nominal foothold, > 0.
        reach_margin: margin of the reach polygon [m].
        nominal: ``(2,)`` xy [m] the objective pulls to (default: the leg's hexagon place
            under the current chassis pose).

    Returns:
        The ``qpsolvers.Problem``. Its constraints may be infeasible (the region out of
        reach, say): :func:`solve_foothold` clips first and skips those. Solve it with
        :func:`~athlete_opt.stability.solve_qp_problem` (any backend) or an active-set
        backend: measured on proxsuite 0.8, proxqp with qpsolvers' default settings reports
        thin feasible sets (a few cm wide, common where R just overlaps X) as primal
        infeasible.

    Raises:
        InvalidInput: bad arguments.
    """
    check_stance(robot, stance)
    i = robot.leg_index(leg)
    d = unit_direction(direction)
    margin = finite(margin, "margin [m]", nonneg=True)
    pull = finite(pull, "pull [1/m]", positive=True)
    if not isinstance(region, Region):
        raise InvalidInput(f"region must be a Region of a RegionMap, got {type(region).__name__}")
    others = [j for j in stance.contact_legs if j != i]
    c = stance.com if com is None else np.asarray(com, dtype=float)
    stable = stable_set(stance.feet[others, :2], c, margin)
    origin = stance.feet[i, :2].copy()
    nominal = nominal_xy(robot, stance, i, nominal)
    built = _region_qp(
        robot,
        stance,
        i,
        region,
        d,
        origin,
        nominal,
        stable,
        None if min_progress is None else finite(min_progress, "min_progress [m]"),
        pull,
        reach_margin,
    )
    if built.problem is not None:
        return built.problem
    # The clipping said empty; still return the QP (infeasible) so it can be inspected.
    reach = built.reach
    a_x, b_x = region.halfspaces
    a_r, b_r = reach_halfspaces(reach)
    rows_a, rows_b = [a_x, a_r], [b_x, b_r]
    if min_progress is not None:
        rows_a.append(-d[None, :])
        rows_b.append(np.array([-(d @ origin) - min_progress]))
    if stable.active:
        rows_a.append(stable.A)
        rows_b.append(stable.b)
    a_xy = np.vstack(rows_a)
    pa, pb, pc = region.plane
    return Problem(
        *_objective(d, nominal, region, pull),
        np.hstack([a_xy, np.zeros((a_xy.shape[0], 1))]),
        np.concatenate(rows_b),
        np.array([[pa, pb, -1.0]]),
        np.array([-pc]),
    )


# ---------------------------------------------------------------------------------------------
# the solve
# ---------------------------------------------------------------------------------------------


def _forces(
    robot: AthleteModel,
    stance: Stance,
    mu: float | np.ndarray,
    solver: str,
    qp: QPSolve | None = None,
) -> ForceResult:
    """:func:`~athlete_opt.stability.contact_forces` of a stance derived from the validated one."""
    return solve_contact_forces(ContactForceProblem.from_checked(robot, stance, mu), solver, qp=qp)


def _swing(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    lift_height: float,
    swing_margin: float,
    check_torque: bool,
    feet_mu: float | np.ndarray | None,
    force_solver: str,
    max_torque: float,
    force_qp: QPSolve | None = None,
) -> tuple[Stance | None, float, ForceResult | None, str]:
    """Swing stance, its margin, its forces, and why the leg cannot be lifted ('' if it can).

    ``feet_mu``: the friction of the torque check, :func:`feet_friction` of ``stance`` (the
    swing foot moves straight up, so every foot keeps its xy and its friction).
    """
    if stance.contacts[leg]:
        try:
            swing = stance.lifted(leg, lift_height)
        except Unreachable as exc:
            return (
                None,
                math.nan,
                None,
                (
                    f"leg {leg} cannot be lifted {lift_height:.2f} m straight up from this chassis "
                    f"pose ({exc}); shift the chassis"
                ),
            )
    else:
        swing = stance
    m5 = support_margin(swing)
    if m5 < swing_margin:
        return (
            swing,
            m5,
            None,
            (
                f"with leg {leg} lifted the CoM is {m5:.3f} m inside the polygon of the other feet "
                f"(needs {swing_margin:.3f} m): shift the chassis first (solve_shift)"
            ),
        )
    fr = None
    if check_torque:
        fr = _forces(robot, swing, feet_mu, force_solver, force_qp)
        if fr.success and fr.max_utilization > max_torque:
            return (
                swing,
                m5,
                fr,
                (
                    f"with leg {leg} lifted the joints would work at {fr.max_utilization:.2f} of "
                    f"their limits (> max_torque {max_torque:.2f}): shift the chassis first"
                ),
            )
        if not fr.success:
            return (
                swing,
                m5,
                fr,
                (
                    f"with leg {leg} lifted the other feet cannot hold the robot: {fr.status.name} "
                    f"({fr.message}); shift the chassis first (solve_shift)"
                ),
            )
    return swing, m5, fr, ""


@dataclass
class _Timing:
    """Time spent per phase of one foothold solve [s]."""

    build: float = 0.0
    solve: float = 0.0
    verify: float = 0.0


@dataclass
class _Context:
    """What every phase of one foothold solve shares (all validated by FootholdProblem)."""

    pb: FootholdProblem
    qp_solve: QPSolve
    force_solver: str
    origin: np.ndarray
    nominal: np.ndarray
    near: list[Region]
    others: list[int]
    stable: StableSet
    memo: ReachMemo
    attempts: list[FootholdAttempt]
    timing: _Timing
    feet_mu: float | np.ndarray | None
    force_qp: QPSolve | StackedWarmStart | None = None
    #: backend of the direct stacked path of the region QPs (None: every QP via qp_solve)
    direct: str | None = None
    #: warm starts of that path (the warm solvers)
    warm: StackedWarmStart | None = None


def _foothold(
    pb: FootholdProblem,
    qp_solve: QPSolve,
    force_solver: str,
    t_start: float,
    force_qp: QPSolve | StackedWarmStart | None = None,
    direct: tuple[str | None, StackedWarmStart | None] = (None, None),
    memo: StanceMemo | None = None,
) -> FootholdResult:
    """The solve of :func:`solve_foothold_problem` (``pb`` already validated).

    Four steps: the swing check (:func:`_swing`), the build (regions near the leg, R's cheap
    cuts and a lower bound of each remaining region's QP objective), the lazy solve
    (:func:`_ranked_optima`: regions clipped and their QPs solved in the order of the bound,
    only as far as the verification needs) and the verification (:func:`_verify`).
    """
    check_solver(force_solver)
    robot, stance, i = pb.robot, pb.stance, pb.leg
    origin = stance.feet[i, :2].copy()
    nominal = pb.nominal.copy()
    common = dict(
        leg=i,
        stance=stance,
        direction=pb.direction,
        origin=origin,
        nominal=nominal,
        margin=pb.margin,
    )
    timing = _Timing()
    t0 = time.perf_counter()

    def swing_check() -> tuple:
        # friction under the feet, looked up once: the swing check and every candidate use it
        feet_mu = feet_friction(stance, pb.terrain, pb.mu) if pb.check_torque else None
        return feet_mu, _swing(
            robot,
            stance,
            i,
            pb.lift_height,
            pb.swing_margin,
            pb.check_torque,
            feet_mu,
            force_solver,
            pb.max_torque,
            force_qp,
        )

    if memo is None:
        feet_mu, (swing, m5, fr5, why) = swing_check()
    else:  # a warm solver: the same stance object and settings give the same swing check
        mu_key = pb.mu if pb.mu is None or isinstance(pb.mu, float) else _mu_key(pb.mu)
        key = (
            "swing",
            i,
            id(pb.terrain),
            pb.lift_height,
            pb.swing_margin,
            pb.check_torque,
            mu_key,
            force_solver,
            pb.max_torque,
        )
        feet_mu, (swing, m5, fr5, why) = memo.get(stance, key, swing_check)
    timing.verify += time.perf_counter() - t0
    if why:
        return FootholdResult(
            Status.NEEDS_SHIFT,
            [],
            swing_stance=swing,
            swing_margin=m5,
            swing_forces=fr5,
            regions=[],
            attempts=[],
            reach_polygon=np.zeros((0, 2)),
            stable=None,
            verify_time=timing.verify,
            total_time=time.perf_counter() - t_start,
            message=why,
            **common,
        )
    ctx, pending = _build(pb, qp_solve, force_solver, origin, nominal, timing, feet_mu)
    # the candidates' contact-force QPs share one shape (every foot in contact): each starts
    # from the multipliers of the one before (within this call: the same input, the same run)
    ctx.force_qp = StackedWarmStart() if force_qp is None else force_qp
    ctx.direct, ctx.warm = direct
    candidates = _verify(ctx, _ranked_optima(ctx, pending))
    if candidates:
        best_z = float(candidates[0].position[2])
        status, message = Status.OK, ""
    else:
        best_z = float(stance.feet[i, 2])
        status, message = _failure(ctx.attempts, ctx.near, pb.margin)
    reach_now = reach_polygon_range(robot, i, stance.chassis, best_z, best_z, pb.reach_margin)
    return FootholdResult(
        status,
        candidates,
        swing_stance=swing,
        swing_margin=m5,
        swing_forces=fr5,
        regions=ctx.near,
        attempts=ctx.attempts,
        reach_polygon=reach_now,
        stable=ctx.stable,
        problem=candidates[0].problem if candidates else None,
        build_time=timing.build,
        solve_time=timing.solve,
        verify_time=timing.verify,
        total_time=time.perf_counter() - t_start,
        message=message,
        **common,
    )


def _build(
    pb: FootholdProblem,
    qp_solve: QPSolve,
    force_solver: str,
    origin: np.ndarray,
    nominal: np.ndarray,
    timing: _Timing,
    feet_mu: float | np.ndarray | None,
) -> tuple[_Context, list[tuple[float, int]]]:
    """Regions near the leg, S, R's cheap cuts; ``(bound, k)`` of the regions left, sorted.

    Every region gets its :class:`FootholdAttempt` here, as ``"skipped"`` until it is
    examined (``"reach"`` at once when R's distance or bounding-box test cuts it).
    """
    t0 = time.perf_counter()
    robot, stance, i, d = pb.robot, pb.stance, pb.leg, pb.direction
    g = robot.leg
    hip = robot.hip_position(i, stance.chassis)
    reach_r = g.hip_offset + g.thigh + g.shin
    near = pb.regions.regions_near(hip[:2], reach_r)
    others = [j for j in stance.contact_legs if j != i]
    # S at the CoM with the foot where it is now (+ an allowance); verified exactly below
    stable = stable_set(stance.feet[others, :2], stance.com, pb.margin + _COM_ALLOWANCE)
    memo = ReachMemo(robot, i, stance.chassis, pb.reach_margin)
    attempts, pending = _screen(near, pb.regions.arrays(), hip, reach_r, memo, d, nominal, pb.pull)
    pending.sort()
    ctx = _Context(
        pb,
        qp_solve,
        force_solver,
        origin,
        nominal,
        near,
        others,
        stable,
        memo,
        attempts,
        timing,
        feet_mu,
    )
    timing.build += time.perf_counter() - t0
    return ctx, pending


def _examine(ctx: _Context, k: int) -> float | None:
    """Clip region ``k`` and solve its QP; its objective (None if empty or failed)."""
    pb, att = ctx.pb, ctx.attempts[k]
    t0 = time.perf_counter()
    rq = _region_qp(
        pb.robot,
        pb.stance,
        pb.leg,
        ctx.near[k],
        pb.direction,
        ctx.origin,
        ctx.nominal,
        ctx.stable,
        pb.min_progress,
        pb.pull,
        pb.reach_margin,
        ctx.memo,
    )
    ctx.timing.build += time.perf_counter() - t0
    att.stage, att.feasible_polygon, att.reach_polygon = rq.stage, rq.feasible, rq.reach
    att.problem = rq.problem
    if rq.problem is None:
        return None
    out = None
    if ctx.direct is not None:  # the backend called on the stacked rows (same arguments)
        t0 = time.perf_counter()
        sol = solve_stacked(
            ctx.direct,
            rq.problem.P,
            rq.problem.q,
            rq.stacked,
            rq.bound,
            rq.bound.shape[0] - 1,
            warm=ctx.warm,
        )
        if sol is not None:
            sol.problem = rq.problem
            out = QPOutcome(sol, Status.OK, "", time.perf_counter() - t0)
    if out is None:  # not solved cleanly: the full path (and its failure statuses)
        out = ctx.qp_solve(rq.problem)
    ctx.timing.solve += out.solve_time
    att.solution = out.solution
    if out.status is not Status.OK:
        att.stage, att.message = "qp", out.message
        return None
    x = np.array(out.solution.x, dtype=float)
    att.position = x
    # progress and objective ((0.5 x) P x + q x) on plain floats: 3-vectors, where numpy's
    # per-call cost dominates (the same sums, up to the last bit of their order)
    xl = x.tolist()
    dx, dy = pb.direction.tolist()
    ox, oy = ctx.origin.tolist()
    att.progress = dx * (xl[0] - ox) + dy * (xl[1] - oy)
    half = [0.5 * v for v in xl]
    rows = rq.problem.P.tolist()
    quad = sum(sum(half[i] * rows[i][j] for i in range(3)) * xl[j] for j in range(3))
    lin = sum(qv * v for qv, v in zip(rq.problem.q.tolist(), xl, strict=True))
    att.objective = quad + lin
    att.stage = "unused"
    return att.objective


def _ranked_optima(
    ctx: _Context, pending: list[tuple[float, int]], tol: float = 1e-6
) -> Iterator[int]:
    """Regions with a QP optimum, best objective first, examined only as far as needed.

    The order is :func:`_rank`'s over every region (objective within ``tol`` of the best of a
    group: a tie, broken by the region index), so the answers are those of solving every
    region; a region is examined only when its bound (:func:`_objective_bound`) could beat
    the best optimum not yet handed out.
    """
    solved: list[tuple[float, int]] = []  # (objective, k), not yet handed out
    n = 0
    while True:
        while n < len(pending) and (not solved or pending[n][0] <= min(o for o, _ in solved) + tol):
            obj = _examine(ctx, pending[n][1])
            n += 1
            if obj is not None:
                solved.append((obj, pending[n - 1][1]))
        if not solved:
            return
        best = min(o for o, _ in solved)
        group = sorted(k for o, k in solved if o - best <= tol)
        solved = [(o, k) for o, k in solved if o - best > tol]
        yield from group


def _verify(ctx: _Context, ranked: Iterator[int]) -> list[FootholdCandidate]:
    """Verify the optima in ``ranked`` order until ``p`` pass; the candidates, by progress."""
    pb = ctx.pb
    timing = ctx.timing
    candidates: list[FootholdCandidate] = []
    grid = None
    while len(candidates) < pb.p:
        t0 = time.perf_counter()
        other0 = timing.build + timing.solve
        k = next(ranked, None)  # may examine more regions (build and solve time)
        if k is not None:
            if grid is None:
                grid = GridLookup(pb.terrain)  # bitwise Terrain.height_at / normal_at / ...
            cand = _verify_one(ctx, k, *_look_up(ctx, k, grid))
            if cand is not None:
                candidates.append(cand)
        timing.verify += time.perf_counter() - t0 - (timing.build + timing.solve - other0)
        if k is None:
            break
    order_c = _rank([(c.progress, n) for n, c in enumerate(candidates)])
    return [candidates[n] for _, n in order_c]


def _look_up(ctx: _Context, k: int, grid: GridLookup) -> tuple[float, np.ndarray, float]:
    """Terrain height, normal and friction at region ``k``'s optimum (only where verified).

    Each ranked optimum is verified at most once, so it is looked up once; the optima never
    verified (the ranking stops at ``p`` candidates) are not looked up at all.
    """
    pb = ctx.pb
    x, y = ctx.attempts[k].position[:2].tolist()
    z = grid.height(x, y)
    if math.isfinite(z):
        nrm = np.array(grid.normal(x, y))
        mu = grid.friction(x, y) if pb.check_torque and pb.mu is None else math.nan
    else:
        nrm, mu = np.array([0.0, 0.0, 1.0]), math.nan
    return z, nrm, mu


def _verify_one(
    ctx: _Context, k: int, z: float, nrm: np.ndarray, foot_mu: float
) -> FootholdCandidate | None:
    """Put region ``k``'s optimum on the terrain and check IK, margin and torques."""
    pb, att = ctx.pb, ctx.attempts[k]
    robot, stance, i = pb.robot, pb.stance, pb.leg
    if not math.isfinite(z):
        att.stage, att.message = "terrain", "terrain height unknown at the optimum"
        return None
    pos = np.array([att.position[0], att.position[1], z])
    if not (math.isfinite(nrm[0]) and math.isfinite(nrm[1]) and math.isfinite(nrm[2])):
        # a known height beside unknown cells (a camera map's edge): no surface normal
        att.stage, att.message = "terrain", "terrain normal unknown at the optimum"
        return None
    try:
        after = stance.with_foot(i, pos, contact=True, normal=nrm)
    except Unreachable as exc:
        att.stage, att.message = "ik", f"leg IK fails at the optimum on the terrain: {exc}"
        return None
    m_after = support_margin(after)
    if m_after < pb.margin - 1e-9:
        # The CoM moved with the leg: rebuild S at the CoM of this stance and retry once.
        after2, pos2, dt, prob2, sol2 = _retry_region(
            robot,
            stance,
            i,
            ctx.near[k],
            pb.direction,
            ctx.origin,
            ctx.nominal,
            ctx.others,
            after.com,
            pb.margin + (pb.margin - m_after) + _COM_ALLOWANCE,
            pb.min_progress,
            pb.pull,
            pb.reach_margin,
            ctx.qp_solve,
            pb.terrain,
        )
        ctx.timing.solve += dt
        if after2 is None or support_margin(after2) < pb.margin - 1e-9:
            att.stage = "margin"
            att.message = f"margin after touch-down {m_after:.3f} m < {pb.margin:.3f} m"
            return None
        after, pos = after2, pos2
        att.problem, att.solution = prob2, sol2
        att.position = pos.copy()
        att.progress = float(pb.direction @ (pos[:2] - ctx.origin))
        nrm = after.normals[i]
        m_after = support_margin(after)
        if pb.check_torque and pb.mu is None:
            foot_mu = GridLookup(pb.terrain).friction(float(pos[0]), float(pos[1]))
    fr = None
    util = math.nan
    if pb.check_torque:
        if pb.mu is not None:
            fr = _forces(pb.robot, after, pb.mu, ctx.force_solver, ctx.force_qp)
        else:
            mus = np.array(ctx.feet_mu, dtype=float)
            mus[i] = foot_mu
            fr = _forces(pb.robot, after, mus, ctx.force_solver, ctx.force_qp)
        util = fr.max_utilization
        if not fr.success or util > pb.max_torque:
            att.stage = "torque"
            att.message = f"{fr.status.name} (utilisation {util:.2f}): {fr.message}"
            return None
    att.stage = "candidate"
    return FootholdCandidate(
        pos.copy(),
        after,
        m_after,
        att.progress,
        k,
        util,
        np.asarray(nrm, float),
        fr,
        att.problem,
        att.solution,
    )


def _screen(
    near: list[Region],
    arrays: RegionArrays,
    hip: np.ndarray,
    reach_r: float,
    memo: ReachMemo,
    d: np.ndarray,
    nominal: np.ndarray,
    pull: float,
) -> tuple[list[FootholdAttempt], list[tuple[float, int]]]:
    r"""R's cheap cuts of every region near the leg, and a bound of the others' QP objective.

    A region is cut (stage ``"reach"``, before any clipping) when its bounding box is farther
    than ``reach_r`` from the hip (its reach polygon is then ``(0, 2)``), when every vertex
    lies outside one half-plane of the reach polygon of its height band (what
    :func:`clip_polygon` finds first; an empty reach polygon's row ``0 x <= -1`` cuts
    everything), or when its bounding box misses the reach polygon's. The others are
    ``"skipped"`` until examined, with a lower bound of their QP objective
    ``-d . p_xy + w/2 |p - p_nom|^2 - w/2 |p_nom|^2`` (``p_nom`` on the region's plane): the
    feasible set lies in the region and in R's box ``B``, so the objective is at least
    ``max(min_v -d . v, min_B -d . x) + w/2 dist(p_nom_xy, B ∩ box)^2 - w/2 |p_nom|^2``
    (``v`` the region's vertices), less a rounding allowance. One vectorized pass over all
    regions (the reach polygons of their height bands padded to one array).

    Returns:
        The attempts (one per region, in order) and ``(bound, k)`` of the regions left.
    """
    n = len(near)
    attempts: list[FootholdAttempt | None] = [None] * n
    pending: list[tuple[float, int]] = []
    if not n:
        return [], pending
    idx = np.array([r.index for r in near])
    boxes = arrays.bbox[idx]
    hx, hy = float(hip[0]), float(hip[1])
    ex = np.maximum(np.maximum(boxes[:, 0] - hx, 0.0), hx - boxes[:, 1])
    ey = np.maximum(np.maximum(boxes[:, 2] - hy, 0.0), hy - boxes[:, 3])
    far = np.hypot(ex, ey) > reach_r
    for k in np.flatnonzero(far).tolist():
        attempts[k] = _attempt(k, "reach", np.zeros((0, 2)))
    ks = np.flatnonzero(~far)
    if not ks.size:
        return attempts, pending  # type: ignore[return-value]
    # reach polygon of each region's height band (memoized), as padded arrays per band
    # (one memo lookup per distinct height range, not per region)
    zk = arrays.z_key[idx[ks]]
    uniq = np.unique(zk)
    band_of: dict[int, int] = {}
    bands: list[tuple] = []
    band_u = []
    for u in uniq.tolist():
        hit = memo.get(*arrays.z_ranges[u])
        b_ = band_of.get(id(hit))
        if b_ is None:
            b_ = band_of[id(hit)] = len(bands)
            bands.append(hit)
        band_u.append(b_)
    band = np.array(band_u, dtype=np.intp)[np.searchsorted(uniq, zk)]
    band_l = band.tolist()
    counts = [h[1].shape[0] for h in bands]
    rmax = max(counts)
    nb = len(bands)
    a_all = np.zeros((nb, rmax, 2))
    b_all = np.ones((nb, rmax))  # padding rows 0 x <= 1 cut nothing
    # every band's rows in one scatter (flat row indices band * rmax + row)
    rows_at = [n_ * rmax + r for n_, c in enumerate(counts) for r in range(c)]
    if rows_at:
        a_all.reshape(-1, 2)[rows_at] = np.concatenate([h[1] for h in bands])
        b_all.reshape(-1)[rows_at] = np.concatenate([h[2] for h in bands])
    rboxes = np.array([h[3] for h in bands], dtype=float)
    empty = np.array([h[0].shape[0] < 3 for h in bands])
    verts = arrays.vertices[idx[ks]]  # (k, M, 2), padded with a repeated vertex
    # every vertex outside one half-plane of the band's reach polygon
    # (a . v on plain products: bitwise einsum("krj,kmj->krm"), at a third of its cost)
    ab = a_all[band]
    dots = ab[:, :, 0:1] * verts[:, None, :, 0] + ab[:, :, 1:2] * verts[:, None, :, 1]
    outside = dots - b_all[band][:, :, None] > 1e-12
    cut = np.logical_or.reduce(np.logical_and.reduce(outside, axis=2), axis=1)
    bx, rb = boxes[ks], rboxes[band]
    miss = (
        (bx[:, 1] < rb[:, 0])
        | (bx[:, 0] > rb[:, 1])
        | (bx[:, 3] < rb[:, 2])
        | (bx[:, 2] > rb[:, 3])
    )
    miss |= empty[band]
    # the objective bound (see above), for every region at once
    dx, dy = float(d[0]), float(d[1])
    nx, ny = float(nominal[0]), float(nominal[1])
    bx0, bx1 = np.maximum(bx[:, 0], rb[:, 0]), np.minimum(bx[:, 1], rb[:, 1])
    by0, by1 = np.maximum(bx[:, 2], rb[:, 2]), np.minimum(bx[:, 3], rb[:, 3])
    lin_box = -((dx * (bx1 if dx > 0.0 else bx0)) + dy * (by1 if dy > 0.0 else by0))
    lin_poly = -np.maximum.reduce(verts[:, :, 0] * dx + verts[:, :, 1] * dy, axis=1)
    qx = np.maximum(np.maximum(bx0 - nx, 0.0), nx - bx1)
    qy = np.maximum(np.maximum(by0 - ny, 0.0), ny - by1)
    planes = arrays.plane[idx[ks]]
    nz = planes[:, 0] * nx + planes[:, 1] * ny + planes[:, 2]
    lb = np.maximum(lin_box, lin_poly) + 0.5 * pull * (
        qx * qx + qy * qy - nx * nx - ny * ny - nz * nz
    )
    lb -= 1e-9 * (1.0 + np.abs(lb))
    keep = (~(cut | miss)).tolist()
    lbl = lb.tolist()
    polys = [bands[b_][0] for b_ in band_l]
    for n_, k in enumerate(ks.tolist()):
        if keep[n_]:
            attempts[k] = _attempt(k, "skipped", polys[n_])
            pending.append((lbl[n_], k))
        else:
            attempts[k] = _attempt(k, "reach", polys[n_])
    return attempts, pending  # type: ignore[return-value]


#: The fields of an attempt not examined after its reach polygon (see :func:`_attempt`).
_ATTEMPT_DEFAULTS = {
    "position": _NAN3,
    "progress": math.nan,
    "objective": math.nan,
    "problem": None,
    "solution": None,
    "message": "",
}


def _attempt(k: int, stage: str, reach: np.ndarray) -> FootholdAttempt:
    """``FootholdAttempt(k, stage, _EMPTY2, reach)`` without the dataclass ``__init__``."""
    a = object.__new__(FootholdAttempt)
    d = a.__dict__
    d["region_index"] = k
    d["stage"] = stage
    d["feasible_polygon"] = _EMPTY2
    d["reach_polygon"] = reach
    d.update(_ATTEMPT_DEFAULTS)
    return a


def _rank(items: list[tuple[float, int]], tol: float = 1e-6) -> list[tuple[float, int]]:
    """Sort ``(merit, index)`` pairs by merit, most first, with deterministic ties.

    Merit within ``tol`` [m] of the first of a group counts as a tie, broken by the index,
    so every backend gives the same order.
    """
    items = sorted(items, key=lambda t: -t[0])
    out: list[tuple[float, int]] = []
    n = 0
    while n < len(items):
        m = n
        while m + 1 < len(items) and items[n][0] - items[m + 1][0] <= tol:
            m += 1
        out.extend(sorted(items[n : m + 1], key=lambda t: t[1]))
        n = m + 1
    return out


def _retry_region(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    region: Region,
    d: np.ndarray,
    origin: np.ndarray,
    nominal: np.ndarray,
    others: list[int],
    com: np.ndarray,
    margin: float,
    min_progress: float | None,
    pull: float,
    reach_margin: float,
    qp_solve: QPSolve,
    terrain: Terrain,
) -> tuple[Stance | None, np.ndarray | None, float, Problem | None, Solution | None]:
    """Re-solve one region with S rebuilt at ``com``: (stance after, foot, time, QP, solution)."""
    stable = stable_set(stance.feet[others, :2], com, margin)
    rq = _region_qp(
        robot, stance, leg, region, d, origin, nominal, stable, min_progress, pull, reach_margin
    )
    if rq.problem is None:
        return None, None, 0.0, None, None
    out = qp_solve(rq.problem)
    if out.status is not Status.OK:
        return None, None, out.solve_time, rq.problem, out.solution
    xy = np.asarray(out.solution.x[:2], dtype=float)
    grid = GridLookup(terrain)
    z = grid.height(float(xy[0]), float(xy[1]))
    if not math.isfinite(z):
        return None, None, out.solve_time, rq.problem, out.solution
    pos = np.array([xy[0], xy[1], z])
    nrm = np.array(grid.normal(float(xy[0]), float(xy[1])))
    if not np.all(np.isfinite(nrm)):
        return None, None, out.solve_time, rq.problem, out.solution
    try:
        after = stance.with_foot(leg, pos, contact=True, normal=nrm)
    except Unreachable:
        return None, None, out.solve_time, rq.problem, out.solution
    return after, pos, out.solve_time, rq.problem, out.solution


def _failure(attempts: list[FootholdAttempt], near: list[Region], margin: float) -> tuple:
    counts: dict[str, int] = {}
    for a in attempts:
        counts[a.stage] = counts.get(a.stage, 0) + 1
    desc = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
    if not near:
        return Status.NO_REGION, "no acceptable terrain region within the leg's reach"
    if counts.get("torque"):
        return Status.TORQUE_LIMIT, (
            f"every foothold in reach overloads a joint after touch-down (regions: {desc})"
        )
    if counts.get("ik") or counts.get("terrain"):
        return Status.UNREACHABLE, f"no QP optimum is reachable on the terrain (regions: {desc})"
    if counts.get("qp"):
        msg = next(a.message for a in attempts if a.stage == "qp")
        st = Status.SOLVER_ERROR if "failed" in msg else Status.INFEASIBLE
        return st, f"the foothold QPs failed: {msg} (regions: {desc})"
    if counts.get("stable") or counts.get("margin"):
        return Status.UNSTABLE, (
            f"acceptable terrain is in reach but no foothold keeps a {margin:.3f} m CoM margin "
            f"after touch-down (regions: {desc})"
        )
    return Status.NO_REGION, (
        f"{len(near)} acceptable regions near the leg, none inside its reach in the desired "
        f"direction (regions: {desc})"
    )


def solve_foothold(
    robot: AthleteModel,
    stance: Stance,
    leg: int | str,
    terrain: Terrain,
    direction: Sequence[float] | np.ndarray,
    p: int = 3,
    margin: float = 0.1,
    solver: str = "proxqp",
    *,
    swing_margin: float = 0.05,
    lift_height: float = DEFAULT_LIFT_HEIGHT,
    min_progress: float | None = 0.0,
    pull: float = 0.2,
    mu: float | np.ndarray | None = None,
    check_torque: bool = True,
    regions: RegionMap | None = None,
    reach_margin: float = 0.05,
    force_solver: str | None = None,
    max_torque: float = 1.0,
    nominal: Sequence[float] | np.ndarray | None = None,
) -> FootholdResult:
    """Best ``p`` footholds for ``leg`` from ``stance`` (chassis fixed): paper Fig. 8.

    See the module docstring for the QP and the verification.

    Args:
        robot: the robot model.
        stance: the current stance.
        leg: the leg to place (index or ``"leg3"``).
        terrain: the terrain (its regions come from :func:`acceptable_regions` unless
            ``regions`` is given).
        direction: ``(2,)`` direction of progress (world xy; normalised here).
        p: number of candidates wanted (>= 1).
        margin: CoM margin [m] of the stance after touch-down, >= 0.
        solver: qpsolvers backend of the foothold QPs.
        swing_margin: CoM margin [m] the other feet's polygon needs while the leg swings;
            below it the status is ``NEEDS_SHIFT``.
        lift_height: foot lift [m] of the swing stance.
        min_progress: smallest progress [m] of a candidate (D); None drops D.
        pull: weight [1/m] of the pull to the nominal foothold (small: progress dominates).
        mu: friction coefficient(s) for the torque checks (default: the terrain's layer).
        check_torque: verify the swing stance and each candidate with
            :func:`~athlete_opt.stability.contact_forces`.
        regions: a :class:`RegionMap` of ``terrain`` (default: the cached one).
        reach_margin: margin [m] of the reach polygons.
        force_solver: backend of the contact-force QPs (default: ``solver``).
        max_torque: largest accepted torque utilisation [-] of the swing stance and of each
            candidate (1.0: the effort limits; lower keeps a reserve).
        nominal: ``(2,)`` world xy [m] the objective pulls the foot to (default: the leg's
            place in the nominal hexagon under the current chassis pose). With a larger
            ``pull`` it makes a placement step: the foot lands near ``nominal + d / pull``.

    Returns:
        A :class:`FootholdResult` (a failure is a status with a message, never an exception).

    Raises:
        InvalidInput: bad arguments (a wrong shape, a negative margin, ...).
        UnknownName: unknown leg or solver.
    """
    t_start = time.perf_counter()
    check_solver(solver)
    problem = FootholdProblem(
        robot,
        stance,
        leg,
        terrain,
        direction,
        p,
        margin,
        swing_margin=swing_margin,
        lift_height=lift_height,
        min_progress=min_progress,
        pull=pull,
        mu=mu,
        check_torque=check_torque,
        regions=regions,
        reach_margin=reach_margin,
        max_torque=max_torque,
        nominal=nominal,
    )
    return _foothold(
        problem, confirmed(solver), force_solver or solver, t_start, direct=_direct(solver, None)
    )


#: Backends whose region QPs go straight to the backend on their stacked rows.
_DIRECT_BACKENDS = frozenset(("daqp", "proxqp"))


def _mu_key(mu: object) -> object:
    """A hashable key of a friction argument (a number or an array)."""
    if isinstance(mu, (int, float)):
        return float(mu)
    a = np.asarray(mu, dtype=float)
    return (a.shape, a.tobytes())


def _direct(
    solver: str, warm: StackedWarmStart | None
) -> tuple[str | None, StackedWarmStart | None]:
    """The direct path of the region QPs for ``solver`` (``(None, None)``: none)."""
    if solver in _DIRECT_BACKENDS:
        return solver, warm
    return None, None


def solve_foothold_problem(
    problem: FootholdProblem,
    solver: str = "proxqp",
    *,
    force_solver: str | None = None,
    qp: QPSolve | None = None,
    force_qp: QPSolve | None = None,
) -> FootholdResult:
    """:func:`solve_foothold` of a validated :class:`FootholdProblem`.

    Args:
        problem: the problem.
        solver: qpsolvers backend of the foothold QPs.
        force_solver: backend of the contact-force QPs (default: ``solver``).
        qp: a callable solving one ``qpsolvers.Problem`` into a
            :class:`~athlete_opt.qp.QPOutcome` instead of ``solver``; its failures are
            confirmed by :func:`~athlete_opt.qp.confirm_failure`. Or a
            :class:`~athlete_opt.qp.StackedWarmStart` (the warm solvers on daqp / proxqp): the
            direct path of the cold call, daqp started from the last multipliers of the same
            QP shape.
        force_qp: the same for the contact-force (min-max) QPs instead of ``force_solver``.

    Returns:
        A :class:`FootholdResult`.

    Raises:
        InvalidInput: ``problem`` is not a :class:`FootholdProblem`.
        UnknownName: unknown backend.
    """
    t_start = time.perf_counter()
    if not isinstance(problem, FootholdProblem):
        raise InvalidInput(f"problem must be a FootholdProblem, got {type(problem).__name__}")
    check_solver(solver)
    return _solve_problem(problem, solver, force_solver, qp, force_qp, None, t_start)


def _solve_problem(
    problem: FootholdProblem,
    solver: str,
    force_solver: str | None,
    qp: QPSolve | StackedWarmStart | None,
    force_qp: QPSolve | StackedWarmStart | None,
    memo: StanceMemo | None,
    t_start: float,
) -> FootholdResult:
    """:func:`solve_foothold_problem` (checked), with a warm solver's :class:`StanceMemo`."""
    if qp is None or isinstance(qp, StackedWarmStart):
        direct = _direct(solver, qp)
        return _foothold(
            problem, confirmed(solver), force_solver or solver, t_start, force_qp, direct, memo
        )
    return _foothold(
        problem, confirmed(solver, qp), force_solver or solver, t_start, force_qp, memo=memo
    )
