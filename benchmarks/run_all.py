"""Run every ``benchmarks/bench_*.py`` and print their JSON figures as one JSON object.

Each benchmark script prints one JSON object on its last stdout line. ``make bench`` runs this;
pass names (``route chassis``) to run a subset.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    scripts = sorted(HERE.glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in argv]
    results: dict[str, object] = {}
    failed = 0
    for s in scripts:
        t0 = time.perf_counter()
        print(f"[bench] {s.stem} ...", file=sys.stderr, flush=True)
        proc = subprocess.run([sys.executable, str(s)], capture_output=True, text=True)
        lines = [ln for ln in proc.stdout.strip().splitlines() if ln.strip()]
        try:
            results[s.stem] = json.loads(lines[-1])
        except (IndexError, json.JSONDecodeError):
            failed += 1
            results[s.stem] = {"error": proc.stderr.strip().splitlines()[-5:]}
        print(f"[bench] {s.stem} {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    print(json.dumps(results, indent=2))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
