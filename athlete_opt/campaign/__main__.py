"""``python -m athlete_opt.campaign SPEC --out DIR`` (the ``athlete-opt campaign`` command)."""

from __future__ import annotations

import sys

from athlete_opt.campaign.cli import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
