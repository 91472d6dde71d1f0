"""Landing site to base camp on a synthetic lunar terrain (craters, boulders, a slope).

The route comes from a 2 m satellite map that misses a ridge of rocks; every camera terrain
refines the route map, the cameras find the ridge, and the route planner reroutes through the
gap before the lower planners have to fail there. Long: about six minutes of wall time.

    python examples/base_camp.py --out out/basecamp [--check]
"""

from __future__ import annotations

import sys

from _common import main

if __name__ == "__main__":
    sys.exit(main("basecamp", __doc__))
