"""Ledge climb: the paper's example, in the simulator, from all six feet below to all on top.

The planners run closed-loop against the Pinocchio simulator with an auto-approving operator:
route from the satellite map, chassis plan within the cameras' view, moves (the paper's "lift
the front leg, roll forward, put the foot down on the other side", then the other legs),
C-space trajectories for every step, execution, telemetry, replanning. Headless; outputs
(summary.json, plan_log.json, commands.json, figures) go to --out.

    python examples/ledge_climb.py --out out/demo [--check]
"""

from __future__ import annotations

import sys

from _common import main

if __name__ == "__main__":
    sys.exit(main("ledge", __doc__))
