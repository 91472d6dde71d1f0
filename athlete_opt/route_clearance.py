"""Old home of the route's clearance layer: the code lives in :mod:`athlete_opt.route.clearance`.

Kept so that ``athlete_opt.route_clearance`` imports still work.
"""

from athlete_opt.route.clearance import LAYER_SPACING, ClearanceLayer, _block_any, keep_clear

__all__ = ["LAYER_SPACING", "ClearanceLayer", "keep_clear"]

# the old private names, kept importable from here (named so no linter calls them unused)
_OLD_NAMES = (_block_any,)
