"""Campaign figures: short closed-loop runs on local Ray (2 CPUs), warm and fresh, and in a loop.

Reference, measured in the same run: the same runs executed one after another in this process
(``execute_run``, a robot loaded per run, as a hand-written loop would). Figures per mode
(``warm``: the default pool of warm workers; ``fresh``: a new worker process per run): the
campaign's wall time, the sum of its runs' own wall times (their ratio is below 1 when the
runs overlap: 1/CPUs at best), the speed-up over the sequential reference, the per-run overhead
(CPU-slot time per run spent outside the runs: worker start, imports, scheduling) and whether
the rows agree with the reference's (same outcomes, same commands). Ray's start time apart.

    python benchmarks/bench_campaign.py                  # the figures above (JSON)
    python benchmarks/bench_campaign.py --spec benchmarks/campaigns/ledge_atlas.json \\
        --out out/campaign/ledge_atlas --num-cpus 2      # a campaign: summary JSON + table
    python benchmarks/bench_campaign.py --spec benchmarks/campaigns/base_camp_seeds.json \\
        --seeds 0 --out out/campaign/bc0                 # a subset of it (resumable: --out)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from athlete_opt.campaign import (
    CampaignSpec,
    execute_run,
    format_table,
    load_spec,
    run_campaign,
    start_ray,
)
from athlete_opt.errors import InvalidInput

CPUS = 2
SPEC = {
    "name": "bench",
    "scenarios": [{"name": "boulder_field", "params": {"length": 2.0}, "label": "boulders 2 m"}],
    "seeds": [0, 1, 2, 3],
    "executive": {"plan_trajectories": False},
    "sim": {"dt": 0.002},
}


def _mode(spec: CampaignSpec, seq: list[dict], t_seq: float, fresh: bool) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_campaign(spec, out=None, progress=False, figure=False, fresh_workers=fresh)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rows = {r["run_id"]: r for r in res.rows}
    run_walls = [float(r["wall_time_s"]) for r in rows.values()]
    return {
        "campaign_s": round(wall, 2),
        "driver_cpu_s": round(cpu, 2),
        "sum_of_run_walls_s": round(sum(run_walls), 2),
        "campaign_over_sum_of_runs": round(wall / sum(run_walls), 3),
        "run_wall_mean_s": round(statistics.fmean(run_walls), 2),
        "speedup_vs_sequential": round(t_seq / wall, 3),
        "parallel_efficiency": round(t_seq / wall / CPUS, 3),
        "per_run_overhead_s": round((wall * CPUS - sum(run_walls)) / len(run_walls), 2),
        "worker_pids": len({r["pid"] for r in rows.values()}),
        "same_outcomes": all(rows[r["run_id"]]["success"] == r["success"] for r in seq),
        "same_commands": all(rows[r["run_id"]]["commands"] == r["commands"] for r in seq),
        "success_rate": res.success_rate,
    }


def figures(modes: tuple[str, ...] = ("warm", "fresh")) -> dict:
    """The figures of the module docstring (JSON-safe)."""
    import ray

    spec = CampaignSpec.from_dict(SPEC)
    t0, c0 = time.perf_counter(), time.process_time()
    seq = [execute_run(r) for r in spec.runs()]
    t_seq, c_seq = time.perf_counter() - t0, time.process_time() - c0
    out: dict = {
        "runs": len(seq),
        "cpus": CPUS,
        "sequential_s": round(t_seq, 2),
        "sequential_cpu_s": round(c_seq, 2),
        "sequential_run_walls_s": round(sum(float(r["wall_time_s"]) for r in seq), 2),
    }
    t0 = time.perf_counter()
    start_ray(num_cpus=CPUS)
    out["ray_start_s"] = round(time.perf_counter() - t0, 2)
    try:
        for mode in modes:
            out[mode] = _mode(spec, seq, t_seq, fresh=mode == "fresh")
    finally:
        ray.shutdown()
    if "warm" in out and "fresh" in out:
        out["warm_speedup_vs_fresh"] = round(
            out["fresh"]["campaign_s"] / out["warm"]["campaign_s"], 3
        )
    return out


def subset(spec: CampaignSpec, seeds: str | None, scenarios: str | None) -> CampaignSpec:
    """``spec`` restricted to some seeds (``"0,3"``) and scenario labels (``"a,b"``)."""
    data = spec.to_dict()
    if seeds:
        want = {int(s) for s in seeds.split(",")}
        if not want <= set(spec.seeds):
            raise InvalidInput(f"--seeds {sorted(want - set(spec.seeds))}: not in {spec.seeds}")
        data["seeds"] = [s for s in data["seeds"] if s in want]
    if scenarios:
        want_s = set(scenarios.split(","))
        keys = [s.key for s in spec.scenarios]
        if not want_s <= set(keys):
            raise InvalidInput(f"--scenarios {sorted(want_s - set(keys))}: not in {keys}")
        data["scenarios"] = [d for d, k in zip(data["scenarios"], keys, strict=True) if k in want_s]
    return CampaignSpec.from_dict(data)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default=None, help="run this campaign instead of the figures")
    ap.add_argument("--out", default=None, help="campaign folder (resumable)")
    ap.add_argument("--num-cpus", type=int, default=CPUS)
    ap.add_argument("--seeds", default=None, help="only these seeds of --spec: 0,1")
    ap.add_argument("--scenarios", default=None, help="only these scenario labels of --spec")
    ap.add_argument("--fresh-workers", action="store_true", help="a new process per run")
    ap.add_argument("--modes", default="warm,fresh", help="figures: warm,fresh")
    args = ap.parse_args(argv)
    if args.spec:
        try:
            spec = subset(load_spec(Path(args.spec)), args.seeds, args.scenarios)
        except InvalidInput as exc:
            print(f"bench_campaign: error: {exc}", file=sys.stderr)
            return 2
        res = run_campaign(
            spec, out=args.out, num_cpus=args.num_cpus, fresh_workers=args.fresh_workers
        )
        print(json.dumps(res.summary()))
        print(format_table(res.summary()), file=sys.stderr)
        return 0
    print(json.dumps(figures(tuple(args.modes.split(",")))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
