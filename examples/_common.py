"""Shared runner of the closed-loop examples: run, print, compare with the reference."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent

#: keys compared with the committed reference (examples/reference/<name>.json) and how:
#: "rel"/"abs" either way, "floor" only below (the smallest stability margin of a run may
#: grow with a better plan; only a smaller one is a regression)
CHECKS = {
    "success": "equal",
    "n_commands": ("rel", 0.5),
    "simulated_time_s": ("rel", 0.5),
    "min_margin_m": ("floor", 0.3),
}


def compare(summary: dict[str, Any], reference: dict[str, Any]) -> list[str]:
    """Differences beyond the tolerances of :data:`CHECKS` (empty: within tolerance)."""
    bad = []
    for key, how in CHECKS.items():
        if key not in reference:
            continue
        got, want = summary.get(key), reference[key]
        if how == "equal":
            if got != want:
                bad.append(f"{key}: {got!r} != reference {want!r}")
            continue
        kind, tol = how
        if got is None or want is None:
            if got != want:
                bad.append(f"{key}: {got!r} != reference {want!r}")
            continue
        limit = tol * abs(want) if kind == "rel" else tol
        if kind == "floor":
            if got < want - limit - 1e-9:
                bad.append(f"{key}: {got} is below reference {want} by more than {limit:.3g}")
        elif abs(got - want) > limit + 1e-9:
            bad.append(f"{key}: {got} differs from reference {want} by more than {limit:.3g}")
    return bad


def main(name: str, doc: str, argv: list[str] | None = None, **scenario_args: Any) -> int:
    """Run scenario ``name`` closed-loop; ``--check`` compares with the reference."""
    from athlete_opt.cli import run_demo

    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", default=f"out/{name}", help="output folder")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--check", action="store_true", help="compare with examples/reference/")
    ap.add_argument("--update-reference", action="store_true", help="rewrite the reference")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument(
        "--no-trajectories",
        action="store_true",
        help="skip the C-space refinement of steps (faster)",
    )
    ap.add_argument("--show", action="store_true", help="open the figures")
    ap.add_argument(
        "--view", action="store_true", help="then serve the run in 3D in the browser (Ctrl-C stops)"
    )
    args = ap.parse_args(argv)
    summary = run_demo(
        name,
        args.out,
        seed=args.seed,
        trajectories=not args.no_trajectories,
        figures=not args.no_figures,
        **scenario_args,
    )
    print(json.dumps(summary, indent=2))
    ref_path = HERE / "reference" / f"{name}.json"
    if args.update_reference:
        keep = {k: summary[k] for k in CHECKS if k in summary}
        ref_path.write_text(json.dumps(keep, indent=2) + "\n")
        print(f"reference written: {ref_path}")
    if args.check:
        bad = compare(summary, json.loads(ref_path.read_text()))
        for line in bad:
            print(f"CHECK FAILED: {line}", file=sys.stderr)
        if bad:
            return 1
        print("check: within the reference tolerances")
    if args.show:
        import matplotlib.pyplot as plt

        for fig in summary.get("figures", []):
            if fig.endswith(".png"):
                plt.figure()
                plt.imshow(plt.imread(fig))
                plt.axis("off")
        plt.show()
    if not summary["success"]:
        print(f"the run did not reach its goal: {summary['message']}", file=sys.stderr)
    if args.view:
        from athlete_opt.cli import main as cli_main

        return cli_main(["view", str(args.out)])
    return 0
