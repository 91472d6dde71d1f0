"""Campaigns: the spec check, real closed-loop runs on local Ray, rows, resume, statistics."""

from __future__ import annotations

import json
import math
import os
import sys
import time

import pytest

import athlete_opt as ao
from athlete_opt.campaign import (
    CampaignSpec,
    RayStartFailed,
    compare_campaigns,
    compare_rows,
    format_table,
    load_campaign,
    load_spec,
    plot_campaign,
    read_rows,
    run_campaign,
    start_ray,
    summarize,
    wilson_interval,
)
from athlete_opt.campaign import cli as campaign_cli
from athlete_opt.campaign.result import append_row
from athlete_opt.campaign.run import ROW_FIELDS, execute_run
from athlete_opt.errors import InvalidInput, UnknownName

#: the cheapest real closed loop: 2 m of boulder field (start and goal clearings overlap, so
#: the robot rolls once), the C-space refinement off, the simulator at its largest step
SHORT = {"name": "boulder_field", "params": {"length": 2.0}, "label": "boulders 2 m"}
INVALID = {"name": "boulder_field", "params": {"density": -1.0}, "label": "invalid"}
FAST = {"executive": {"plan_trajectories": False}, "sim": {"dt": 0.002}}


@pytest.fixture(scope="module")
def flat_npz(tmp_path_factory):
    path = tmp_path_factory.mktemp("terrain") / "flat.npz"
    ao.Terrain.flat(size=(14.0, 12.0), center=(1.0, 0.0), resolution=0.05).save(path)
    return path


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    try:
        started = start_ray(num_cpus=2, attempts=3)
    except RayStartFailed as exc:  # Ray's node has a fixed 30 s start-up deadline
        pytest.skip(f"Ray could not start on this (overloaded?) machine: {exc}")
    yield ray
    if started:
        ray.shutdown()


# --- the spec is checked before anything runs ------------------------------------------------


def test_spec_is_the_product_of_scenarios_and_seeds(flat_npz):
    spec = CampaignSpec.from_dict(
        {
            "scenarios": [
                SHORT,
                {"name": "ledge", "params": {"height": 0.3}},
                {
                    "name": "terrain",
                    "params": {"path": str(flat_npz), "start": [0, 0, 0], "goal": [2, 0]},
                },
            ],
            "seeds": 3,
            **FAST,
        }
    )
    runs = spec.runs()
    assert len(runs) == 9 and [r.seed for r in runs[:3]] == [0, 1, 2]
    assert len({r.run_id for r in runs}) == 9  # ids are distinct and stable
    assert runs[0].run_id == CampaignSpec.from_dict(spec.to_dict()).runs()[0].run_id
    # the seed goes to the builder when it takes one (boulder_field), not to ledge's
    assert runs[0].scenario.takes_seed and not runs[3].scenario.takes_seed
    assert runs[3].scenario.key == "ledge(height=0.3)"
    assert runs[6].scenario.params["start"] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"scenarios": [{"name": "moon"}], "seeds": [0]}, "unknown scenario 'moon'"),
        (
            {"scenarios": [{"name": "ledge", "params": {"heigth": 0.3}}], "seeds": [0]},
            "unknown ledge option 'heigth'",
        ),
        ({"scenarios": [SHORT], "seeds": [0], "executive": {"marign": 1}}, "executive option"),
        ({"scenarios": [SHORT], "seeds": [0], "sim": {"faults": 1}}, "sim option 'faults'"),
        ({"scenarios": [SHORT], "seeds": [0], "exec": {}}, "unknown spec key 'exec'"),
        ({"scenarios": [SHORT], "seeds": [0, 0]}, "seed twice"),
        ({"scenarios": [SHORT], "seeds": [-1]}, "integer >= 0"),
        ({"scenarios": [SHORT]}, "needs 'scenarios' and 'seeds'"),
        ({"scenarios": [SHORT, SHORT], "seeds": [0]}, "appears twice"),
        (
            {"scenarios": [{"name": "boulder_field", "params": {"seed": 3}}], "seeds": [0]},
            "give seeds in 'seeds'",
        ),
        (
            {"scenarios": [{"name": "terrain", "params": {"path": "nowhere.npz"}}], "seeds": [0]},
            "not found",
        ),
    ],
)
def test_bad_spec_is_a_one_line_typed_error(bad, match):
    with pytest.raises(InvalidInput, match=match) as err:
        CampaignSpec.from_dict(bad)
    assert "\n" not in str(err.value)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(UnknownName) as err:
        CampaignSpec.from_dict({"scenarios": [{"name": "moon"}], "seeds": [0]})
    assert {"ledge", "boulder_field", "base_camp", "terrain"} <= set(err.value.valid)


def test_terrain_needs_start_and_goal(flat_npz):
    with pytest.raises(InvalidInput, match="params.start"):
        CampaignSpec.from_dict(
            {"scenarios": [{"name": "terrain", "params": {"path": str(flat_npz)}}], "seeds": [0]}
        )
    # or stored in the terrain's features; paths relative to the spec file
    t = ao.Terrain.load(flat_npz)
    t2 = ao.Terrain(
        t.elevation, t.resolution, t.origin, features={"start": [0, 0, 0], "goal": [3, 0]}
    )
    t2.save(flat_npz.parent / "with_goal.npz")
    spec_file = flat_npz.parent / "spec.json"
    spec_file.write_text(
        json.dumps(
            {"scenarios": [{"name": "terrain", "params": {"path": "with_goal.npz"}}], "seeds": [4]}
        )
    )
    run = load_spec(spec_file).runs()[0]
    assert run.scenario.params["goal"] == [3.0, 0.0] and run.seed == 4


def test_cli_rejects_a_bad_spec_before_anything_runs(tmp_path, capsys):
    spec = tmp_path / "bad.json"
    spec.write_text(json.dumps({"scenarios": [{"name": "moon"}], "seeds": [0]}))
    rc = campaign_cli.main([str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "unknown scenario 'moon'" in err[0]
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written
    assert campaign_cli.main([]) == 2


def test_cli_registers_into_a_parent_parser(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    import argparse

    p = argparse.ArgumentParser(prog="athlete-opt")
    campaign_cli.register(p.add_subparsers(dest="command"))
    args = p.parse_args(["campaign", "s.json", "--out", "d", "--num-cpus", "2"])
    assert args.fn is campaign_cli.main and args.num_cpus == 2 and args.spec == "s.json"
    assert args.fn(args) == 2  # what `athlete-opt` main does: s.json does not exist
    args = p.parse_args(["campaign", "--compare", "a", "b"])
    assert args.compare == ["a", "b"] and args.fn(args) == 2  # no campaign in a, b


# --- statistics, independently checked -------------------------------------------------------


def test_wilson_interval_matches_newcombe_1998():
    # Newcombe (1998), "Two-sided confidence intervals for the single proportion", Table I
    for (k, n), want in {
        (81, 263): (0.2553, 0.3662),
        (15, 148): (0.0624, 0.1605),
        (0, 20): (0.0, 0.1611),
        (1, 29): (0.0061, 0.1718),
    }.items():
        lo, hi = wilson_interval(k, n)
        assert lo == pytest.approx(want[0], abs=1e-4) and hi == pytest.approx(want[1], abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def _rows(outcomes, scenario="s", n_commands=4, distance=2.0):
    return [
        {
            "run_id": f"{scenario}-{i}",
            "scenario": scenario,
            "seed": i,
            "success": bool(ok),
            "status": "ok" if ok else "stuck",
            "error": None,
            "n_commands": n_commands,
            "distance_m": distance,
            "wall_time_s": 1.0,
            "simulated_time_s": 10.0,
            "planning_time_s": {"route": 0.5, "move": 1.5},
            "replans": {"move:goal_failed": 1},
            "min_margin_m": 0.5,
            "max_torque_ratio": 0.4,
            "distance_to_goal_m": 0.1,
        }
        for i, ok in enumerate(outcomes)
    ]


def test_paired_comparison_is_exact_mcnemar():
    # the same 8 runs: A fails where B succeeds in 6 of them, never the reverse
    a = _rows([1, 0, 0, 0, 0, 0, 0, 1])
    b = _rows([1, 1, 1, 1, 1, 1, 1, 1], n_commands=2)
    out = compare_rows(a, b)
    assert out["test"] == "mcnemar_exact" and out["discordant"] == [0, 6]
    assert out["p_value"] == pytest.approx(2 * 0.5**6)  # two-sided exact binomial
    assert out["better"] == "B"
    assert out["commands_per_m"]["mean_a"] == pytest.approx(2.0)
    # one discordant pair is noise
    out = compare_rows(_rows([1, 0, 1]), _rows([1, 1, 1]))
    assert out["better"] is None and out["p_value"] == pytest.approx(1.0)


def test_unpaired_comparison_is_fisher_exact():
    a = _rows([1] * 8 + [0] * 2, scenario="a")
    b = _rows([1] * 1 + [0] * 5, scenario="b")
    out = compare_rows(a, b)
    assert out["test"] == "fisher_exact"

    # hypergeometric by hand: margins 10/6 rows, 9/7 columns, N = 16
    def h(x):
        return math.comb(10, x) * math.comb(6, 9 - x) / math.comb(16, 9)

    p_obs = h(8)
    p = sum(h(x) for x in range(3, 10) if h(x) <= p_obs * (1 + 1e-9))
    assert out["p_value"] == pytest.approx(p, rel=1e-5) and out["better"] == "A"


def test_summary_counts_every_run_and_groups_by_scenario():
    rows = _rows([1, 1, 0], scenario="x") + _rows([0, 0], scenario="y")
    rows[-1].update(error="InvalidInput: bad", status="error", distance_m=None)
    s = summarize(rows, name="t")
    assert s["overall"]["runs"] == 5 and s["overall"]["successes"] == 2
    assert s["scenarios"]["x"]["success_rate"] == pytest.approx(2 / 3, abs=1e-4)
    assert s["scenarios"]["y"]["errors"] == 1
    assert s["scenarios"]["x"]["ci95"] == pytest.approx(wilson_interval(2, 3), abs=1e-4)
    assert s["scenarios"]["x"]["commands_per_m"]["mean"] == pytest.approx(2.0)
    assert s["overall"]["replans"] == {"move:goal_failed": 5}
    table = format_table(s).splitlines()
    assert len(table) == 2 + 3 and table[2].startswith("| x | 3 | 2 | 0.21-0.94 | 2.00 |")
    fig = plot_campaign(s)
    rate_ax = fig.axes[0]
    widths = sorted(round(p.get_width(), 4) for p in rate_ax.patches)
    assert widths == sorted([round(2 / 3, 4), 0.0, 0.4])  # x, y, overall
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_torn_last_line_is_skipped_and_not_glued_to_the_next_row(tmp_path):
    p = tmp_path / "results.jsonl"
    append_row(p, {"run_id": "a", "x": 1})
    with p.open("a") as fh:
        fh.write('{"run_id": "b", "x"')  # the driver died mid-write
    assert [r["run_id"] for r in read_rows(p)] == ["a"]
    append_row(p, {"run_id": "c", "x": 3})
    assert [r["run_id"] for r in read_rows(p)] == ["a", "c"]


# --- real closed-loop runs on local Ray (2 CPUs) -----------------------------------------------


def test_campaign_on_ray_rows_parallelism_and_resume(ray_local, tmp_path, flat_npz):
    terrain = {
        "name": "terrain",
        "params": {"path": str(flat_npz), "start": [0, 0, 0], "goal": [1.8, 0.0]},
        "label": "flat 1.8 m",
    }
    spec = {"name": "t", "scenarios": [SHORT, terrain, INVALID], "seeds": [0], **FAST}
    out = tmp_path / "camp"
    res = run_campaign(spec, out=out, progress=False)
    rows = read_rows(out / "results.jsonl")
    assert len(rows) == 3 and all(tuple(r) == ROW_FIELDS for r in rows)
    by = {r["scenario"]: r for r in rows}
    # the invalid run is a row with its typed error; the others went on and reached the goal
    bad = by["invalid"]
    assert bad["success"] is False and bad["error"].startswith("InvalidInput: density")
    for key, goal in (("boulders 2 m", (2.0, 0.0)), ("flat 1.8 m", (1.8, 0.0))):
        r = by[key]
        assert r["success"] and r["error"] is None, r["message"]
        assert r["distance_to_goal_m"] <= 0.5 + 1e-9  # the executive's goal tolerance
        # it covered (about) the way from the start to the goal, in few commands
        assert r["distance_m"] >= math.hypot(*goal) - 0.5 - 1e-9
        assert 1 <= r["n_commands"] == sum(r["commands"].values())
        assert r["simulated_time_s"] > 0 and r["max_torque_ratio"] < 1.0
        assert set(r["planning_time_s"]) >= {"route", "chassis", "move"}
    # two warm workers (one per CPU, not the driver) served the three runs: one served two
    pids = [r["pid"] for r in rows]
    assert len(set(pids)) == 2 and os.getpid() not in pids
    # the two real runs overlapped in time: the span from the first start to the last end is
    # clearly less than the runs one after another would take. (The campaign's whole wall time,
    # Ray's and the workers' start-up included, is compared with a loop in
    # benchmarks/bench_campaign.py: with runs of a few seconds start-up decides it.)
    real = [by["boulders 2 m"], by["flat 1.8 m"]]
    assert max(r["started_at"] for r in real) < min(r["ended_at"] for r in real)
    span = max(r["ended_at"] for r in real) - min(r["started_at"] for r in real)
    assert span < 0.85 * sum(r["wall_time_s"] for r in real)
    assert res.wall_time >= span
    summary = json.loads((out / "summary.json").read_text())
    assert summary["overall"]["runs"] == 3 and summary["overall"]["successes"] == 2
    assert (out / "summary.png").stat().st_size > 10_000
    assert res.summary()["scenarios"]["invalid"]["errors"] == 1

    # interrupted: the last row lost and the one before torn mid-write
    lines = (out / "results.jsonl").read_text().splitlines()
    keep = [ln for ln in lines if json.loads(ln)["scenario"] != "invalid"]
    (out / "results.jsonl").write_text("\n".join(keep) + "\n" + '{"run_id": "7a7')
    again = run_campaign(spec, out=out, progress=False)
    assert again.skipped == 2 and again.ran == 1  # only the missing run was redone
    resumed = {r["scenario"]: r for r in again.rows}
    for key in ("boulders 2 m", "flat 1.8 m"):
        assert resumed[key] == by[key]  # the finished rows untouched (same pid, same times)
    assert resumed["invalid"]["pid"] != bad["pid"]
    assert len(read_rows(out / "results.jsonl")) == 3
    # a resumed folder with other executive options is refused
    with pytest.raises(InvalidInput, match="executive options"):
        run_campaign({**spec, "executive": {"plan_trajectories": True}}, out=out, progress=False)
    # comparing the campaign with itself: no difference
    cmp = compare_campaigns(out, load_campaign(out))
    assert cmp.better is None and cmp.overall["test"] == "mcnemar_exact"


def test_fresh_workers_give_every_run_its_own_process(ray_local):
    # runs that fail at once (invalid scenario values): only the processes are looked at
    spec = {"scenarios": [INVALID], "seeds": [0, 1, 2], **FAST}
    fresh = run_campaign(spec, progress=False, fresh_workers=True).rows
    warm = run_campaign(spec, progress=False).rows
    assert len({r["pid"] for r in fresh}) == 3  # a new worker process per run
    assert len({r["pid"] for r in warm}) <= 2  # one warm worker per CPU, reused
    assert [r["error"] for r in fresh] == [r["error"] for r in warm]
    assert all(r["error"].startswith("InvalidInput: density") for r in warm)


@pytest.mark.parametrize("fresh", [False, True], ids=["warm", "fresh"])
def test_a_worker_that_dies_is_retried_once_then_recorded(ray_local, tmp_path, fresh):
    from athlete_opt.campaign.runner import _stream

    spec = CampaignSpec.from_dict({"scenarios": [INVALID], "seeds": [0, 1, 2], **FAST})
    attempts = tmp_path / "attempts"
    attempts.mkdir()

    def dies_on_seed_1(run, *args):
        (attempts / f"{run.seed}-{os.getpid()}").touch()
        if run.seed == 1:
            os._exit(1)  # the worker process dies (as a segfault or the OOM killer would)
        if run.seed == 2:
            raise RuntimeError("a bug outside execute_run")  # the process lives on
        return execute_run(run, *args)

    rows: list[dict] = []
    _stream(ray_local, spec.runs(), rows.append, fn=dies_on_seed_1, fresh_workers=fresh)
    by = {r["seed"]: r for r in rows}
    assert len(rows) == 3 and by[0]["status"] == "error"  # the other runs went on
    assert by[1]["status"] == "worker_died" and "retried once" in by[1]["error"]
    assert by[1]["success"] is False
    tries = [p.name for p in attempts.iterdir() if p.name.startswith("1-")]
    assert len(tries) == 2  # tried twice, in two processes (the first one died)
    assert by[2]["status"] == "crashed" and by[2]["success"] is False
    assert by[2]["error"] == "RuntimeError: a bug outside execute_run"
    assert len([p for p in attempts.iterdir() if p.name.startswith("2-")]) == 1  # not retried
    assert by[0]["pid"] != os.getpid()


def test_python_dash_m_entry_point_runs_the_cli(tmp_path):
    spec = tmp_path / "bad.json"
    spec.write_text("{not json")
    proc = _cli(spec)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "not valid JSON" in err


def test_missing_ray_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"scenarios": [INVALID], "seeds": [0]}))
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if not installed
    rc = campaign_cli.main([str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "pip install 'athlete-opt[campaign]'" in err
    assert not (tmp_path / "out").exists()


def test_bad_ray_arguments_are_typed_errors():
    with pytest.raises(InvalidInput, match="local Ray"):
        start_ray(num_cpus=2, address="auto")
    with pytest.raises(InvalidInput, match=">= 1"):
        start_ray(num_cpus=0)


def test_campaign_is_a_lazy_subpackage_with_sorted_names():
    import athlete_opt.campaign as camp

    assert "campaign" in ao.__all__ and ao.campaign is camp
    assert list(camp.__all__) == sorted(camp.__all__)
    assert all(hasattr(camp, n) for n in camp.__all__)


def _cli(*argv):
    import subprocess

    return subprocess.Popen(
        [sys.executable, "-m", "athlete_opt.campaign", *map(str, argv)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )


def test_cli_joins_a_running_cluster_with_address(ray_local, tmp_path):
    # the module's Ray is "the cluster"; the command is another driver that joins it
    address = ray_local.get_runtime_context().gcs_address
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"scenarios": [INVALID], "seeds": [0, 1], **FAST}))
    proc = _cli(spec, "--out", tmp_path / "out", "--address", address, "--quiet", "--no-figure")
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    summary = json.loads(stdout)
    assert summary["overall"]["runs"] == 2 and summary["overall"]["errors"] == 2
    assert "Started a local Ray instance" not in err  # it joined, it did not start one
    assert len(read_rows(tmp_path / "out" / "results.jsonl")) == 2


@pytest.mark.slow
def test_cli_interrupted_then_resumed(ray_local, tmp_path):
    # a real interruption: Ctrl-C to the command while runs are in flight, then the same
    # campaign again: the finished rows are kept, only the others run
    import signal

    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"scenarios": [SHORT], "seeds": [0, 1, 2], **FAST}))
    out = tmp_path / "out"
    proc = _cli(spec, "--out", out, "--num-cpus", 2, "--quiet")
    deadline = time.monotonic() + 600
    while not read_rows(out / "results.jsonl") and time.monotonic() < deadline:
        time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "to resume" in err, err[-2000:]
    first = read_rows(out / "results.jsonl")
    assert 1 <= len(first) < 3
    again = run_campaign(spec, out=out, progress=False)
    assert again.skipped == len(first) and again.ran == 3 - len(first)
    kept = {r["run_id"]: r for r in again.rows}
    assert all(kept[r["run_id"]] == r for r in first)
    assert sorted(r["seed"] for r in again.rows) == [0, 1, 2]
    assert all(r["success"] for r in again.rows), [r["message"] for r in again.rows]
