"""The campaign figure: success rate, commands per metre and planning time per scenario."""

from __future__ import annotations

import os
from typing import Any

__all__ = ["plot_campaign"]

_LEVEL_COLORS = {
    "route": "tab:blue",
    "chassis": "tab:orange",
    "move": "tab:green",
    "cspace": "tab:purple",
}


def _pyplot() -> Any:
    import matplotlib

    if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_campaign(summary: dict[str, Any], title: str | None = None) -> Any:
    """Three panels from a campaign summary (:meth:`CampaignResult.summary`).

    Left: success rate per scenario and overall, with the Wilson 95 % interval as error bars
    and ``k/n`` written on each bar. Middle: commands per metre of chassis path over the
    successful runs (mean, whiskers min-max). Right: mean planning time per run [s], stacked by
    level (route, chassis, move, cspace).

    Returns:
        The matplotlib Figure.
    """
    plt = _pyplot()
    groups = dict(summary["scenarios"])
    if len(groups) > 1:
        groups["overall"] = summary["overall"]
    names = list(groups)
    ys = list(range(len(names)))
    fig, (a1, a2, a3) = plt.subplots(
        1, 3, figsize=(13, 1.6 + 0.55 * len(names)), sharey=True, constrained_layout=True
    )
    for y, name in zip(ys, names, strict=True):
        g = groups[name]
        rate = g["success_rate"] or 0.0
        lo, hi = g["ci95"]
        color = "0.45" if name == "overall" else "tab:green"
        a1.barh(y, rate, color=color, alpha=0.8)
        a1.errorbar(rate, y, xerr=[[rate - lo], [hi - rate]], fmt="none", ecolor="k", capsize=4)
        a1.text(1.02, y, f"{g['successes']}/{g['runs']}", va="center", fontsize=8)
        cpm = g.get("commands_per_m")
        if cpm:
            a2.barh(y, cpm["mean"], color=color, alpha=0.8)
            a2.errorbar(
                cpm["mean"],
                y,
                xerr=[[cpm["mean"] - cpm["min"]], [cpm["max"] - cpm["mean"]]],
                fmt="none",
                ecolor="k",
                capsize=3,
            )
        left = 0.0
        times = g.get("planning_time_s") or {}
        order = [k for k in _LEVEL_COLORS if k in times] + sorted(set(times) - set(_LEVEL_COLORS))
        for level in order:
            st = times[level]
            if not st:
                continue
            c = _LEVEL_COLORS.get(level, "0.6")
            a3.barh(y, st["mean"], left=left, color=c, label=level if y == ys[0] else None)
            left += st["mean"]
    a1.set_yticks(ys, names, fontsize=8)
    a1.invert_yaxis()
    a1.set_xlim(0.0, 1.12)
    a1.set_xlabel("success rate (95 % Wilson interval)")
    a2.set_xlabel("commands per metre (successful runs)")
    a3.set_xlabel("planning time per run [s], by level")
    if a3.get_legend_handles_labels()[0]:
        a3.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=4)
    for ax in (a1, a2, a3):
        ax.grid(axis="x", alpha=0.3)
    n = summary["overall"]["runs"]
    fig.suptitle(title or f"campaign {summary.get('name', '')}: {n} runs", fontsize=10)
    return fig
