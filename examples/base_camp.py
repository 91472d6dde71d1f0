"""Landing site to base camp on a synthetic lunar terrain (craters, boulders, a slope).

The route comes from a 2 m satellite map that misses a ridge of rocks; the cameras find it, the
lower planners fail to get through, and the route planner reroutes through the gap. Long: a
few minutes of wall time.

    python examples/base_camp.py --out out/basecamp [--check]
"""

from __future__ import annotations

import sys

from _common import main

if __name__ == "__main__":
    sys.exit(main("basecamp", __doc__))
