"""Tests of athlete_opt.commands: construction, validation, describe() and JSON round trips."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from athlete_opt import commands as cm
from athlete_opt.commands import (
    Command,
    JointMove,
    LegEvent,
    Recalibrate,
    Roll,
    Rotate,
    ShiftChassis,
    Step,
    from_dict,
    from_json,
    load,
    save,
    to_json,
)
from athlete_opt.errors import InvalidInput, UnknownName

# --------------------------------------------------------------------------- fixtures


def _joint_move(legs: tuple[int, ...] = (2,), n: int = 42, velocities: bool = True) -> JointMove:
    t = np.linspace(0.0, 3.4, n)
    q = np.sin(np.outer(t, np.arange(1, 6 * len(legs) + 1)) * 0.1)
    v = np.cos(np.outer(t, np.arange(1, 6 * len(legs) + 1)) * 0.1) if velocities else None
    return JointMove(legs, t, q, v, label="step leg 2")


ROLL_WITH_LIFT = Roll(
    1.2,
    0.0,
    schedule=(LegEvent(0, "lift", 0.3), LegEvent(0, "put_down", 1.1)),
)

EXAMPLES: list[Command] = [
    Roll(2.0, 0.5),
    ROLL_WITH_LIFT,
    Roll(
        1.0,
        -1.0,
        schedule=[LegEvent(3, "put_down", 0.2), LegEvent(1, "lift", 0.2)],
        dyaw=0.1,
        active_compliance=False,
        initially_lifted=(3,),
    ),
    Step(2, (1.23, -0.40, 0.51)),
    Step(5, np.array([0.0, 1.0, -0.2]), lift_height=0.45),
    ShiftChassis(0.10, -0.05, 0.0),
    Rotate(math.radians(15.0)),
    _joint_move(),
    _joint_move((0, 3), n=5, velocities=False),
    Recalibrate(),
    Recalibrate((4, 1)),
]


def _ids(c: Command) -> str:
    return c.describe()


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("cmd", EXAMPLES, ids=_ids)
def test_dict_round_trip(cmd: Command) -> None:
    d = cmd.to_dict()
    assert d["kind"] == cmd.kind
    back = from_dict(d)
    assert type(back) is type(cmd)
    assert back == cmd
    assert hash(back) == hash(cmd)
    assert type(cmd).from_dict(d) == cmd


@pytest.mark.parametrize("cmd", EXAMPLES, ids=_ids)
def test_json_text_round_trip(cmd: Command) -> None:
    text = json.dumps(cmd.to_dict(), allow_nan=False)
    assert from_dict(json.loads(text)) == cmd


def test_to_dict_is_plain_json_types() -> None:
    d = _joint_move(n=3).to_dict()
    assert isinstance(d["t"], list) and all(type(x) is float for x in d["t"])
    assert isinstance(d["q"][0], list) and type(d["q"][0][0]) is float
    assert d["legs"] == [2]
    r = ROLL_WITH_LIFT.to_dict()
    assert r == {
        "kind": "roll",
        "distance": 1.2,
        "heading": 0.0,
        "schedule": [
            {"leg": 0, "action": "lift", "at": 0.3},
            {"leg": 0, "action": "put_down", "at": 1.1},
        ],
        "dyaw": 0.0,
        "active_compliance": True,
        "initially_lifted": [],
    }
    assert Step(np.int64(1), (1, 2, 3)).to_dict() == {
        "kind": "step",
        "leg": 1,
        "target": [1.0, 2.0, 3.0],
        "lift_height": 0.3,
    }


def test_list_round_trip_text_and_file(tmp_path) -> None:
    text = to_json(EXAMPLES)
    assert isinstance(json.loads(text), list)
    assert from_json(text) == EXAMPLES
    path = tmp_path / "plan.json"
    save(path, EXAMPLES)
    assert load(path) == EXAMPLES
    save(str(path), [])
    assert load(str(path)) == []


def test_defaults_may_be_omitted() -> None:
    assert from_dict({"kind": "roll", "distance": 1.0, "heading": 0.0}) == Roll(1.0, 0.0)
    assert from_dict({"kind": "recalibrate"}) == Recalibrate()
    jm = from_dict({"kind": "joint_move", "legs": [1], "t": [0, 1], "q": [[0] * 6, [1] * 6]})
    assert jm.v is None and jm.label == ""


# --------------------------------------------------------------------------- hypothesis

_finite = st.floats(allow_nan=False, allow_infinity=False)
_legs = st.integers(0, 5)


@st.composite
def steps(draw: st.DrawFn) -> Step:
    target = draw(st.tuples(_finite, _finite, _finite))
    lift = draw(st.floats(min_value=1e-6, max_value=10.0))
    return Step(draw(_legs), target, lift_height=lift)


@st.composite
def rolls(draw: st.DrawFn) -> Roll:
    distance = draw(st.floats(min_value=1e-3, max_value=1e3))
    lifted = set(draw(st.sets(_legs, max_size=3)))
    initially = tuple(lifted)
    ats = sorted(draw(st.lists(st.floats(min_value=0.0, max_value=distance), max_size=8)))
    events = []
    for at in ats:
        leg = draw(_legs)
        action = "put_down" if leg in lifted else "lift"
        lifted.symmetric_difference_update({leg})
        events.append(LegEvent(leg, action, at))
    return Roll(
        distance,
        draw(_finite),
        schedule=tuple(events),
        dyaw=draw(_finite),
        active_compliance=draw(st.booleans()),
        initially_lifted=initially,
    )


@st.composite
def joint_moves(draw: st.DrawFn) -> JointMove:
    legs = tuple(draw(st.lists(_legs, min_size=1, max_size=3, unique=True)))
    n = draw(st.integers(2, 12))
    dt = draw(hnp.arrays(np.float64, n - 1, elements=st.floats(1e-3, 10.0)))
    t = np.concatenate([[0.0], np.cumsum(dt)])
    shape = (n, 6 * len(legs))
    q = draw(hnp.arrays(np.float64, shape, elements=st.floats(-10.0, 10.0)))
    v = draw(st.none() | hnp.arrays(np.float64, shape, elements=_finite))
    label = draw(st.text(max_size=20))
    return JointMove(legs, t, q, v, label=label)


@settings(max_examples=60, deadline=None)
@given(st.one_of(steps(), rolls(), joint_moves()))
def test_generated_commands_round_trip_exactly(cmd: Command) -> None:
    assert from_dict(json.loads(json.dumps(cmd.to_dict()))) == cmd
    assert from_json(to_json([cmd, cmd])) == [cmd, cmd]


@settings(max_examples=40, deadline=None)
@given(rolls(), st.floats(0.0, 1.0))
def test_generated_roll_lifted_at_matches_replay(roll: Roll, frac: float) -> None:
    s = min(frac * roll.distance, roll.distance)
    lifted = set(roll.initially_lifted)
    for e in roll.schedule:
        if e.at <= s:
            lifted ^= {e.leg}
    assert roll.lifted_at(s) == frozenset(lifted)


# --------------------------------------------------------------------------- describe


def test_describe_examples() -> None:
    assert (
        ROLL_WITH_LIFT.describe()
        == "ROLL 1.20 m heading 0.0 deg (lift leg 0 at 0.30 m, put down leg 0 at 1.10 m)"
    )
    assert Roll(1.2, 0.0).describe() == "ROLL 1.20 m heading 0.0 deg"
    assert Step(2, (1.23, -0.40, 0.51)).describe() == "STEP leg 2 -> (1.23, -0.40, 0.51) m"
    assert ShiftChassis(0.10, -0.05, 0.0).describe() == "SHIFT chassis by (0.10, -0.05, 0.00) m"
    assert Rotate(math.radians(15.0)).describe() == "ROTATE by 15.0 deg"
    assert _joint_move().describe() == "JOINTMOVE legs [2] 3.40 s, 42 points (step leg 2)"
    assert Recalibrate().describe() == "RECALIBRATE legs 0, 1, 2, 3, 4, 5"


def test_describe_variants() -> None:
    roll = Roll(
        0.5,
        math.pi / 2,
        schedule=(LegEvent(3, "put_down", 0.25),),
        dyaw=math.radians(-5.0),
        active_compliance=False,
        initially_lifted=(3, 1),
    )
    assert roll.describe() == (
        "ROLL 0.50 m heading 90.0 deg, turning -5.0 deg, compliance off, "
        "legs 1, 3 lifted at start (put down leg 3 at 0.25 m)"
    )
    assert Roll(1.0, 0.0, initially_lifted=(4,)).describe().endswith("leg 4 lifted at start")
    assert Step(0, (1, 0, 0), lift_height=0.45).describe() == (
        "STEP leg 0 -> (1.00, 0.00, 0.00) m, lift 0.45 m"
    )
    # No negative zero in operator text.
    assert ShiftChassis(-1e-9, 0.0, -0.0).describe() == "SHIFT chassis by (0.00, 0.00, 0.00) m"
    jm = JointMove((0, 5), [0.0, 1.0], np.zeros((2, 12)))
    assert jm.describe() == "JOINTMOVE legs [0, 5] 1.00 s, 2 points"
    assert Recalibrate((3,)).describe() == "RECALIBRATE legs 3"


# --------------------------------------------------------------------------- Roll.lifted_at


def test_lifted_at() -> None:
    roll = Roll(
        2.0,
        0.0,
        schedule=(
            LegEvent(0, "lift", 0.3),
            LegEvent(3, "put_down", 0.5),
            LegEvent(0, "put_down", 1.1),
            LegEvent(2, "lift", 1.5),
        ),
        initially_lifted=(3,),
    )
    assert roll.lifted_at(0.0) == frozenset({3})
    assert roll.lifted_at(0.3) == frozenset({0, 3})  # events at s have happened
    assert roll.lifted_at(0.4) == frozenset({0, 3})
    assert roll.lifted_at(0.5) == frozenset({0})
    assert roll.lifted_at(1.2) == frozenset()
    assert roll.lifted_at(2.0) == frozenset({2})
    assert Roll(1.0, 0.0).lifted_at(0.5) == frozenset()
    with pytest.raises(InvalidInput, match="outside the roll"):
        roll.lifted_at(2.5)
    with pytest.raises(InvalidInput, match="outside the roll"):
        roll.lifted_at(-0.1)
    with pytest.raises(InvalidInput, match="finite"):
        roll.lifted_at(math.nan)


# --------------------------------------------------------------------------- stored values


def test_arrays_are_read_only_and_copied() -> None:
    target = np.array([1.0, 2.0, 3.0])
    step = Step(0, target)
    target[0] = 99.0
    assert step.target[0] == 1.0
    assert step.target.dtype == np.float64
    with pytest.raises(ValueError):
        step.target[0] = 5.0
    jm = _joint_move()
    for a in (jm.t, jm.q, jm.v):
        assert not a.flags.writeable
    with pytest.raises(AttributeError):
        jm.label = "x"  # type: ignore[misc]


def test_joint_move_properties() -> None:
    jm = _joint_move((1, 4), n=7)
    assert jm.n_points == 7
    assert jm.duration == pytest.approx(3.4)
    np.testing.assert_array_equal(jm.q_leg(4), jm.q[:, 6:12])
    with pytest.raises(UnknownName, match="valid legs: 1, 4"):
        jm.q_leg(0)


def test_fields_are_normalised() -> None:
    roll = Roll(1, 0, schedule=[LegEvent(1, "lift", 0)], initially_lifted=[5, 2])
    assert roll.schedule == (LegEvent(1, "lift", 0.0),)
    assert roll.initially_lifted == (2, 5)
    assert isinstance(roll.distance, float)
    assert JointMove([3], [0, 1], np.zeros((2, 6))).legs == (3,)
    assert Recalibrate([2, 0]).legs == (2, 0)
    np.testing.assert_array_equal(ShiftChassis(1, 2, 3).delta, [1.0, 2.0, 3.0])


def test_equality_and_hash() -> None:
    a = Step(1, (0.0, 0.0, 0.0))
    assert a == Step(1, (-0.0, 0.0, 0.0))
    assert hash(a) == hash(Step(1, (-0.0, 0.0, 0.0)))
    assert a != Step(1, (0.0, 0.0, 1e-12))
    assert a != Step(2, (0.0, 0.0, 0.0))
    assert Rotate(0.0) != ShiftChassis(0.0, 0.0, 0.0)
    assert a != "step"
    jm = _joint_move()
    assert jm != JointMove(jm.legs, jm.t, jm.q, None, jm.label)
    assert len({a, Step(1, [0, 0, 0]), Rotate(1.0)}) == 2


def test_registry() -> None:
    assert cm.command_types() == {
        "joint_move": JointMove,
        "recalibrate": Recalibrate,
        "roll": Roll,
        "rotate": Rotate,
        "shift_chassis": ShiftChassis,
        "step": Step,
    }
    assert Roll.kind == "roll"


def test_all_is_sorted_and_exists() -> None:
    assert list(cm.__all__) == sorted(cm.__all__)
    for name in cm.__all__:
        assert hasattr(cm, name)


# --------------------------------------------------------------------------- validation errors


@pytest.mark.parametrize("leg", [6, -1, 2.0, "2", True, None])
def test_bad_leg(leg: object) -> None:
    for make in (
        lambda: Step(leg, (0, 0, 0)),  # type: ignore[arg-type]
        lambda: LegEvent(leg, "lift", 0.0),  # type: ignore[arg-type]
        lambda: Recalibrate((0, leg)),  # type: ignore[arg-type]
        lambda: JointMove((leg,), [0, 1], np.zeros((2, 6))),  # type: ignore[arg-type]
        lambda: Roll(1.0, 0.0, initially_lifted=(leg,)),  # type: ignore[arg-type]
    ):
        with pytest.raises(UnknownName, match="valid legs: 0, 1, 2, 3, 4, 5") as info:
            make()
        assert info.value.valid == ("0", "1", "2", "3", "4", "5")
        assert isinstance(info.value, InvalidInput)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "1.0", None, True])
def test_non_finite_numbers(bad: object) -> None:
    for make in (
        lambda: Roll(bad, 0.0),
        lambda: Roll(1.0, bad),
        lambda: Roll(1.0, 0.0, dyaw=bad),
        lambda: Step(0, (0.0, 0.0, 0.0), lift_height=bad),
        lambda: ShiftChassis(bad, 0.0, 0.0),
        lambda: ShiftChassis(0.0, 0.0, bad),
        lambda: Rotate(bad),
        lambda: LegEvent(0, "lift", bad),
    ):
        with pytest.raises(InvalidInput, match="must be a finite number"):
            make()  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "1.0", None])
def test_non_finite_array_entries(bad: object) -> None:
    with pytest.raises(InvalidInput, match="Step.target"):
        Step(0, (0.0, bad, 0.0))  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="JointMove.t"):
        JointMove((0,), [0.0, bad], np.zeros((2, 6)))  # type: ignore[list-item]


def test_nan_in_arrays_names_the_entry() -> None:
    q = np.zeros((3, 6))
    q[2, 4] = math.nan
    with pytest.raises(InvalidInput, match=r"JointMove.q must be finite; entry \(2, 4\)"):
        JointMove((1,), [0, 1, 2], q)
    with pytest.raises(InvalidInput, match="JointMove.v must be finite"):
        JointMove((1,), [0, 1, 2], np.zeros((3, 6)), v=q)


@pytest.mark.parametrize("distance", [0.0, -1.0])
def test_roll_distance_must_be_positive(distance: float) -> None:
    with pytest.raises(InvalidInput, match="Roll.distance must be > 0"):
        Roll(distance, 0.0)


@pytest.mark.parametrize("lift", [0.0, -0.1])
def test_step_lift_height_must_be_positive(lift: float) -> None:
    with pytest.raises(InvalidInput, match="lift_height must be > 0"):
        Step(0, (0, 0, 0), lift_height=lift)


@pytest.mark.parametrize("target", [(0, 0), (0, 0, 0, 0), [[0, 0, 0]], "abc", [0, "a", 1]])
def test_step_target_shape(target: object) -> None:
    with pytest.raises(InvalidInput, match="Step.target"):
        Step(0, target)  # type: ignore[arg-type]


def test_roll_compliance_must_be_bool() -> None:
    with pytest.raises(InvalidInput, match="active_compliance"):
        Roll(1.0, 0.0, active_compliance=1)  # type: ignore[arg-type]


def test_leg_event_errors() -> None:
    with pytest.raises(UnknownName, match="valid actions: lift, put_down"):
        LegEvent(0, "raise", 0.1)
    with pytest.raises(InvalidInput, match="LegEvent.at must be >= 0"):
        LegEvent(0, "lift", -0.1)
    with pytest.raises(InvalidInput, match="missing field"):
        LegEvent.from_dict({"leg": 0, "action": "lift"})
    with pytest.raises(InvalidInput, match="not a|mapping"):
        LegEvent.from_dict([0, "lift", 0.1])  # type: ignore[arg-type]


def test_schedule_order() -> None:
    with pytest.raises(InvalidInput, match="sorted by distance"):
        Roll(2.0, 0.0, schedule=(LegEvent(0, "lift", 1.0), LegEvent(1, "lift", 0.5)))


def test_schedule_beyond_distance() -> None:
    with pytest.raises(InvalidInput, match="beyond the roll distance 1.00 m"):
        Roll(1.0, 0.0, schedule=(LegEvent(0, "lift", 1.5),))


def test_put_down_before_lift() -> None:
    with pytest.raises(InvalidInput, match="puts down leg 0 .* has not been lifted"):
        Roll(2.0, 0.0, schedule=(LegEvent(0, "put_down", 0.5), LegEvent(0, "lift", 1.0)))
    # ... but fine when the leg starts lifted.
    Roll(2.0, 0.0, schedule=(LegEvent(0, "put_down", 0.5),), initially_lifted=(0,))


def test_lift_twice() -> None:
    with pytest.raises(InvalidInput, match="lifts leg 4 at 1.00 m but it is already lifted"):
        Roll(2.0, 0.0, schedule=(LegEvent(4, "lift", 0.5), LegEvent(4, "lift", 1.0)))
    with pytest.raises(InvalidInput, match="already lifted"):
        Roll(2.0, 0.0, schedule=(LegEvent(4, "lift", 0.5),), initially_lifted=(4,))


def test_schedule_entries_must_be_events() -> None:
    with pytest.raises(InvalidInput, match=r"Roll.schedule\[0\] must be a LegEvent"):
        Roll(1.0, 0.0, schedule=({"leg": 0, "action": "lift", "at": 0.1},))  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="sequence of LegEvent"):
        Roll(1.0, 0.0, schedule=LegEvent(0, "lift", 0.1))  # type: ignore[arg-type]


def test_repeated_or_missing_legs() -> None:
    with pytest.raises(InvalidInput, match="repeats leg"):
        Recalibrate((1, 2, 1))
    with pytest.raises(InvalidInput, match="at least one leg"):
        Recalibrate(())
    with pytest.raises(InvalidInput, match="repeats leg"):
        JointMove((1, 1), [0, 1], np.zeros((2, 12)))
    with pytest.raises(InvalidInput, match="at least one leg"):
        JointMove((), [0, 1], np.zeros((2, 0)))
    with pytest.raises(InvalidInput, match="repeats leg"):
        Roll(1.0, 0.0, initially_lifted=(2, 2))
    with pytest.raises(InvalidInput, match="sequence of legs"):
        Recalibrate(3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("t", "match"),
    [
        ([0.0, 1.0, 1.0], r"strictly increasing: t\[1\] = 1 s, t\[2\] = 1 s"),
        ([0.0, 2.0, 1.0], "strictly increasing"),
        ([0.5, 1.0, 2.0], "must start at 0 s"),
        ([0.0], "at least 2 samples"),
        ([[0.0, 1.0]], r"shape \(N\)"),
    ],
)
def test_joint_move_bad_t(t: list, match: str) -> None:
    n = len(t) if not isinstance(t[0], list) else 2
    with pytest.raises(InvalidInput, match=match):
        JointMove((0,), t, np.zeros((n, 6)))


@pytest.mark.parametrize("shape", [(3, 12), (2, 6), (3,), (3, 6, 1)])
def test_joint_move_wrong_q_shape(shape: tuple[int, ...]) -> None:
    with pytest.raises(InvalidInput, match=r"JointMove.q must have shape \(3, 6\)"):
        JointMove((0,), [0, 1, 2], np.zeros(shape))


def test_joint_move_wrong_v_shape_and_label() -> None:
    with pytest.raises(InvalidInput, match=r"JointMove.v must have shape \(2, 12\)"):
        JointMove((0, 1), [0, 1], np.zeros((2, 12)), v=np.zeros((2, 6)))
    with pytest.raises(InvalidInput, match="label must be a string"):
        JointMove((0,), [0, 1], np.zeros((2, 6)), label=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="JointMove.q"):
        JointMove((0,), [0, 1], [[0.0] * 6, [0.0] * 5])


def test_unknown_kind() -> None:
    with pytest.raises(UnknownName, match="unknown command kind 'fly'") as info:
        from_dict({"kind": "fly"})
    assert info.value.valid == (
        "joint_move",
        "recalibrate",
        "roll",
        "rotate",
        "shift_chassis",
        "step",
    )
    with pytest.raises(UnknownName):
        from_dict({"kind": 3})


def test_missing_and_extra_fields() -> None:
    with pytest.raises(InvalidInput, match="Step: missing field\\(s\\) 'target'"):
        from_dict({"kind": "step", "leg": 0})
    with pytest.raises(InvalidInput, match="Rotate: unknown field\\(s\\) 'speed'"):
        from_dict({"kind": "rotate", "dyaw": 0.1, "speed": 2.0})
    with pytest.raises(InvalidInput, match="missing field.*'dx', 'dz'; unknown field.*'dw'"):
        from_dict({"kind": "shift_chassis", "dy": 0.0, "dw": 0.0})
    with pytest.raises(InvalidInput, match="needs a 'kind'"):
        from_dict({"dyaw": 0.1})
    with pytest.raises(InvalidInput, match="mapping"):
        from_dict([("kind", "rotate")])  # type: ignore[arg-type]
    bad_event = ROLL_WITH_LIFT.to_dict()
    del bad_event["schedule"][0]["at"]
    with pytest.raises(InvalidInput, match="LegEvent: missing field\\(s\\) 'at'"):
        from_dict(bad_event)


def test_from_dict_on_subclass_checks_kind() -> None:
    with pytest.raises(InvalidInput, match="Step.from_dict got a 'rotate' command"):
        Step.from_dict(Rotate(0.1).to_dict())


def test_from_json_errors() -> None:
    with pytest.raises(InvalidInput, match="not valid JSON"):
        from_json("[{")
    with pytest.raises(InvalidInput, match="must be an array"):
        from_json(json.dumps(Rotate(0.1).to_dict()))
    text = json.dumps([Rotate(0.1).to_dict(), {"kind": "rotate", "dyaw": None}])
    with pytest.raises(InvalidInput, match="Rotate.dyaw") as info:
        from_json(text)
    assert "in command #1 of the list" in info.value.__notes__
    with pytest.raises(UnknownName):
        from_json('[{"kind": "teleport"}]')


def test_to_json_errors(tmp_path) -> None:
    with pytest.raises(InvalidInput, match="list of commands"):
        to_json(Rotate(0.1))  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="element 1 is not a Command"):
        to_json([Rotate(0.1), {"kind": "rotate"}])  # type: ignore[list-item]
    with pytest.raises(InvalidInput):
        save(tmp_path / "x.json", [1])  # type: ignore[list-item]
    bad = tmp_path / "bad.json"
    bad.write_text('{"kind": "rotate", "dyaw": 0.1}', encoding="utf-8")
    with pytest.raises(InvalidInput, match="must be an array"):
        load(bad)


def test_lift_height_round_trip_and_describe() -> None:
    from athlete_opt.commands import LegEvent, Roll, from_dict

    r = Roll(
        2.0, 0.0, schedule=(LegEvent(0, "lift", 0.2, height=0.65), LegEvent(0, "put_down", 0.9))
    )
    assert from_dict(r.to_dict()) == r
    assert r.to_dict()["schedule"][0]["height"] == 0.65
    assert "lift leg 0 at 0.20 m by 0.65 m" in r.describe()
    import pytest

    from athlete_opt.errors import InvalidInput

    with pytest.raises(InvalidInput):
        LegEvent(0, "lift", 0.2, height=-0.1)


@pytest.mark.parametrize(
    "text",
    [
        "[" * 100_000 + "]" * 100_000,  # deeper than Python's recursion limit
        "[" + "9" * 5000 + "]",  # past Python's integer digit limit
        '[{"kind": "roll", "distance": ' + "1" * 5000 + "}]",
    ],
    ids=["deep-nesting", "huge-int", "huge-int-field"],
)
def test_hostile_json_is_invalid_input_not_a_crash(text: str) -> None:
    with pytest.raises(InvalidInput, match="not valid JSON"):
        from_json(text)


def test_binary_file_is_invalid_input(tmp_path) -> None:
    p = tmp_path / "plan.json"
    p.write_bytes(b"\xff\xfe\x00garbage\x80")
    with pytest.raises(InvalidInput, match="not UTF-8"):
        cm.load(p)
