"""What a campaign's rows say: success rates with confidence intervals, cost per metre, timing.

The success rate of ``k`` successes in ``n`` runs is reported with the Wilson score interval
(Wilson 1927, "Probable inference, the law of succession, and statistical inference"), which
stays inside [0, 1] and is honest for the small ``n`` and the rates near 0 or 1 of robot
campaigns, where the normal ("Wald") interval collapses to a point.
"""

from __future__ import annotations

import math
import statistics
from typing import Any

__all__ = ["Z95", "format_table", "summarize", "wilson_interval"]

#: two-sided 95 % quantile of the standard normal
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    r"""Wilson score interval of a binomial proportion.

    .. math::
        \frac{\hat p + z^2/2n \pm z \sqrt{\hat p (1-\hat p)/n + z^2/4n^2}}{1 + z^2/n}

    Args:
        successes: number of successes ``k`` (0 <= k <= n).
        n: number of trials (0 gives the uninformative interval (0, 1)).
        z: normal quantile (default 95 % two-sided).

    Returns:
        ``(low, high)`` bounds of the success probability.
    """
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def _stats(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {
        "mean": round(statistics.fmean(values), 4),
        "median": round(statistics.median(values), 4),
        "min": round(min(values), 4),
        "max": round(max(values), 4),
    }


def commands_per_metre(row: dict[str, Any]) -> float | None:
    """Commands executed per metre of chassis path covered (None without distance)."""
    d = row.get("distance_m")
    if not d or d <= 0:
        return None
    return row["n_commands"] / d


def _group(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    ok = [r for r in rows if r["success"]]
    lo, hi = wilson_interval(len(ok), n)
    statuses: dict[str, int] = {}
    replans: dict[str, int] = {}
    levels: dict[str, list[float]] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        for cause, k in (r.get("replans") or {}).items():
            replans[cause] = replans.get(cause, 0) + k
        for level, t in (r.get("planning_time_s") or {}).items():
            levels.setdefault(level, []).append(float(t))
    measured = [r for r in rows if r.get("error") is None]
    cpm = [c for c in (commands_per_metre(r) for r in ok) if c is not None]
    margins = [r["min_margin_m"] for r in measured if r.get("min_margin_m") is not None]
    torques = [r["max_torque_ratio"] for r in measured if r.get("max_torque_ratio") is not None]
    return {
        "runs": n,
        "successes": len(ok),
        "errors": sum(r.get("error") is not None for r in rows),
        "success_rate": round(len(ok) / n, 4) if n else None,
        "ci95": [round(lo, 4), round(hi, 4)],
        "statuses": dict(sorted(statuses.items())),
        "commands_per_m": _stats(cpm),
        "planning_time_s": {k: _stats(v) for k, v in sorted(levels.items())},
        "planning_time_total_s": _stats(
            [sum((r.get("planning_time_s") or {}).values()) for r in measured]
        ),
        "wall_time_s": _stats([float(r["wall_time_s"]) for r in rows]),
        "simulated_time_s": _stats([r["simulated_time_s"] for r in measured]),
        "distance_to_goal_m": _stats([r["distance_to_goal_m"] for r in measured]),
        "min_margin_m": round(min(margins), 4) if margins else None,
        "max_torque_ratio": round(max(torques), 4) if torques else None,
        "replans": dict(sorted(replans.items())),
    }


def summarize(rows: list[dict[str, Any]], name: str = "campaign") -> dict[str, Any]:
    """Summary of a campaign's rows: overall and per scenario (JSON-safe).

    Per group: ``runs``, ``successes``, ``errors`` (rows whose run raised), ``success_rate``
    and its Wilson 95 % interval ``ci95``, ``statuses``, commands per metre of chassis path
    over the successful runs, planning time [s] per level and in total, wall and simulated
    time [s], distance left to the goal [m], the smallest support margin [m], the largest
    torque ratio and the replans by cause. Every run counts in the success rate, including
    the ones that raised.
    """
    scenarios: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        scenarios.setdefault(r["scenario"], []).append(r)
    return {
        "name": name,
        "overall": _group(rows),
        "scenarios": {k: _group(v) for k, v in scenarios.items()},
    }


def format_table(summary: dict[str, Any]) -> str:
    """The summary as a Markdown table: one line per scenario, then the overall line."""
    head = (
        "| scenario | runs | reached goal | 95 % interval | commands/m | planning s/run "
        "| wall s/run |\n|---|---|---|---|---|---|---|"
    )
    lines = [head]
    groups = dict(summary["scenarios"])
    if len(groups) > 1:
        groups["overall"] = summary["overall"]
    for name, g in groups.items():
        cpm = g.get("commands_per_m")
        plan = g.get("planning_time_total_s")
        wall = g.get("wall_time_s")
        lo, hi = g["ci95"]
        cells = [
            name,
            str(g["runs"]),
            str(g["successes"]),
            f"{lo:.2f}-{hi:.2f}",
            f"{cpm['mean']:.2f}" if cpm else "-",
            f"{plan['mean']:.1f}" if plan else "-",
            f"{wall['mean']:.0f}" if wall else "-",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
