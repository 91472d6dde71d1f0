"""The move planner's search: depth-first chronological backtracking over Algorithm 1.

Each node's branches come from :meth:`~athlete_opt.moves.generate.MoveGenerator.
select_good_moves`, most favoured first. The budget counts: at most ``max_moves`` moves deep
and ``max_nodes`` expansions, so the same problem gives the same plan on any machine; a
wall-clock ``timeout`` applies only when the caller sets one. Stances already reached (to
3 cm / 0.02 rad) are not expanded twice, and once a branch's subtree has failed its near twins
among the siblings (a step of the same leg within 0.4 m, a shift within 0.1 m: the foothold
QP's candidates are often a few centimetres apart, or across a region corner) are not
tried: they would repeat the same search. Likewise a roll whose subtree failed is not tried
again from a stance with the same chassis pose (to ``ROLL_BIN``) that it would end at the
same progress with the same feet lifted (:func:`roll_signature`): after a sibling step of
one foot the same roll runs into the same dead end, and trying it after every permutation
of the steps around it was most of the expansions of the atlas' deepest searches; the memo
tells such rolls apart by the feet they leave owed a step (:func:`owed_feet`), so a roll
that failed with a foot left behind is tried again once that foot has stepped. At the
plan's end two sibling steps that both settle one foot (:func:`settle_twins`) are one
branch too, and a free step of a leg that had no step at its parent is searched in any
order (:meth:`Node.redundant`). A chassis shift that leaves a foot owed a step and unable
to lift (:func:`strands`) is tried after that foot's step, not before
(:func:`steps_before_stranding`: a reordering, nothing is dropped).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from athlete_opt.commands import Command, Roll, Rotate, ShiftChassis, Step
from athlete_opt.errors import SolveError
from athlete_opt.moves.feasibility import margin_of
from athlete_opt.moves.generate import Move, MoveGenerator, end_lag
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.settings import MoveBudget
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.status import Status

__all__ = [
    "SearchOutcome",
    "depth_first",
    "owed",
    "owed_feet",
    "roll_signature",
    "settle_twins",
    "settled",
    "similar",
    "steps_before_stranding",
    "strands",
    "visit_key",
]

#: Sibling steps of one leg whose targets are this close [m] (horizontally, and within
#: ``_TWIN_DZ`` in height) count as the same branch once the first one's subtree failed.
#: The foothold QP's candidates of one leg are the optima of neighbouring regions, pressed
#: against the edge or corner they share: side by side ~0.23 m apart, across a corner
#: 0.32-0.35 m (0.3 m let those through: the atlas' deepest searches tried both, after every
#: permutation of the other legs' steps).
TWIN_STEP = 0.4
_TWIN_DZ = 0.05
#: The same for sibling chassis shifts [m].
TWIN_SHIFT = 0.1
#: Progress bin [m] of :func:`roll_signature` (the roll increment of the default settings).
ROLL_BIN = 0.05
#: Failed subtrees after which a roll of the same :func:`roll_signature` is not tried again.
DEAD_ROLL_TRIES = 1
#: The dead-roll memo tells rolls apart by the feet they leave owed a step (:func:`owed_feet`).
DEAD_ROLL_OWED = True
#: Shifts that strand a foot go after that foot's step (:func:`steps_before_stranding`).
STEP_BEFORE_STRAND = True
#: Torque utilisation over the planner's ratio below which a foot counts as liftable for
#: :func:`strands`: a foot just past the limit comes free when a neighbour steps (a few
#: percent of the load moves), one well past it stays stranded.
STRAND_SLACK = 0.01


@dataclass
class Node:
    """A search node: a stance, its progress and the moves that led to it."""

    stance: Stance
    s: float
    depth: int
    commands: list = field(default_factory=list)
    stances: list = field(default_factory=list)
    rationale: list = field(default_factory=list)
    progress: list = field(default_factory=list)
    margins: list = field(default_factory=list)
    free_leg: int = -1
    free_alone: frozenset[int] = frozenset()
    step_leg: int = -1
    roll_sig: tuple | None = None

    def redundant(self, mv: Move) -> bool:
        """``mv`` adds nothing a sibling branch does not try already.

        A second step of the foot that the move leading here stepped, at the same progress
        (the chassis has not moved, so the first step could have gone there directly); a
        free step that the free step leading here should have followed: free steps at the
        same progress commute (each moves one foot that no roll waits for), so the search
        tries them in increasing leg order only, not every permutation of the same steps.
        A leg in ``free_alone`` had no step at the parent (:attr:`Move.alone`): no sibling
        branch steps it first, so its step here is searched whatever its order.
        """
        if abs(mv.s_after - self.s) > 1e-9 or mv.target is None:
            return False
        if mv.leg == self.step_leg:
            return True
        return mv.free and 0 <= mv.leg < self.free_leg and mv.leg not in self.free_alone

    def child(self, mv: Move) -> Node:
        """The node ``mv`` leads to."""
        same = abs(mv.s_after - self.s) < 1e-9
        return Node(
            stance=mv.stances[-1],
            s=mv.s_after,
            depth=self.depth + 1,
            commands=self.commands + mv.commands,
            stances=self.stances + mv.stances,
            rationale=self.rationale + mv.rationale,
            progress=self.progress + [mv.s_after] * len(mv.commands),
            margins=self.margins + mv.margins,
            free_leg=mv.leg if mv.free and same else -1,
            free_alone=mv.alone if mv.free and same else frozenset(),
            step_leg=mv.leg if mv.target is not None and same else -1,
            roll_sig=roll_signature(self.stance, mv),
        )


@dataclass
class SearchOutcome:
    """What the search found: the goal node or the best one, and why it stopped.

    ``nodes`` counts the expansions after the root's.
    """

    node: Node
    found: bool
    status: Status
    nodes: int
    blocked: str


def _twin(a: Command, b: Command) -> bool:
    if isinstance(a, Step) and isinstance(b, Step):
        ta, tb = np.asarray(a.target, dtype=float), np.asarray(b.target, dtype=float)
        return (
            a.leg == b.leg
            and float(np.linalg.norm(ta[:2] - tb[:2])) < TWIN_STEP
            and abs(float(ta[2] - tb[2])) < _TWIN_DZ
        )
    if isinstance(a, ShiftChassis) and isinstance(b, ShiftChassis):
        return float(np.linalg.norm(np.asarray(a.delta) - np.asarray(b.delta))) < TWIN_SHIFT
    if isinstance(a, Roll) and isinstance(b, Roll):
        return abs(a.distance - b.distance) < 0.1 and abs(a.heading - b.heading) < 0.05
    return False


def similar(a: Move, b: Move) -> bool:
    """``a`` and ``b`` are near twins: the same kinds of command, each near the other's.

    Steps of the same leg to targets within ``TWIN_STEP`` [m] (and ``_TWIN_DZ`` in height),
    shifts within ``TWIN_SHIFT`` [m], rolls within 0.1 m and 0.05 rad. The foothold QP's
    ``p`` candidates of one leg are often such twins (a few centimetres apart sideways):
    once one of them led nowhere, its twin's subtree is the same search again.
    """
    if len(a.commands) != len(b.commands):
        return False
    return all(_twin(x, y) for x, y in zip(a.commands, b.commands, strict=True))


def settle_twins(robot: AthleteModel, path: ChassisPath, tol: float, a: Move, b: Move) -> bool:
    """``a`` and ``b`` are steps of one leg that both settle its foot at the plan's end.

    At the end of the plan no roll follows: a step counts only for the goal test, which
    asks each foot to be within ``tol`` [m] of its place there (:func:`settled`). Two steps
    of the same foot (to heights within ``_TWIN_DZ``) that both bring it within ``tol``
    pass that test alike; once one's subtree failed (the other feet could not be settled
    after it), the other's is the same search for the other feet.
    """
    if len(a.commands) != 1 or len(b.commands) != 1:
        return False
    ca, cb = a.commands[0], b.commands[0]
    if not (isinstance(ca, Step) and isinstance(cb, Step)) or ca.leg != cb.leg:
        return False
    if abs(float(ca.target[2]) - float(cb.target[2])) >= _TWIN_DZ:
        return False
    leg = ca.leg
    return bool(
        end_lag(robot, a.stances[-1], path)[leg] <= tol
        and end_lag(robot, b.stances[-1], path)[leg] <= tol
    )


def roll_signature(start: Stance, mv: Move) -> tuple | None:
    """What identifies a roll from ``start`` for the dead-roll memo (None: not a roll).

    The start chassis pose (x, y to ``ROLL_BIN`` [m], yaw to 0.02 rad), the end progress to
    ``ROLL_BIN``, the number of commands (plan segments) and the contact flags at its end.
    """
    if not mv.commands or not all(isinstance(c, (Roll, Rotate)) for c in mv.commands):
        return None
    p = start.pose2
    return (
        round(p.x / ROLL_BIN),
        round(p.y / ROLL_BIN),
        round(p.yaw / 0.02),
        round(mv.s_after / ROLL_BIN),
        len(mv.commands),
        mv.stances[-1].contacts.tobytes(),
    )


def owed(
    robot: AthleteModel, stance: Stance, path: ChassisPath, s: float, tol: float | None
) -> np.ndarray:
    """``(6,)`` the feet of ``stance`` (at progress ``s`` [m]) owed a step before the plan ends.

    A foot moves only when it steps or rolls, and on a straight plan a roll moves it forward
    by the progress it makes, at most what is left (``path.length - s``); the goal test asks
    every foot within ``tol`` [m] of its place at the end. A foot further behind that place
    than both together must step again (none when ``tol`` is None). A chassis shift moves no
    foot but uses up progress: it is the one move that makes feet owed. On a curved plan
    this is an estimate; the rules that use it only reorder moves or tell rolls apart.
    """
    if tol is None:
        return np.zeros(6, dtype=bool)
    return end_lag(robot, stance, path) > tol + max(0.0, path.length - s) + 1e-9


def owed_feet(
    robot: AthleteModel, stance: Stance, path: ChassisPath, s: float, tol: float | None
) -> bytes:
    """The :func:`owed` feet of ``stance``: their legs and positions to 3 cm (b"" if none)."""
    legs = np.flatnonzero(owed(robot, stance, path, s, tol))
    if not legs.size:
        return b""
    a = np.concatenate([legs, np.round(stance.feet[legs].ravel() / 0.03)])
    return a.astype(np.int64).tobytes()


def strands(
    robot: AthleteModel,
    node: Node,
    mv: Move,
    path: ChassisPath,
    tol: float | None,
    liftable: Callable[[Stance, int], bool],
    before: np.ndarray | None = None,
) -> frozenset[int]:
    """The feet a chassis shift in ``mv`` strands: newly :func:`owed` a step, and unliftable.

    A foot that the shift leaves owed a step (not the one ``mv`` steps) and that cannot be
    lifted from the shifted stance (``liftable``: the support margin and joint torques with
    it lifted). Empty for a move without a shift. ``before``: ``node``'s own :func:`owed`
    feet, when the caller has them (they are the same for every move of ``node``).
    """
    if tol is None or not any(isinstance(c, ShiftChassis) for c in mv.commands):
        return frozenset()
    if before is None:
        before = owed(robot, node.stance, path, node.s, tol)
    new = owed(robot, mv.stances[-1], path, mv.s_after, tol) & ~before
    stepped = {c.leg for c in mv.commands if isinstance(c, Step)}
    end = mv.stances[-1]
    return frozenset(
        int(i)
        for i in np.flatnonzero(new)
        if int(i) not in stepped and end.contacts[i] and not liftable(end, int(i))
    )


def steps_before_stranding(
    moves: Iterator[Move],
    robot: AthleteModel,
    node: Node,
    path: ChassisPath,
    tol: float | None,
    liftable: Callable[[Stance, int], bool],
) -> Iterator[Move]:
    """``moves`` with each shift that :func:`strands` a foot moved after that foot's next step.

    A shift that uses up the progress a foot needed (it is owed a step afterwards) and
    leaves it stretched or folded so that it cannot be lifted goes after that foot's step,
    when the foot can still step here: stepping first lands the foot where the shifted
    chassis still reaches it (the atlas' deepest searches searched every permutation of the
    other legs' steps behind such a shift, the stranded foot never lifting again). Nothing
    is dropped: a held shift is yielded right after the first step of a leg it strands, or
    at the end.
    """
    held: list[tuple[Move, frozenset[int]]] = []
    before = owed(robot, node.stance, path, node.s, tol)
    try:
        for mv in moves:
            legs = (
                strands(robot, node, mv, path, tol, liftable, before)
                if STEP_BEFORE_STRAND
                else None
            )
            if legs:
                held.append((mv, legs))
                continue
            yield mv
            if mv.target is not None and held:
                out = [h for h in held if mv.leg in h[1]]
                held = [h for h in held if mv.leg not in h[1]]
                for h, _ in out:
                    yield h
    except SolveError:
        for h, _ in held:
            yield h
        raise
    for h, _ in held:
        yield h


def visit_key(stance: Stance) -> bytes:
    """The stance to 3 cm (feet, chassis) and 0.02 rad (yaw), with its contacts."""
    p = stance.pose2
    a = np.concatenate(
        [np.round(stance.feet.ravel() / 0.03), np.round([p.x / 0.03, p.y / 0.03, p.yaw / 0.02])]
    )
    return a.astype(np.int64).tobytes() + stance.contacts.tobytes()


def settled(
    robot: AthleteModel, stance: Stance, path: ChassisPath, tolerance: float | None
) -> bool:
    """All feet down, none more than ``tolerance`` [m] behind its place at the path's end."""
    if not stance.contacts.all():
        return False
    return tolerance is None or bool(np.all(end_lag(robot, stance, path) <= tolerance))


def _better(child: Node, best: Node) -> bool:
    """Deeper progress first, then fewer moves, then all feet down."""
    if (child.s, -child.depth) > (best.s, -best.depth):
        return True
    return (
        child.s > best.s - 1e-9
        and bool(child.stance.contacts.all())
        and not bool(best.stance.contacts.all())
    )


def depth_first(
    robot: AthleteModel,
    generator: MoveGenerator,
    root: Node,
    path: ChassisPath,
    budget: MoveBudget,
) -> SearchOutcome:
    """Depth-first chronological backtracking from ``root`` to the end of ``path``."""
    t0 = time.perf_counter()
    goal = path.length - budget.goal_tolerance
    tol = budget.settle_tolerance
    if root.s >= goal and settled(robot, root.stance, path, tol):
        return SearchOutcome(root, True, Status.OK, 0, "")
    deadline = math.inf if budget.timeout is None else t0 + budget.timeout
    best, blocked, nodes = root, "", 0
    status = Status.NO_PATH
    visited = {visit_key(root.stance)}
    dead_rolls: dict[tuple, int] = {}  # roll signature: how many of its subtrees failed

    def expand(n: Node) -> Iterator[Move]:
        moves = generator.select_good_moves(n.stance, n.s, path, budget)
        return steps_before_stranding(moves, robot, n, path, tol, liftable)

    def liftable(st: Stance, leg: int) -> bool:
        swing = st.with_contacts([bool(c) and i != leg for i, c in enumerate(st.contacts)])
        ok = margin_of(swing) >= generator.settings.margin - 1e-9
        ratio = generator.settings.max_torque_ratio + STRAND_SLACK
        return ok and generator.feas.torque_ok(swing, ratio=ratio)

    # each frame: a node, its moves still to try, the moves already tried from it (a near
    # twin of a tried move is skipped: its subtree failed, the twin's would search the same)
    stack: list[tuple[Node, Iterator[Move], list[Move]]] = [(root, expand(root), [])]
    while stack:
        if time.perf_counter() > deadline:
            return SearchOutcome(best, False, Status.TIMEOUT, nodes, blocked)
        node, it, tried = stack[-1]
        try:
            mv = next(it)
        except StopIteration:
            stack.pop()
            if not budget.backtrack:
                break
            if node.roll_sig is not None:
                dead_rolls[node.roll_sig] = dead_rolls.get(node.roll_sig, 0) + 1
            continue
        except SolveError as exc:  # a QP or IK failed in a way the checks did not catch
            blocked = blocked or f"move generation failed: {exc}"
            stack.pop()
            continue
        if node.redundant(mv) or any(similar(mv, t) for t in tried):
            continue
        if (
            tol is not None
            and node.s >= goal
            and any(settle_twins(robot, path, tol, mv, t) for t in tried)
        ):
            continue
        sig = roll_signature(node.stance, mv)
        if sig is not None and DEAD_ROLL_OWED:
            sig = (*sig, owed_feet(robot, mv.stances[-1], path, mv.s_after, tol))
        if sig is not None and dead_rolls.get(sig, 0) >= DEAD_ROLL_TRIES:
            continue
        tried.append(mv)
        child = node.child(mv)
        child.roll_sig = sig
        key = visit_key(child.stance)
        if key in visited:
            continue
        if not budget.backtrack:
            stack.pop()  # greedy: the first move is the only one ever tried
        visited.add(key)
        if _better(child, best):
            best = child
        if child.s >= goal and settled(robot, child.stance, path, tol):
            return SearchOutcome(child, True, Status.OK, nodes, "")
        if child.depth >= budget.max_moves:
            continue
        if nodes >= budget.max_nodes:
            return SearchOutcome(best, False, Status.NODE_LIMIT, nodes, blocked)
        nodes += 1
        stack.append((child, expand(child), []))
    return SearchOutcome(best, False, status, nodes, blocked)
