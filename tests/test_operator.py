"""Operators: approve, modify, reject, change goal; the console dialogue."""

from __future__ import annotations

import json

import pytest

from athlete_opt import commands as cmd
from athlete_opt.errors import InvalidInput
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
