"""Boulder field: crossed mostly by rolling, the chassis turning so rocks pass between the feet.

python examples/boulder_field.py --out out/boulders [--check]
"""

from __future__ import annotations

import sys

from _common import main

if __name__ == "__main__":
    sys.exit(main("boulders", __doc__))
