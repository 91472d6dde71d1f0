"""Ledge climb: the paper's example, from all six feet below a ledge to all six on top.

Headless by default: writes figures and ``summary.json`` into ``--out`` and prints a summary.
Pass ``--show`` to open the figures. At this stage of the library it loads the robot, builds
the ledge, computes the nominal stance in front of it and draws it; the later layers (moves,
trajectories, the simulator and the executive) extend it into the full climb.

    python examples/ledge_climb.py --out out/demo [--height 0.5] [--distance 3.0]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import athlete_opt as ao


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    ap.add_argument("--height", type=float, default=0.5, help="ledge height [m]")
    ap.add_argument("--distance", type=float, default=3.0, help="ledge edge x [m]")
    ap.add_argument("--show", action="store_true", help="show the figures")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    robot = ao.AthleteModel.load()
    terrain = ao.Terrain.ledge(height=args.height, distance=args.distance)
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    summary = {
        "robot": {"mass_kg": robot.mass, "nq": robot.model.nq, "nv": robot.model.nv},
        "terrain": {"kind": "ledge", "height_m": args.height, "edge_x_m": args.distance},
        "stance": {
            "chassis_height_m": stance.height,
            "com_m": [round(float(c), 4) for c in stance.com],
            "feet_on_top": int((stance.feet[:, 2] > args.height / 2).sum()),
        },
    }
    try:
        from athlete_opt import stability

        summary["stance"]["support_margin_m"] = round(float(stability.support_margin(stance)), 4)
    except ImportError:  # the stability layer is not installed in this build
        pass
    import matplotlib.pyplot as plt

    fig = ao.viz.plot_stance(stance, terrain)
    fig.savefig(out / "stance.png", dpi=90)
    summary["figures"] = [str(out / "stance.png")]
    summary["wall_time_s"] = round(time.perf_counter() - t0, 3)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    print(f"outputs in {out}/")
    if args.show:
        plt.show()
    plt.close("all")
    return summary


if __name__ == "__main__":
    main()
