"""Which of two campaigns is better, and whether the difference is more than noise.

The primary figure is the success rate. When both campaigns ran the same runs (same scenarios
and seeds: the usual A/B test of a cost or a gain), the runs are paired by their id and the
exact McNemar test is used: only the discordant pairs (A succeeded where B failed, or the
reverse) carry information, and under "no difference" each is A's with probability 1/2
(McNemar 1947, "Note on the sampling error of the difference between correlated proportions").
Otherwise the two samples are independent and Fisher's exact test of the 2x2 table is used.
The cost of the successful runs (commands per metre) is compared with the Mann-Whitney U test
(Mann & Whitney 1947), and the planning time is reported as a ratio of means.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from athlete_opt.campaign.result import CampaignResult, load_campaign
from athlete_opt.campaign.summary import commands_per_metre, wilson_interval

__all__ = ["Comparison", "compare_campaigns", "compare_rows"]


@dataclass
class Comparison:
    """The comparison of campaign A with campaign B.

    Attributes:
        better: ``"A"``, ``"B"``, or None when neither success rate is better beyond noise.
        verdict: one sentence with the figures.
        alpha: significance level of the tests.
        overall: the figures over all common scenarios (see :func:`compare_rows`).
        scenarios: the same per scenario common to both.
        only_a: scenarios only A ran; only_b: only B ran (not compared).
    """

    better: str | None
    verdict: str
    alpha: float
    overall: dict[str, Any]
    scenarios: dict[str, dict[str, Any]] = field(default_factory=dict)
    only_a: list[str] = field(default_factory=list)
    only_b: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form."""
        return {
            "better": self.better,
            "verdict": self.verdict,
            "alpha": self.alpha,
            "overall": self.overall,
            "scenarios": self.scenarios,
            "only_a": self.only_a,
            "only_b": self.only_b,
        }


def _rate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    k, n = sum(bool(r["success"]) for r in rows), len(rows)
    lo, hi = wilson_interval(k, n)
    return {
        "successes": k,
        "runs": n,
        "rate": round(k / n, 4) if n else None,
        "ci95": [round(lo, 4), round(hi, 4)],
    }


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def compare_rows(
    rows_a: list[dict[str, Any]], rows_b: list[dict[str, Any]], alpha: float = 0.05
) -> dict[str, Any]:
    """Compare two sets of rows (e.g. one scenario of each campaign).

    Returns:
        ``a`` / ``b`` (successes, runs, rate, ci95), ``test`` (``"mcnemar_exact"`` when the
        rows pair up by run id, else ``"fisher_exact"``), ``p_value`` of "same success rate",
        ``discordant`` (paired: ``[A only, B only]``), ``better`` (``"A"``/``"B"``/None at
        ``alpha``), ``commands_per_m`` (means and the Mann-Whitney p-value over the
        successful runs) and ``planning_time_ratio`` (mean B / mean A per run).
    """
    from scipy import stats

    a, b = _rate(rows_a), _rate(rows_b)
    ids_a = {r["run_id"]: r for r in rows_a}
    ids_b = {r["run_id"]: r for r in rows_b}
    out: dict[str, Any] = {"a": a, "b": b}
    if ids_a and set(ids_a) == set(ids_b):
        only_a = sum(ids_a[i]["success"] and not ids_b[i]["success"] for i in ids_a)
        only_b = sum(ids_b[i]["success"] and not ids_a[i]["success"] for i in ids_a)
        n = only_a + only_b
        p = 1.0 if n == 0 else float(stats.binomtest(min(only_a, only_b), n, 0.5).pvalue)
        out.update(test="mcnemar_exact", discordant=[only_a, only_b])
    else:
        table = [
            [a["successes"], a["runs"] - a["successes"]],
            [b["successes"], b["runs"] - b["successes"]],
        ]
        p = float(stats.fisher_exact(table).pvalue) if a["runs"] and b["runs"] else 1.0
        out.update(test="fisher_exact", discordant=None)
    out["p_value"] = round(min(1.0, p), 6)
    better = None
    if p < alpha and a["rate"] is not None and b["rate"] is not None and a["rate"] != b["rate"]:
        better = "A" if a["rate"] > b["rate"] else "B"
    out["better"] = better
    cpm_a = [c for c in (commands_per_metre(r) for r in rows_a if r["success"]) if c is not None]
    cpm_b = [c for c in (commands_per_metre(r) for r in rows_b if r["success"]) if c is not None]
    cpm: dict[str, Any] = {"mean_a": _mean(cpm_a), "mean_b": _mean(cpm_b), "p_value": None}
    if len(cpm_a) >= 2 and len(cpm_b) >= 2 and len(set(cpm_a + cpm_b)) > 1:
        cpm["p_value"] = round(float(stats.mannwhitneyu(cpm_a, cpm_b).pvalue), 6)
    out["commands_per_m"] = cpm
    pt_a = _mean([sum((r.get("planning_time_s") or {}).values()) for r in rows_a])
    pt_b = _mean([sum((r.get("planning_time_s") or {}).values()) for r in rows_b])
    out["planning_time_ratio"] = round(pt_b / pt_a, 4) if pt_a and pt_b is not None else None
    return out


def _as_result(x: Any) -> CampaignResult:
    if isinstance(x, CampaignResult):
        return x
    if isinstance(x, (str, Path)):
        return load_campaign(x)
    raise TypeError(f"give a campaign folder or a CampaignResult, got {type(x).__name__}")


def compare_campaigns(a: Any, b: Any, alpha: float = 0.05) -> Comparison:
    """Compare campaign ``a`` with campaign ``b`` (folders or :class:`CampaignResult`).

    Scenarios are matched by their label (``name(params)`` unless labelled); rows are paired
    by run id (scenario name, parameters and seed) when both ran the same runs.

    Returns:
        The :class:`Comparison`; ``better`` is None unless the success rates differ with
        p < ``alpha``.

    Raises:
        InvalidInput: a folder holds no campaign.
    """
    ra, rb = _as_result(a), _as_result(b)
    by_a: dict[str, list[dict[str, Any]]] = {}
    by_b: dict[str, list[dict[str, Any]]] = {}
    for r in ra.rows:
        by_a.setdefault(r["scenario"], []).append(r)
    for r in rb.rows:
        by_b.setdefault(r["scenario"], []).append(r)
    common = [k for k in by_a if k in by_b]
    per = {k: compare_rows(by_a[k], by_b[k], alpha) for k in common}
    overall = compare_rows(
        [r for k in common for r in by_a[k]], [r for k in common for r in by_b[k]], alpha
    )
    better = overall["better"]
    fa, fb = overall["a"], overall["b"]
    figures = (
        f"A {fa['successes']}/{fa['runs']} vs B {fb['successes']}/{fb['runs']} "
        f"({overall['test'].replace('_', ' ')}, p = {overall['p_value']:.3g})"
    )
    if not common:
        verdict = "no scenario in common: nothing to compare"
    elif better is None:
        verdict = f"no difference beyond noise at alpha {alpha}: {figures}"
    else:
        verdict = f"{better} is better: {figures}"
    return Comparison(
        better=better,
        verdict=verdict,
        alpha=alpha,
        overall=overall,
        scenarios=per,
        only_a=[k for k in by_a if k not in by_b],
        only_b=[k for k in by_b if k not in by_a],
    )
