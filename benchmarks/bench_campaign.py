"""Campaign figures: the same short closed-loop runs on local Ray (2 CPUs) and one after another.

Reference, measured in the same run: the runs executed sequentially in this process
(``execute_run``). Figures: Ray's start time, the campaign's wall time, the speed-up over the
sequential reference and the parallel efficiency (speed-up / CPUs), the per-run overhead of a
fresh worker process (the CPU time per run spent outside the run itself).

    python benchmarks/bench_campaign.py                    # the figures above (JSON)
    python benchmarks/bench_campaign.py --spec examples/campaigns/base_camp_seeds.json \\
        --out out/campaign/base_camp_seeds                 # any campaign; prints its summary
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

from athlete_opt.campaign import CampaignSpec, execute_run, run_campaign, start_ray

CPUS = 2
SPEC = {
    "name": "bench",
    "scenarios": [{"name": "boulder_field", "params": {"length": 2.0}, "label": "boulders 2 m"}],
    "seeds": [0, 1, 2, 3],
    "executive": {"plan_trajectories": False},
    "sim": {"dt": 0.002},
}


def figures() -> dict:
    import ray

    spec = CampaignSpec.from_dict(SPEC)
    t0 = time.perf_counter()
    seq = [execute_run(r) for r in spec.runs()]
    t_seq = time.perf_counter() - t0
    t0 = time.perf_counter()
    start_ray(num_cpus=CPUS)
    t_ray = time.perf_counter() - t0
    try:
        res = run_campaign(spec, out=None, progress=False, figure=False)
    finally:
        ray.shutdown()
    par = {r["run_id"]: r for r in res.rows}
    on_ray = [float(r["wall_time_s"]) for r in par.values()]
    in_proc = [float(r["wall_time_s"]) for r in seq]
    speedup = t_seq / res.wall_time
    return {
        "runs": len(seq),
        "cpus": CPUS,
        "same_outcomes": all(par[r["run_id"]]["success"] == r["success"] for r in seq),
        "same_commands": all(par[r["run_id"]]["commands"] == r["commands"] for r in seq),
        "ray_start_s": round(t_ray, 2),
        "sequential_s": round(t_seq, 2),
        "campaign_s": round(res.wall_time, 2),
        "speedup_vs_sequential": round(speedup, 3),
        "parallel_efficiency": round(speedup / CPUS, 3),
        "run_wall_mean_in_process_s": round(statistics.fmean(in_proc), 2),
        "run_wall_mean_on_ray_s": round(statistics.fmean(on_ray), 2),
        # CPU-slot time per run spent outside the run: worker start, imports, scheduling
        "per_run_overhead_s": round((res.wall_time * CPUS - sum(on_ray)) / len(on_ray), 2),
        "success_rate": res.success_rate,
    }


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default=None, help="run this campaign instead of the figures")
    ap.add_argument("--out", default=None)
    ap.add_argument("--num-cpus", type=int, default=CPUS)
    args = ap.parse_args(argv)
    if args.spec:
        res = run_campaign(args.spec, out=args.out, num_cpus=args.num_cpus)
        print(json.dumps(res.summary()))
        return 0
    print(json.dumps(figures()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
