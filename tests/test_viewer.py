"""The 3D viewer: the scene holds what it claims, and a real browser draws it.

The browser test runs ``athlete-opt view`` on a demo output in headless Chromium (Debian's
``chromium``; ``.ci/run`` installs it) with software WebGL, takes screenshots over the DevTools
protocol and checks the pixels: terrain colours over a large part of the view and the robot's
colours (its chassis and its legs) around the centre, where the camera looks.
"""

from __future__ import annotations

import base64
import colorsys
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import athlete_opt as ao

pytest.importorskip("viser")

from athlete_opt.viz.viewer import LEG_RGB, Viewer, load_run, terrain_mesh  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A demo output: a short closed-loop run on a boulder field (real planners, real sim)."""
    from athlete_opt.cli import run_scenario
    from athlete_opt.scenarios import Scenario

    terrain = ao.Terrain.boulders(
        density=0.08, size=(16.0, 16.0), resolution=0.1, seed=3, clear=[(0.0, 0.0, 4.5)]
    )
    scene = Scenario(
        name="mini",
        terrain=terrain,
        start=ao.Pose2(0.0, 0.0, 0.0),
        goal_xy=(0.5, 0.0),
        description="half a metre across a boulder field's clearing",
    )
    out = tmp_path_factory.mktemp("run")
    summary = run_scenario(scene, out, quiet=True, trajectories=False, figures=False)
    assert summary["success"], summary["message"]
    return out


# ------------------------------------------------------------------------------ no browser
def test_terrain_mesh_is_the_terrain(ledge):
    v, f, c = terrain_mesh(ledge, max_vertices=20_000)
    assert len(v) <= 20_000 and f.max() < len(v) and c.shape == (len(v), 3)
    # every vertex lies on the terrain, so the mesh is the height map
    np.testing.assert_allclose(v[:, 2], ledge.height_at(v[:, :2]), atol=1e-9)
    assert v[:, 2].min() == pytest.approx(0.0) and v[:, 2].max() == pytest.approx(0.5)
    # two triangles per cell of the subsampled grid
    nx, ny = len(np.unique(v[:, 0])), len(np.unique(v[:, 1]))
    assert len(f) == 2 * (nx - 1) * (ny - 1)
    # high ground and low ground have different colours
    assert np.abs(c[v[:, 2] > 0.4].mean(0) - c[v[:, 2] < 0.1].mean(0)).max() > 30


def test_viewer_puts_the_robot_where_the_stance_is(robot, flat, ledge):
    st = robot.nominal_stance(ao.Pose2(0.4, -0.2, 0.3), flat)
    with Viewer(robot, flat, port=_free_port()) as viewer:
        viewer.show_stance(st)
        nodes = dict(viewer._robot_nodes)
        names = [go.name for go in viewer._visual.geometryObjects]
        chassis = nodes[names.index("chassis_0")]
        np.testing.assert_allclose(chassis.position, st.q[:3], atol=1e-6)
        r = robot.leg.wheel_radius
        for leg in range(6):
            wheel = nodes[names.index(f"leg{leg}_wheel_link_0")]
            # a wheel standing on flat ground has its centre one radius above its contact point
            np.testing.assert_allclose(wheel.position, st.feet[leg] + [0, 0, r], atol=0.02)
        with pytest.raises(ao.errors.InvalidInput):
            viewer.show_q(np.zeros(3))


def test_show_plan_and_play(robot, ledge):
    from athlete_opt.sim import Simulator

    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    plan = ao.MovePlanner(robot, ledge).plan(st, [ao.Pose2(x, 0.0, 0.0) for x in (0.0, 0.5, 1.0)])
    sim = Simulator(robot, ledge, seed=0)
    sim.reset(st)
    results = [sim.hold(0.3)]
    with Viewer(robot, ledge, port=_free_port()) as viewer:
        viewer.show_plan(plan)
        viewer.play(results, rationale=["hold still"], start=False)
        slider = viewer._player["slider"]
        t = viewer._player["t"]
        slider.value = float(t[-1])  # the robot follows the slider
        time.sleep(0.2)
        np.testing.assert_allclose(
            dict(viewer._robot_nodes)[0].position, results[0].telemetry.q[-1, :3], atol=1e-6
        )
        with pytest.raises(ao.errors.InvalidInput):
            viewer.play("nothing")
    with pytest.raises(ao.errors.InvalidInput):
        Viewer(robot, port=0)


def test_load_run_reads_a_demo_output(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["wall_time_s"] >= summary["run_time_s"] > 0  # the total includes the run
    run = load_run(run_dir)
    commands = json.loads((run_dir / "commands.json").read_text())
    assert len(run.commands) == len(commands) >= 1
    assert run.terrain is not None and run.telemetry is not None
    assert run.routes and run.routes[-1].shape[1] == 2
    assert all(run.rationale)  # the move planner said why for each command
    t = run.telemetry["t"]
    assert np.all(np.diff(t) > 0)
    assert run.t_start[0] == pytest.approx(t[0]) and run.t_end[-1] == pytest.approx(t[-1])
    # the log file itself works as well as the folder
    assert load_run(run_dir / "plan_log.json").commands == run.commands
    with pytest.raises(ao.errors.InvalidInput):
        load_run(run_dir / "nowhere")


# ------------------------------------------------------------------------------ browser
def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


class _DevTools:
    """Headless Chromium driven over the DevTools protocol (websockets, no other package)."""

    def __init__(self, exe: str, url: str, width: int = 1000, height: int = 700) -> None:
        self.profile = tempfile.mkdtemp(prefix="ao-chromium-")
        self.proc = subprocess.Popen(
            [
                exe,
                "--headless=new",
                "--no-sandbox",
                "--enable-unsafe-swiftshader",
                "--use-angle=swiftshader",
                f"--window-size={width},{height}",
                "--remote-debugging-port=0",
                "--remote-allow-origins=*",
                f"--user-data-dir={self.profile}",
                "--no-first-run",
                url,  # opened as the first page (navigating later detaches the session)
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=dict(os.environ, DBUS_SESSION_BUS_ADDRESS="disabled:"),  # no D-Bus waits
            start_new_session=True,  # its own process group: close() ends all its processes
        )
        self._id = 0
        try:
            self._connect()
        except BaseException:
            self.close()
            raise

    def _connect(self) -> None:
        port_file = Path(self.profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not port_file.is_file() or not port_file.read_text().strip():
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [p for p in json.load(r) if p.get("type") == "page"]
        from websockets.sync.client import connect

        self.ws = connect(pages[0]["webSocketDebuggerUrl"], max_size=64 * 2**20)

    def call(self, method: str, **params):
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv(timeout=60))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def screenshot(self) -> np.ndarray:
        from PIL import Image

        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        with Image.open(io.BytesIO(data)) as im:
            return np.asarray(im.convert("RGB"))

    def close(self) -> None:
        try:
            if hasattr(self, "ws"):
                self.ws.close()
        finally:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(self.proc.pid, sig)
                    self.proc.wait(timeout=10)
                    break
                except ProcessLookupError:
                    break
                except subprocess.TimeoutExpired:
                    continue
            shutil.rmtree(self.profile, ignore_errors=True)


def _classify(img: np.ndarray) -> dict[str, float]:
    """Fractions of the 3D view's pixels (the GUI panel, toast and axes gizmo cropped off)
    that are terrain-coloured, chassis-grey, or in a leg's colour; and where the robot is."""
    h, w = img.shape[:2]
    view = img[155 : h - 60, : w - 340].astype(float) / 255.0
    flat = view.reshape(-1, 3)
    hsv = np.array([colorsys.rgb_to_hsv(*p) for p in flat[::3]])  # every 3rd pixel: enough
    hue, s, v = hsv[:, 0] * 360, hsv[:, 1], hsv[:, 2]
    # the elevation colours: greens, yellows, browns (hue 20-175 deg, some saturation)
    terrain = (hue > 20) & (hue < 175) & (s > 0.15) & (v > 0.3)
    # the chassis: a dark blue-grey, lit
    chassis = (hue > 200) & (hue < 280) & (s > 0.05) & (s < 0.3) & (v > 0.15) & (v < 0.75)
    legs, robot = {}, chassis.copy()
    for k, rgb in enumerate(LEG_RGB):
        hk, sk, _ = colorsys.rgb_to_hsv(*(np.array(rgb) / 255.0))
        dh = np.abs((hue - hk * 360 + 180) % 360 - 180)
        mask = (dh < 12) & (s > 0.6 * sk) & (v > 0.25)
        legs[k] = float(mask.mean())
        if k in (0, 4, 5):  # colours the terrain never has
            robot |= mask
    ys, xs = np.divmod(np.arange(len(flat))[::3], view.shape[1])
    # where the robot is, as a fraction of the window (the camera looks at it: the centre)
    cx = float(xs[robot].mean() / w) if robot.any() else -1.0
    cy = float((ys[robot].mean() + 155) / h) if robot.any() else -1.0
    return {
        "terrain": float(terrain.mean()),
        "chassis": float(chassis.mean()),
        "red_leg": legs[0],
        "blue_leg": legs[4],
        "purple_leg": legs[5],
        "robot_x": cx,
        "robot_y": cy,
    }


def _drawn(c: dict[str, float]) -> bool:
    return (
        c["terrain"] > 0.15
        and c["chassis"] > 0.003
        and c["red_leg"] > 2e-4
        and (c["blue_leg"] > 2e-4 or c["purple_leg"] > 2e-4)
        and 0.3 < c["robot_x"] < 0.7
        and 0.3 < c["robot_y"] < 0.75
    )


def test_athlete_opt_view_draws_the_terrain_and_the_robot_in_chromium(run_dir, tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("no chromium on this machine: `apt-get install -y chromium` (.ci/run does)")
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    port = _free_port()
    view = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "athlete_opt.cli",
            "view",
            str(run_dir),
            "--port",
            str(port),
            "--seconds",
            "120",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    browser = None
    try:
        line = view.stdout.readline()  # printed once the scene is built
        assert "open http://" in line, (line, view.stderr.read() if view.poll() is not None else "")
        url = line.split("open ", 1)[1].split()[0]
        white = np.full((700, 1000, 3), 255, dtype=np.uint8)
        assert not _drawn(_classify(white))  # the check can fail: an empty page fails it
        browser = _DevTools(exe, url)
        deadline = time.monotonic() + 90  # software WebGL on a busy machine is slow
        while True:
            img = browser.screenshot()
            c = _classify(img)
            if _drawn(c) or time.monotonic() > deadline:
                break
            time.sleep(1.0)
        from PIL import Image

        Image.fromarray(img).save(tmp_path / "view.png")
        assert _drawn(c), f"scene not drawn: {c} (screenshot {tmp_path / 'view.png'})"
    finally:
        if browser is not None:
            browser.close()
        view.terminate()
        view.wait(timeout=20)


def test_run_footholds_are_where_lifted_feet_came_down():
    from athlete_opt.viz.viewer import run_footholds

    n = 10
    feet = np.zeros((2 * n, 6, 3))
    feet[:, :, 0] = np.arange(6)  # six feet along x
    contacts = np.ones((2 * n, 6), dtype=bool)
    # command 0: leg 2 lifts, swings 0.5 m along y and comes down 0.2 m higher
    contacts[3:7, 2] = False
    feet[3:n, 2] += np.linspace(0, 1, n - 3)[:, None] * [0.0, 0.5, 0.2]
    # command 1: a roll: every foot moves 1 m but none is lifted
    feet[n:] = feet[n - 1] + np.linspace(0, 1, n)[:, None, None] * [1.0, 0.0, 0.0]
    tel = {"feet": feet, "contacts": contacts, "command": np.repeat([0, 1], n)}
    points, legs = run_footholds(tel)
    assert legs == [2]
    np.testing.assert_allclose(points[0], [2.0, 0.5, 0.2])
