"""The executive's run signals (athlete_opt.executive.signals): control flow, not errors.

A signal crosses levels (the robot tipped, the goal changed, ...); it is not one of the
library's errors, so an ``except AthleteOptError`` never swallows one.
"""

from __future__ import annotations

import numpy as np
import pytest

from athlete_opt.errors import AthleteOptError
from athlete_opt.executive.signals import (
    GoalChanged,
    OutOfBudget,
    Reroute,
    RunSignal,
    Stuck,
    Tipped,
)


def test_run_signals_are_control_flow_not_errors():
    for cls in (Tipped, Stuck, OutOfBudget, Reroute, GoalChanged):
        assert issubclass(cls, RunSignal) and issubclass(cls, Exception)
        assert not issubclass(cls, AthleteOptError)
    with pytest.raises(RunSignal):
        raise Stuck("recalibration keeps failing")


def test_goal_changed_carries_the_new_goal_as_floats():
    s = GoalChanged([3, 4], [(1, 2), np.array([5, 6])])
    assert str(s) == "goal changed"
    assert s.goal.dtype == np.float64 and s.goal.tolist() == [3.0, 4.0]
    assert s.waypoints == [(1.0, 2.0), (5.0, 6.0)]
    assert all(type(v) is float for w in s.waypoints for v in w)
    assert GoalChanged(np.zeros(2)).waypoints is None
