"""Operators: approve, modify, reject, change goal; the console dialogue."""

from __future__ import annotations

import json

import pytest

from athlete_opt import commands as cmd
from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.executive.operator import (
    Action,
    AutoApprove,
    CallbackOperator,
    ConsoleOperator,
    Decision,
    ScriptedOperator,
    Suggestion,
)

SUG = Suggestion(
    [cmd.Step(leg=0, target=(3.4, 0.0, 0.5)), cmd.ShiftChassis(0.1, 0.0, 0.0)],
    ["step onto the ledge", "recentre"],
)


def test_auto_and_callback():
    assert AutoApprove().review(SUG).action is Action.APPROVE
    op = CallbackOperator(lambda s: Decision.reject(f"{len(s.commands)} is too many"))
    assert op.review(SUG).reason == "2 is too many"
    with pytest.raises(InvalidInput):
        CallbackOperator(lambda s: True).review(SUG)


def test_decision_validation():
    with pytest.raises(InvalidInput):
        Decision(Action.MODIFY)
    with pytest.raises(InvalidInput):
        Decision(Action.CHANGE_GOAL)
    d = Decision.change_goal("science", goal_xy=(5.0, 1.0))
    assert d.goal == {"goal_xy": (5.0, 1.0)}


def test_console_operator_dialogue():
    answers = iter(
        [
            "what",
            "g 1",
            "e",
            "not json",
            "e",
            json.dumps([cmd.Rotate(0.1).to_dict()]),
        ]
    )
    out: list[str] = []
    op = ConsoleOperator(input_fn=lambda prompt: next(answers), print_fn=out.append)
    d = op.review(SUG)
    assert d.action is Action.MODIFY and d.commands == [cmd.Rotate(0.1)]
    assert any("STEP leg 0 -> (3.40, 0.00, 0.50) m" in line for line in out)
    assert any("step onto the ledge" in line for line in out)
    assert any("usage: g X Y" in line for line in out)
    a2 = iter(["n", "too close to the edge"])
    op2 = ConsoleOperator(input_fn=lambda p: next(a2), print_fn=out.append)
    d2 = op2.review(SUG)
    assert d2.action is Action.REJECT and d2.reason == "too close to the edge"
    a3 = iter(["g 4 -2"])
    op3 = ConsoleOperator(input_fn=lambda p: next(a3), print_fn=out.append)
    assert op3.review(SUG).goal == {"goal_xy": (4.0, -2.0)}


def test_scripted_operator():
    op = ScriptedOperator([Decision.reject("no")])
    assert op.review(SUG).action is Action.REJECT
    assert op.review(SUG).action is Action.APPROVE
    assert len(op.seen) == 2


def test_console_operator_asks_again_on_bad_input():
    roll = cmd.Roll(distance=1.0, heading=0.0).to_dict()
    huge = json.dumps([roll]).replace('"distance": 1.0', '"distance": ' + "9" * 400)
    assert "9" * 400 in huge
    answers = iter(
        [
            "g nan nan",  # not a goal: ask again, do not abort the run
            "g inf 1",
            "g 1 2 3",
            "g one two",
            "e",
            "[" * 50_000 + "]" * 50_000,  # nested too deeply
            "e",
            huge,  # a 400-digit number
            "e",
            '{"kind": "roll"}',  # not a list
            "e",
            "[]",
            "e",
            "[1, 2]",
            "e",
            '[{"kind": "teleport"}]',
            "g 3 -1",
        ]
    )
    out: list[str] = []
    op = ConsoleOperator(input_fn=lambda prompt: next(answers), print_fn=out.append)
    d = op.review(SUG)
    assert d.action is Action.CHANGE_GOAL and d.goal == {"goal_xy": (3.0, -1.0)}
    assert sum("usage: g X Y" in line for line in out) == 4
    assert sum("could not read the commands" in line for line in out) == 6
    assert next(answers, None) is None  # every answer was read: it asked again each time


def test_decisions_that_cannot_run_are_refused():
    with pytest.raises(UnknownName):
        Decision("explode")  # type: ignore[arg-type]
    with pytest.raises(InvalidInput):
        Decision.modify([{"kind": "roll"}])  # type: ignore[list-item]
    for bad in ((float("nan"), 0.0), (1.0,), "home", (1.0, float("inf"))):
        with pytest.raises(InvalidInput):
            Decision.change_goal("x", goal_xy=bad)
    with pytest.raises(InvalidInput):
        Decision.change_goal("x", waypoints=[(1.0, 2.0)])  # no goal_xy
