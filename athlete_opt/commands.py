"""The command dictionary: what an operator approves and the robot executes.

Every command is a small immutable dataclass, validated when it is built (finite numbers, legs
in ``0..5``, consistent shapes), so a command that exists is a command the executor can run.
Arrays are stored as read-only ``float64`` numpy arrays; equality and hashing compare their
values, so ``from_dict(c.to_dict()) == c`` holds for every command ``c``.

Units are SI in the world frame (x forward, y left, z up) [m]; angles in [rad]; times in [s].
Legs are numbered 0-5 counter-clockwise from the front (+x) leg; each leg has six joints, in the
order ``hip_yaw, hip_pitch, knee_pitch, knee_roll, ankle_pitch, ankle_roll``.

Serialisation: :meth:`Command.to_dict` gives a JSON-safe dict with a ``"kind"`` key;
:func:`from_dict` turns it back into the right subclass. A list of commands is written as a JSON
array by :func:`to_json` / :func:`save` and read by :func:`from_json` / :func:`load`::

    >>> cmds = [Roll(1.2, 0.0), Step(2, (1.23, -0.40, 0.51))]
    >>> from_json(to_json(cmds)) == cmds
    True
    >>> cmds[1].describe()
    'STEP leg 2 -> (1.23, -0.40, 0.51) m'

Fields that have a default may be left out of a dict (they take the default); any other missing
field, or any field the command does not have, is an error.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from athlete_opt.errors import InvalidInput, UnknownName

__all__ = [
    "Command",
    "JointMove",
    "LEG_ACTIONS",
    "LegEvent",
    "Recalibrate",
    "Roll",
    "Rotate",
    "ShiftChassis",
    "Step",
    "command_types",
    "from_dict",
    "from_json",
    "load",
    "save",
    "to_json",
]

_N_LEGS = 6
_JOINTS_PER_LEG = 6
_LEG_NAMES = tuple(str(i) for i in range(_N_LEGS))
_ALL_LEGS = tuple(range(_N_LEGS))

LEG_ACTIONS: tuple[str, ...] = ("lift", "put_down")
"""The actions of a :class:`LegEvent`."""

_REGISTRY: dict[str, type[Command]] = {}


# --------------------------------------------------------------------------- validation helpers


def _number(owner: str, name: str, value: object, unit: str) -> float:
    """``value`` as a finite float, or :class:`InvalidInput`."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)):  # type: ignore[arg-type]
        raise InvalidInput(f"{owner}.{name} must be a finite number [{unit}], got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _positive(owner: str, name: str, value: object, unit: str) -> float:
    v = _number(owner, name, value, unit)
    if v <= 0.0:
        raise InvalidInput(f"{owner}.{name} must be > 0 [{unit}], got {v:g} {unit}")
    return v


def _leg(value: object) -> int:
    """``value`` as a leg index in ``0..5``, or :class:`UnknownName`."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        if 0 <= int(value) < _N_LEGS:
            return int(value)
    raise UnknownName("leg", value, _LEG_NAMES)


def _legs(owner: str, name: str, value: object, *, allow_empty: bool) -> tuple[int, ...]:
    """Return ``value`` as a tuple of distinct legs, in the order given."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise InvalidInput(f"{owner}.{name} must be a sequence of legs (0-5), got {value!r}")
    legs = tuple(_leg(v) for v in value)
    if not legs and not allow_empty:
        raise InvalidInput(f"{owner}.{name} must name at least one leg")
    repeated = sorted({leg for leg in legs if legs.count(leg) > 1})
    if repeated:
        raise InvalidInput(f"{owner}.{name} repeats leg(s) {_join(repeated)}: {list(legs)}")
    return legs


def _array(owner: str, name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return a finite read-only float64 copy of ``value`` of ``shape`` (``None`` = any)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{owner}.{name} is not a numeric array: {e}") from None
    if raw.dtype.kind not in "iuf":
        raise InvalidInput(
            f"{owner}.{name} must be a numeric array, got dtype {raw.dtype} ({value!r:.60})"
        )
    a = np.array(raw, dtype=np.float64, copy=True)
    wanted = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if a.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, a.shape, strict=True)
    ):
        raise InvalidInput(f"{owner}.{name} must have shape {wanted}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise InvalidInput(
            f"{owner}.{name} must be finite; entry {tuple(int(i) for i in bad)} is {a[tuple(bad)]}"
        )
    a.setflags(write=False)
    return a


def _bool(owner: str, name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInput(f"{owner}.{name} must be True or False, got {value!r}")
    return bool(value)


def _fmt(x: float, digits: int) -> str:
    """Fixed-point text of ``x`` without a negative zero."""
    s = f"{x:.{digits}f}"
    return s[1:] if s.startswith("-") and float(s) == 0.0 else s


def _join(items: Iterable[object]) -> str:
    return ", ".join(str(i) for i in items)


def _encode(value: Any) -> Any:
    """JSON-safe form of a field value."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, LegEvent):
        return value.to_dict()
    if isinstance(value, (tuple, list)):
        return [_encode(v) for v in value]
    return value


def _check_fields(
    owner: str, d: Mapping[str, Any], fields: tuple[dataclasses.Field, ...], keys: tuple[str, ...]
) -> None:
    """Raise :class:`InvalidInput` naming missing required and unknown fields of ``d``.

    ``keys`` are accepted in ``d`` besides the fields (e.g. ``"kind"``).
    """
    names = [f.name for f in fields]
    required = [
        f.name
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    missing = [n for n in required if n not in d]
    extra = sorted(str(k) for k in d if k not in keys and k not in names)
    if missing or extra:
        problems = []
        if missing:
            problems.append("missing field(s) " + _join(repr(n) for n in missing))
        if extra:
            problems.append("unknown field(s) " + _join(repr(n) for n in extra))
        raise InvalidInput(f"{owner}: {'; '.join(problems)}; its fields are {_join(names)}")


# --------------------------------------------------------------------------- base class


class Command(ABC):
    """Base class of every command.

    Subclasses are frozen dataclasses that set the class attribute ``kind``; defining one
    registers it, so :func:`from_dict` can rebuild it from its :meth:`to_dict`.

    Attributes:
        kind: the command's name in serialised form (e.g. ``"roll"``).
    """

    kind: ClassVar[str]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("kind")
        if kind is None:
            return
        if not isinstance(kind, str) or not kind:
            raise TypeError(f"{cls.__name__}.kind must be a non-empty string, got {kind!r}")
        if kind in _REGISTRY and _REGISTRY[kind].__qualname__ != cls.__qualname__:
            raise TypeError(
                f"command kind {kind!r} is already taken by {_REGISTRY[kind].__qualname__}"
            )
        _REGISTRY[kind] = cls

    @abstractmethod
    def describe(self) -> str:
        """Return the one line an operator reads before approving the command."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of the command: ``{"kind": ..., <field>: <value>, ...}``.

        Arrays become nested lists of floats, tuples become lists.
        """
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            out[f.name] = _encode(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Command:
        """Rebuild a command from :meth:`to_dict` output.

        Called on :class:`Command` it dispatches on ``d["kind"]``; called on a subclass it also
        checks that the kind is that subclass's.

        Args:
            d: mapping with a ``"kind"`` key and the command's fields.

        Returns:
            The command.

        Raises:
            UnknownName: ``d["kind"]`` is not a registered kind (the message lists them).
            InvalidInput: ``d`` is not a mapping, has no ``"kind"``, misses a required field,
                has a field the command does not have, the kind is not ``cls``'s, or a field
                value is invalid.
        """
        if not isinstance(d, Mapping):
            raise InvalidInput(f"a command must be a JSON object / mapping, got {d!r:.80}")
        if "kind" not in d:
            raise InvalidInput(f"a command needs a 'kind' field; got fields {_join(d)}")
        kind = d["kind"]
        sub = _REGISTRY.get(kind) if isinstance(kind, str) else None
        if sub is None:
            raise UnknownName("command kind", kind, sorted(_REGISTRY))
        if not issubclass(sub, cls):
            raise InvalidInput(f"{cls.__name__}.from_dict got a {kind!r} command")
        fields = dataclasses.fields(sub)  # type: ignore[arg-type]
        _check_fields(sub.__name__, d, fields, ("kind",))
        kwargs = {f.name: d[f.name] for f in fields if f.name in d}
        return sub(**sub._decode(kwargs))

    @classmethod
    def _decode(cls, kwargs: dict[str, Any]) -> dict[str, Any]:
        """Turn JSON field values into constructor arguments (hook for subclasses)."""
        return kwargs

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Command):
            return NotImplemented
        if type(self) is not type(other):
            return False
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not (
                    isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b)
                ):
                    return False
            elif a != b:
                return False
        return True

    def __hash__(self) -> int:
        key: list[Any] = [type(self).__qualname__]
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            # ``+ 0.0`` maps -0.0 to 0.0 so that equal arrays hash equal.
            key.append((v.shape, (v + 0.0).tobytes()) if isinstance(v, np.ndarray) else v)
        return hash(tuple(key))


def command_types() -> dict[str, type[Command]]:
    """Return the registered command classes by kind, e.g. ``{"roll": Roll, ...}`` (a copy)."""
    return dict(sorted(_REGISTRY.items()))


# --------------------------------------------------------------------------- Roll


@dataclass(frozen=True)
class LegEvent:
    """A leg lifted or put down during a :class:`Roll` (a helper, not a command).

    Attributes:
        leg: leg index 0-5.
        action: ``"lift"`` (raise the wheel straight up off the ground) or ``"put_down"``
            (lower it straight down back into contact).
        at: distance along the roll [m], >= 0, at which the event happens.
        height: for a lift, how far [m] the wheel is raised above the ground it leaves (it
            must clear what it passes over); None lets the robot use its default lift.

    Raises:
        UnknownName: ``leg`` is not 0-5 or ``action`` is not one of :data:`LEG_ACTIONS`.
        InvalidInput: ``at`` is negative or not finite, or ``height`` is not > 0.
    """

    leg: int
    action: str
    at: float
    height: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "leg", _leg(self.leg))
        if not isinstance(self.action, str) or self.action not in LEG_ACTIONS:
            raise UnknownName("action", self.action, LEG_ACTIONS)
        at = _number("LegEvent", "at", self.at, "m")
        if at < 0.0:
            raise InvalidInput(f"LegEvent.at must be >= 0 [m], got {at:g} m")
        object.__setattr__(self, "at", at)
        if self.height is not None:
            h = _number("LegEvent", "height", self.height, "m")
            if h <= 0.0:
                raise InvalidInput(f"LegEvent.height must be > 0 [m], got {h:g} m")
            object.__setattr__(self, "height", h)

    def describe(self) -> str:
        """E.g. ``"lift leg 0 at 0.30 m"`` or ``"put down leg 0 at 1.10 m"``."""
        text = f"{self.action.replace('_', ' ')} leg {self.leg} at {_fmt(self.at, 2)} m"
        if self.action == "lift" and self.height is not None:
            text += f" by {_fmt(self.height, 2)} m"
        return text

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict ``{"leg": ..., "action": ..., "at": ...}`` (+ ``"height"`` if set)."""
        d: dict[str, Any] = {"leg": self.leg, "action": self.action, "at": self.at}
        if self.height is not None:
            d["height"] = self.height
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LegEvent:
        """Rebuild from :meth:`to_dict` output.

        Raises:
            InvalidInput: ``d`` is not a mapping or has missing/unknown fields, or a value is
                invalid.
            UnknownName: the leg or action is unknown.
        """
        if not isinstance(d, Mapping):
            raise InvalidInput(f"a LegEvent must be a JSON object / mapping, got {d!r:.80}")
        fields = dataclasses.fields(cls)
        _check_fields("LegEvent", d, fields, ())
        return cls(**{f.name: d[f.name] for f in fields if f.name in d})


@dataclass(frozen=True, eq=False)
class Roll(Command):
    """Roll every wheel in contact a distance along a world heading.

    Legs may be lifted straight up and put back down at given distances along the roll (to
    clear an obstacle under one wheel, say) while the others keep rolling.

    Attributes:
        distance: distance the chassis rolls [m], > 0.
        heading: direction of travel in the world frame [rad] (0 = +x, pi/2 = +y).
        schedule: leg events, sorted by ``at`` (ties keep their order), each ``at`` within
            ``[0, distance]`` [m]. A leg must be lifted before it is put down and cannot be
            lifted again before it is put down.
        dyaw: change of chassis yaw over the roll [rad], spread evenly along it (0 = a
            straight roll with constant chassis yaw).
        active_compliance: the legs in contact comply actively with the terrain (keep their
            contact forces balanced) while rolling.
        initially_lifted: legs already off the ground when the roll starts (stored sorted).

    Raises:
        InvalidInput: ``distance`` not > 0, a number not finite, a schedule out of order, out
            of ``[0, distance]``, lifting a lifted leg or putting down a leg in contact.
        UnknownName: a leg outside 0-5.
    """

    kind = "roll"

    distance: float
    heading: float
    schedule: tuple[LegEvent, ...] = ()
    dyaw: float = 0.0
    active_compliance: bool = True
    initially_lifted: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        distance = _positive("Roll", "distance", self.distance, "m")
        object.__setattr__(self, "distance", distance)
        object.__setattr__(self, "heading", _number("Roll", "heading", self.heading, "rad"))
        object.__setattr__(self, "dyaw", _number("Roll", "dyaw", self.dyaw, "rad"))
        object.__setattr__(
            self,
            "active_compliance",
            _bool("Roll", "active_compliance", self.active_compliance),
        )
        lifted0 = _legs("Roll", "initially_lifted", self.initially_lifted, allow_empty=True)
        object.__setattr__(self, "initially_lifted", tuple(sorted(lifted0)))

        sched = self.schedule
        if isinstance(sched, (str, bytes, Mapping)) or not isinstance(sched, Iterable):
            raise InvalidInput(f"Roll.schedule must be a sequence of LegEvent, got {sched!r}")
        events = tuple(sched)
        for i, e in enumerate(events):
            if not isinstance(e, LegEvent):
                raise InvalidInput(f"Roll.schedule[{i}] must be a LegEvent, got {e!r}")
        lifted = set(lifted0)
        for i, e in enumerate(events):
            if i > 0 and e.at < events[i - 1].at:
                raise InvalidInput(
                    f"Roll.schedule must be sorted by distance: event {i} ({e.describe()}) "
                    f"comes after event {i - 1} ({events[i - 1].describe()})"
                )
            if e.at > distance:
                raise InvalidInput(
                    f"Roll.schedule[{i}] ({e.describe()}) is beyond the roll distance "
                    f"{_fmt(distance, 2)} m"
                )
            if e.action == "lift":
                if e.leg in lifted:
                    raise InvalidInput(
                        f"Roll.schedule[{i}] lifts leg {e.leg} at {_fmt(e.at, 2)} m but it is "
                        "already lifted"
                    )
                lifted.add(e.leg)
            else:
                if e.leg not in lifted:
                    raise InvalidInput(
                        f"Roll.schedule[{i}] puts down leg {e.leg} at {_fmt(e.at, 2)} m but it "
                        "has not been lifted"
                    )
                lifted.remove(e.leg)
        object.__setattr__(self, "schedule", events)

    @classmethod
    def _decode(cls, kwargs: dict[str, Any]) -> dict[str, Any]:
        sched = kwargs.get("schedule", ())
        if isinstance(sched, list | tuple):
            kwargs["schedule"] = tuple(
                e if isinstance(e, LegEvent) else LegEvent.from_dict(e) for e in sched
            )
        return kwargs

    def lifted_at(self, s: float) -> frozenset[int]:
        """Legs off the ground at distance ``s`` along the roll.

        Events at exactly ``s`` have already happened.

        Args:
            s: distance along the roll [m], within ``[0, distance]``.

        Returns:
            The lifted legs.

        Raises:
            InvalidInput: ``s`` is not finite or outside ``[0, distance]``.
        """
        s = _number("Roll.lifted_at", "s", s, "m")
        if not 0.0 <= s <= self.distance:
            raise InvalidInput(
                f"Roll.lifted_at: s = {s:g} m is outside the roll [0, {self.distance:g}] m"
            )
        lifted = set(self.initially_lifted)
        for e in self.schedule:
            if e.at > s:
                break
            if e.action == "lift":
                lifted.add(e.leg)
            else:
                lifted.discard(e.leg)
        return frozenset(lifted)

    def describe(self) -> str:
        """E.g. ``ROLL 1.20 m heading 0.0 deg (lift leg 0 at 0.30 m, put down leg 0 at 1.10 m)``."""
        parts = [
            f"ROLL {_fmt(self.distance, 2)} m heading {_fmt(math.degrees(self.heading), 1)} deg"
        ]
        if self.dyaw != 0.0:
            parts.append(f"turning {_fmt(math.degrees(self.dyaw), 1)} deg")
        if not self.active_compliance:
            parts.append("compliance off")
        if self.initially_lifted:
            plural = "s" if len(self.initially_lifted) > 1 else ""
            parts.append(f"leg{plural} {_join(self.initially_lifted)} lifted at start")
        text = ", ".join(parts)
        if self.schedule:
            text += " (" + ", ".join(e.describe() for e in self.schedule) + ")"
        return text


# --------------------------------------------------------------------------- Step, Shift, Rotate


@dataclass(frozen=True, eq=False)
class Step(Command):
    """Lift one leg, swing it and put its foot down at a target point.

    Attributes:
        leg: leg index 0-5.
        target: foot (wheel contact point) target ``(3,)`` in the world frame [m]; stored as a
            read-only float64 array.
        lift_height: clearance of the swing above the higher of start and target [m], > 0.

    Raises:
        UnknownName: ``leg`` is not 0-5.
        InvalidInput: ``target`` is not 3 finite numbers, or ``lift_height`` is not > 0.
    """

    kind = "step"

    leg: int
    target: np.ndarray
    lift_height: float = 0.3

    def __post_init__(self) -> None:
        object.__setattr__(self, "leg", _leg(self.leg))
        object.__setattr__(self, "target", _array("Step", "target", self.target, (3,)))
        object.__setattr__(
            self, "lift_height", _positive("Step", "lift_height", self.lift_height, "m")
        )

    def describe(self) -> str:
        """E.g. ``STEP leg 2 -> (1.23, -0.40, 0.51) m`` (plus ``, lift 0.45 m`` if not 0.3 m)."""
        xyz = ", ".join(_fmt(float(v), 2) for v in self.target)
        text = f"STEP leg {self.leg} -> ({xyz}) m"
        if self.lift_height != 0.3:
            text += f", lift {_fmt(self.lift_height, 2)} m"
        return text


@dataclass(frozen=True, eq=False)
class ShiftChassis(Command):
    """Translate the chassis with every foot fixed on the ground.

    Attributes:
        dx: translation along world x [m].
        dy: translation along world y [m].
        dz: translation along world z [m].

    Raises:
        InvalidInput: a component is not finite.
    """

    kind = "shift_chassis"

    dx: float
    dy: float
    dz: float

    def __post_init__(self) -> None:
        for name in ("dx", "dy", "dz"):
            object.__setattr__(self, name, _number("ShiftChassis", name, getattr(self, name), "m"))

    @property
    def delta(self) -> np.ndarray:
        """Translation ``(3,)`` ``[dx, dy, dz]`` in the world frame [m] (a new array)."""
        return np.array([self.dx, self.dy, self.dz])

    def describe(self) -> str:
        """E.g. ``SHIFT chassis by (0.10, -0.05, 0.00) m``."""
        return f"SHIFT chassis by ({_fmt(self.dx, 2)}, {_fmt(self.dy, 2)}, {_fmt(self.dz, 2)}) m"


@dataclass(frozen=True, eq=False)
class Rotate(Command):
    """Turn the whole robot in place about the chassis's vertical axis (the wheels steer).

    Attributes:
        dyaw: rotation [rad], counter-clockwise seen from above.

    Raises:
        InvalidInput: ``dyaw`` is not finite.
    """

    kind = "rotate"

    dyaw: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "dyaw", _number("Rotate", "dyaw", self.dyaw, "rad"))

    def describe(self) -> str:
        """E.g. ``ROTATE by 15.0 deg``."""
        return f"ROTATE by {_fmt(math.degrees(self.dyaw), 1)} deg"


# --------------------------------------------------------------------------- JointMove


@dataclass(frozen=True, eq=False)
class JointMove(Command):
    """A joint-space trajectory of some legs (the output of the C-space planners).

    Between samples the executor interpolates (cubic Hermite when ``v`` is given, linear
    otherwise). The legs not listed hold their positions.

    Attributes:
        legs: the legs moved, distinct, in the column order of ``q``.
        t: sample times ``(N,)`` [s], N >= 2, starting at exactly 0, strictly increasing.
        q: joint positions ``(N, 6 * len(legs))`` [rad], leg by leg in the order of ``legs``
            and within a leg ``hip_yaw, hip_pitch, knee_pitch, knee_roll, ankle_pitch,
            ankle_roll``.
        v: joint velocities, same shape as ``q`` [rad/s], or ``None``.
        label: free text saying what the move is for (e.g. ``"step leg 2"``).

    Raises:
        UnknownName: a leg is not 0-5.
        InvalidInput: no legs or a repeated leg; ``t`` not starting at 0, not strictly
            increasing or fewer than 2 samples; ``q`` or ``v`` of the wrong shape; a value not
            finite; ``label`` not a string.
    """

    kind = "joint_move"

    legs: tuple[int, ...]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray | None = None
    label: str = ""

    def __post_init__(self) -> None:
        legs = _legs("JointMove", "legs", self.legs, allow_empty=False)
        object.__setattr__(self, "legs", legs)
        t = _array("JointMove", "t", self.t, (None,))
        if t.size < 2:
            raise InvalidInput(f"JointMove.t needs at least 2 samples, got {t.size}")
        if t[0] != 0.0:
            raise InvalidInput(f"JointMove.t must start at 0 s, got {t[0]:g} s")
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise InvalidInput(
                f"JointMove.t must be strictly increasing: t[{i}] = {t[i]:g} s, "
                f"t[{i + 1}] = {t[i + 1]:g} s"
            )
        object.__setattr__(self, "t", t)
        cols = _JOINTS_PER_LEG * len(legs)
        object.__setattr__(self, "q", _array("JointMove", "q", self.q, (t.size, cols)))
        if self.v is not None:
            object.__setattr__(self, "v", _array("JointMove", "v", self.v, (t.size, cols)))
        if not isinstance(self.label, str):
            raise InvalidInput(f"JointMove.label must be a string, got {self.label!r}")

    @property
    def duration(self) -> float:
        """Duration of the move [s] (the last sample time)."""
        return float(self.t[-1])

    @property
    def n_points(self) -> int:
        """Number of samples N."""
        return int(self.t.size)

    def q_leg(self, leg: int) -> np.ndarray:
        """Joint positions ``(N, 6)`` [rad] of one of the moved legs (a read-only view).

        Raises:
            UnknownName: ``leg`` is not one of ``legs``.
        """
        if leg not in self.legs:
            raise UnknownName("leg", leg, [str(x) for x in self.legs])
        i = self.legs.index(leg) * _JOINTS_PER_LEG
        return self.q[:, i : i + _JOINTS_PER_LEG]

    def describe(self) -> str:
        """E.g. ``JOINTMOVE legs [2] 3.40 s, 42 points (step leg 2)``."""
        text = (
            f"JOINTMOVE legs [{_join(self.legs)}] {_fmt(self.duration, 2)} s, "
            f"{self.n_points} points"
        )
        return f"{text} ({self.label})" if self.label else text


# --------------------------------------------------------------------------- Recalibrate


@dataclass(frozen=True, eq=False)
class Recalibrate(Command):
    """Pick up and put down each listed leg in turn to re-zero its force sensor.

    Attributes:
        legs: the legs, distinct, in the order they are recalibrated.

    Raises:
        UnknownName: a leg is not 0-5.
        InvalidInput: no legs or a repeated leg.
    """

    kind = "recalibrate"

    legs: tuple[int, ...] = _ALL_LEGS

    def __post_init__(self) -> None:
        object.__setattr__(self, "legs", _legs("Recalibrate", "legs", self.legs, allow_empty=False))

    def describe(self) -> str:
        """E.g. ``RECALIBRATE legs 0, 1, 2, 3, 4, 5``."""
        return f"RECALIBRATE legs {_join(self.legs)}"


# --------------------------------------------------------------------------- lists and files


def from_dict(d: Mapping[str, Any]) -> Command:
    """Rebuild any command from its :meth:`Command.to_dict` output.

    Args:
        d: mapping with a ``"kind"`` key and the command's fields.

    Returns:
        An instance of the registered subclass for ``d["kind"]``.

    Raises:
        UnknownName: unknown kind (the message lists the valid kinds).
        InvalidInput: not a mapping, no kind, missing or unknown fields, or an invalid value.
    """
    return Command.from_dict(d)


def to_json(commands: Iterable[Command], indent: int | None = None) -> str:
    """JSON text of a list of commands: an array of :meth:`Command.to_dict` objects.

    Args:
        commands: the commands, in execution order.
        indent: passed to :func:`json.dumps` (``None`` = one line).

    Returns:
        The JSON text.

    Raises:
        InvalidInput: an element is not a :class:`Command` (or ``commands`` is a single one).
    """
    if isinstance(commands, Command) or not isinstance(commands, Iterable):
        raise InvalidInput(f"to_json needs a list of commands, got {commands!r:.80}")
    items = []
    for i, c in enumerate(commands):
        if not isinstance(c, Command):
            raise InvalidInput(f"to_json: element {i} is not a Command: {c!r:.80}")
        items.append(c.to_dict())
    return json.dumps(items, indent=indent, allow_nan=False)


def from_json(s: str) -> list[Command]:
    """Commands from JSON text written by :func:`to_json`.

    Args:
        s: JSON text: an array of command objects.

    Returns:
        The commands, in order.

    Raises:
        InvalidInput: ``s`` is not valid JSON, not an array, or an element is not a valid
            command (the error carries a note with the element's index).
        UnknownName: an element has an unknown kind.
    """
    try:
        data = json.loads(s)
    except (TypeError, ValueError) as e:
        # ValueError covers JSONDecodeError and integers past Python's digit limit
        raise InvalidInput(f"not valid JSON command text: {e}") from None
    except RecursionError:
        raise InvalidInput(
            "not valid JSON command text: nested too deeply (a command list is an array of "
            "flat objects)"
        ) from None
    if not isinstance(data, list):
        raise InvalidInput(f"command JSON must be an array, got {type(data).__name__}")
    out: list[Command] = []
    for i, d in enumerate(data):
        try:
            out.append(from_dict(d))
        except InvalidInput as e:
            e.add_note(f"in command #{i} of the list")
            raise
    return out


def save(path: str | os.PathLike[str], commands: Iterable[Command]) -> None:
    """Write commands to a JSON file (UTF-8, indented).

    Args:
        path: file to write (overwritten).
        commands: the commands, in execution order.

    Raises:
        InvalidInput: an element is not a :class:`Command`.
        OSError: the file cannot be written.
    """
    text = to_json(commands, indent=2)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text + "\n")


def load(path: str | os.PathLike[str]) -> list[Command]:
    """Read commands from a JSON file written by :func:`save`.

    Args:
        path: file to read.

    Returns:
        The commands, in order.

    Raises:
        InvalidInput: the file is not a valid command list (or not UTF-8 text).
        UnknownName: a command has an unknown kind.
        OSError: the file cannot be read.
    """
    with open(path, encoding="utf-8") as f:
        try:
            text = f.read()
        except UnicodeDecodeError as e:
            raise InvalidInput(f"{os.fspath(path)!s}: not UTF-8 JSON text ({e})") from None
    return from_json(text)
