"""The command line never lies: one-line errors with exit codes, help with defaults, real files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import cli

ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """``athlete-opt ARGV`` in this process: (exit code, stdout, stderr)."""
    try:
        rc = cli.main(list(argv))
    except SystemExit as exc:  # argparse errors and --help
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(rc: int, err: str, *words: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------------------------ files
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "garbage.npz").write_bytes(os.urandom(300))
    np.savez(d / "other.npz", a=np.zeros(3))  # a real .npz, not a terrain
    (d / "map.txt").write_text("0 0 0\n")
    good = ao.Terrain.flat(size=(20.0, 10.0), resolution=0.1)
    good.save(d / "flat.npz")
    full = (d / "flat.npz").read_bytes()
    (d / "truncated.npz").write_bytes(full[: len(full) // 2])
    (d / "bad.json").write_text("{not json")
    (d / "notcmds.json").write_text('{"a": 1}')
    (d / "badkind.json").write_text('[{"kind": "fly", "height": 3}]')
    (d / "notlog.json").write_text('{"events": [1, 2, 3]}')
    (d / "badlog.json").write_text('{"events": [{"op": "status", "id": 99, "status": "x"}]}')
    (d / "folder").mkdir()
    return d


@pytest.mark.parametrize(
    "name", ["missing.npz", "garbage.npz", "other.npz", "map.txt", "truncated.npz", "folder"]
)
@pytest.mark.parametrize("command", ["plan", "route", "simulate"])
def test_bad_terrain_files_are_one_line_errors(capsys, files, command, name):
    path = str(files / name)
    argv = {
        "plan": ["plan", path, "--goal", "3", "0"],
        "route": ["route", path, "--start", "0", "0", "--goal", "5", "0"],
        "simulate": ["simulate", path, str(files / "bad.json")],
    }[command]
    rc, out, err = run(capsys, *argv)
    line = one_line_error(rc, err, f"athlete-opt {command}: error:", name)
    assert "Terrain.save" in line and "athlete-opt terrain" in line  # says how to make one
    assert out == ""


@pytest.mark.parametrize(
    "name,why",
    [
        ("missing.json", "no such file"),
        ("bad.json", "not a command list"),
        ("notcmds.json", "not a command list"),
        ("badkind.json", "fly"),
    ],
)
def test_bad_command_files(capsys, files, name, why):
    rc, _, err = run(capsys, "simulate", str(files / "flat.npz"), str(files / name))
    one_line_error(rc, err, why, "ao.commands.save")


@pytest.mark.parametrize(
    "name", ["missing.json", "bad.json", "notlog.json", "badlog.json", "garbage.npz", "folder"]
)
def test_bad_plan_logs(capsys, files, name):
    rc, out, err = run(capsys, "replay", str(files / name))
    one_line_error(rc, err, "athlete-opt replay: error:", name, "plan_log.json")
    assert out == ""


def test_unknown_names_are_errors(capsys):
    rc, out, err = run(capsys, "bench", "nope")
    line = one_line_error(rc, err, "unknown benchmark 'nope'")
    for real in ("route", "chassis", "moves"):
        assert real in line  # the valid names are listed
    assert out == ""  # not "{}"
    rc, _, err = run(capsys, "demo", "nowhere")
    one_line_error(rc, err, "invalid choice", "'nowhere'", "--help")
    rc, _, err = run(capsys, "fly")
    one_line_error(rc, err, "invalid choice")
    rc, _, err = run(capsys, "route", "x.npz", "--start", "0")
    one_line_error(rc, err, "--start")


def test_bench_runs_the_packages_benchmarks_not_the_cwd(capsys, tmp_path, monkeypatch):
    decoy = tmp_path / "benchmarks"
    decoy.mkdir()
    marker = tmp_path / "decoy_ran"
    (decoy / "run_all.py").write_text(f"open({str(marker)!r}, 'w').write('x')\n")
    (decoy / "bench_decoy.py").write_text("")
    monkeypatch.chdir(tmp_path)
    rc, out, _ = run(capsys, "bench", "--list")
    assert rc == 0
    assert str(ROOT / "benchmarks") in out
    names = set(out.split(":", 2)[-1].split())
    assert {
        p.stem.removeprefix("bench_") for p in (ROOT / "benchmarks").glob("bench_*.py")
    } == names
    rc, _, err = run(capsys, "bench", "decoy")
    one_line_error(rc, err, "unknown benchmark 'decoy'")
    assert not marker.exists()
    assert cli.benchmarks_dir() == ROOT / "benchmarks"


def test_help_says_what_every_argument_is_with_defaults(capsys):
    for command, expect in {
        "demo": ["scenario", "(default: out/demo)", "(default: 0)"],
        "plan": [
            "Terrain.save",
            "--start",
            "yaw [rad]",
            "(default: [0.0, 0.0, 0.0])",
            "(default: 10)",
        ],
        "simulate": ["Terrain.save", "JSON command list", "--seed", "(default: 0)"],
        "route": ["Terrain.save", "(default: time)"],
        "view": ["RUN_DIR_OR_LOG", "(default: 8080)"],
        "terrain": ["OUT.npz", "Terrain.save", "--satellite"],
        "bench": ["installed", "--list"],
    }.items():
        rc, out, _ = run(capsys, command, "--help")
        assert rc == 0
        flat = " ".join(out.split())
        for e in expect:
            assert e in flat, (command, e, out)
    rc, out, _ = run(capsys, "--help")
    for command in ("demo", "view", "terrain", "route", "plan", "simulate", "replay", "bench"):
        assert command in out


def test_terrain_writes_what_route_reads(capsys, tmp_path):
    from athlete_opt import scenarios

    path = tmp_path / "ledge.npz"
    rc, out, _ = run(capsys, "terrain", "ledge", str(path))
    assert rc == 0 and str(path) in out
    t = ao.Terrain.load(path)
    want = scenarios.ledge().terrain
    np.testing.assert_array_equal(t.elevation, want.elevation)
    assert t.resolution == want.resolution and t.origin == want.origin
    rc, _, err = run(capsys, "terrain", "ledge", str(tmp_path / "ledge.png"))
    one_line_error(rc, err, ".npz")
    rc, _, err = run(capsys, "terrain", "ledge", "--satellite", str(tmp_path / "s.npz"))
    one_line_error(rc, err, "no satellite map")
    # route on a flat map: a straight line from the start to the goal
    flat = tmp_path / "flat.npz"
    ao.Terrain.flat(size=(60.0, 30.0), resolution=0.5).save(flat)
    rc, out, err = run(capsys, "route", str(flat), "--start", "-20", "0", "--goal", "20", "0")
    assert rc == 0, err
    plan = json.loads(out)
    xy = np.array(plan["xy"])
    assert plan["status"] == "ok"
    np.testing.assert_allclose(xy[[0, -1]], [[-20, 0], [20, 0]], atol=3.0)
    assert np.abs(xy[:, 1]).max() < 3.0  # nothing to go around
    assert "route:" in err  # progress on stderr, JSON alone on stdout


def test_a_subcommand_registers_in_one_line(capsys, tmp_path, monkeypatch):
    (tmp_path / "ao_fake_plugin.py").write_text(
        textwrap.dedent(
            """
            def register(subparsers):
                p = subparsers.add_parser("fake", help="a plugin subcommand")
                p.add_argument("--n", type=int, default=3, help="how many")

            def main(args):
                print("fake", args.n)
                return 7
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(cli, "PLUGINS", ("ao_fake_plugin",))
    rc, out, _ = run(capsys, "fake", "--n", "5")
    assert (rc, out.strip()) == (7, "fake 5")
    rc, out, _ = run(capsys, "--help")
    assert "fake" in out


def test_the_installed_entry_point_prints_one_line(tmp_path):
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "athlete_opt.cli",
            "plan",
            str(tmp_path / "nope.npz"),
            "--goal",
            "1",
            "0",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "no such file" in proc.stderr


def test_view_of_a_missing_or_empty_run_is_a_one_line_error(capsys, files):
    rc, _, err = run(capsys, "view", str(files / "nowhere"))
    one_line_error(rc, err, "athlete-opt view: error:", "no such folder")
    rc, _, err = run(capsys, "view", str(files / "folder"))
    one_line_error(rc, err, "no plan_log.json", "athlete-opt demo")
    rc, _, err = run(capsys, "view", str(files / "bad.json"))
    one_line_error(rc, err, "damaged or not a plan log")
