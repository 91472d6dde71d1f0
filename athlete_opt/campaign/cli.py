"""``athlete-opt campaign``: run a campaign, or compare two.

    athlete-opt campaign SPEC.json --out DIR [--num-cpus N] [--address ADDR] [--fresh-workers]
    athlete-opt campaign --compare DIR_A DIR_B

:func:`register` adds the subcommand to the ``athlete-opt`` parser; ``python -m
athlete_opt.campaign`` runs the same command on its own.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["build_parser", "main", "register"]

HELP = "many closed-loop runs on Ray (scenarios x seeds), or --compare two campaigns"


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", metavar="SPEC", help="campaign spec (JSON)")
    p.add_argument(
        "--out", default=None, help="output folder (default out/campaign/<spec name>); resumable"
    )
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray")
    p.add_argument(
        "--address", default=None, help="join this Ray cluster ('auto', 'ray://HOST:10001')"
    )
    p.add_argument(
        "--compare",
        nargs=2,
        metavar=("DIR_A", "DIR_B"),
        default=None,
        help="compare two campaign folders (which is better, and is it more than noise)",
    )
    p.add_argument("--alpha", type=float, default=0.05, help="significance level of --compare")
    p.add_argument(
        "--fresh-workers",
        action="store_true",
        help="every run in a new worker process (isolation) instead of warm reused workers",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--no-figure", action="store_true", help="do not write summary.png")


def register(subparsers: Any) -> None:
    """Add the ``campaign`` subcommand to an ``add_subparsers()`` object."""
    p = subparsers.add_parser("campaign", help=HELP, description=__doc__.split("\n\n")[0])
    _add_arguments(p)
    p.set_defaults(fn=main)


def build_parser() -> argparse.ArgumentParser:
    """A parser of the ``campaign`` command alone (``python -m athlete_opt.campaign``)."""
    p = argparse.ArgumentParser(prog="athlete-opt campaign", description=HELP)
    _add_arguments(p)
    return p


def _compare(args: argparse.Namespace) -> int:
    from athlete_opt.campaign.compare import compare_campaigns

    cmp = compare_campaigns(args.compare[0], args.compare[1], alpha=args.alpha)
    print(json.dumps(cmp.to_dict(), indent=2))
    print(cmp.verdict, file=sys.stderr)
    return 0


def _run(args: argparse.Namespace) -> int:
    from athlete_opt.campaign.runner import run_campaign
    from athlete_opt.campaign.spec import load_spec
    from athlete_opt.campaign.summary import format_table

    spec = load_spec(args.spec)
    out = Path(args.out) if args.out else Path("out") / "campaign" / Path(args.spec).stem
    try:
        result = run_campaign(
            spec,
            out=out,
            num_cpus=args.num_cpus,
            address=args.address,
            progress=not args.quiet,
            figure=not args.no_figure,
            fresh_workers=args.fresh_workers,
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: the finished runs are in {out}/results.jsonl; run the same "
            "command again to resume",
            file=sys.stderr,
        )
        return 130
    summary = result.summary()
    print(json.dumps(summary, indent=2))
    print(format_table(summary), file=sys.stderr)
    o = summary["overall"]
    print(
        f"{o['successes']}/{o['runs']} runs reached their goal "
        f"(95 % interval {o['ci95'][0]:.2f}-{o['ci95'][1]:.2f}); outputs in {out}/",
        file=sys.stderr,
    )
    return 0


def main(args: argparse.Namespace | list[str] | None = None) -> int:
    """Run the command (parsed ``args``, or an argv list); 0 ok, 2 on a bad spec or input.

    A campaign whose runs fail still exits 0: failures are what the rows record.
    """
    from athlete_opt.errors import AthleteOptError

    parser = build_parser()
    if not isinstance(args, argparse.Namespace):
        args = parser.parse_args(args)
    if args.compare is None and args.spec is None:
        print("athlete-opt campaign: error: give SPEC or --compare DIR_A DIR_B", file=sys.stderr)
        return 2
    try:
        return _compare(args) if args.compare is not None else _run(args)
    except AthleteOptError as exc:
        print(f"athlete-opt campaign: error: {exc}", file=sys.stderr)
        return 2
