"""The reactors' hand-offs (athlete_opt.executive.reactors.handoff): goals and outcomes.

Goals and outcomes are immutable values; an outcome is achieved exactly when its cause is
``DONE``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from athlete_opt.executive.reactors.handoff import (
    Cause,
    ChassisGoal,
    CommandsGoal,
    FrameGoal,
    Outcome,
    RouteGoal,
)


def test_an_outcome_is_achieved_exactly_when_done():
    assert Outcome().achieved and Outcome.done("ok").achieved
    assert Outcome.done("ok").reason == "ok"
    for cause in Cause:
        o = Outcome.failed("why", cause=cause)
        assert o.achieved is (cause is Cause.DONE)
        assert o.cause is cause


def test_a_failed_outcome_keeps_where_and_toward_as_float_arrays():
    o = Outcome.failed("blocked", where=[1, 2], toward=(3, 4), cause="refused")
    assert o.cause is Cause.REFUSED  # a cause's value names it
    assert o.where.dtype == np.float64 and o.where.tolist() == [1.0, 2.0]
    assert o.toward.dtype == np.float64 and o.toward.tolist() == [3.0, 4.0]
    assert not o.achieved and o.reason == "blocked"
    plain = Outcome.failed("no way")
    assert plain.cause is Cause.GOAL_FAILED and plain.where is None and plain.toward is None
    with pytest.raises(ValueError):
        Outcome.failed("x", cause="no such cause")


def test_causes_are_their_lower_case_names():
    for cause in Cause:
        assert cause == cause.name.lower() and str(cause) == cause.name.lower()
    assert len({c.value for c in Cause}) == len(Cause)


def test_goals_and_outcomes_are_immutable():
    xy = np.array([1.0, 2.0])
    for value in (
        RouteGoal(1, xy),
        ChassisGoal(2, xy),
        FrameGoal(3, None, [], None),  # type: ignore[arg-type]
        CommandsGoal(4, None, None),  # type: ignore[arg-type]
        Outcome.done(),
    ):
        field = dataclasses.fields(value)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(value, field, 0)
    assert ChassisGoal(2, xy).final and not ChassisGoal(2, xy, final=False).final
