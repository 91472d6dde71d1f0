"""A 3D viewer in the browser (viser): terrain, robot, plans and executions.

:class:`Viewer` serves a scene at ``http://HOST:PORT``: the terrain as a hill-shaded mesh in its
elevation colours (those of :func:`~athlete_opt.viz.plot_terrain`), the robot from its URDF
(Pinocchio's visual model; each leg in its figure colour, leg 0 red ... leg 5 purple) at any
stance, the route, the chassis plan, footholds with their acceptable regions, the support
polygon and the centre of mass. :meth:`Viewer.play` adds a time slider (and a play button) over
an execution's telemetry and a list of the executed commands with their rationale: picking one
shows the stance it ended in.

:func:`load_run` reads a folder written by ``athlete-opt demo`` (or its ``plan_log.json``) and
:meth:`Viewer.show_run` shows all of it; ``athlete-opt view RUN_DIR`` does both.

World frame: x forward, y left, z up [m], as everywhere in athlete-opt.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.viz.run import RunData, load_run, run_footholds

__all__ = ["RunData", "Viewer", "load_run", "run_footholds", "terrain_mesh"]

#: RGB of each leg (matplotlib's tab colours, as in every figure)
LEG_RGB = (
    (214, 39, 40),
    (255, 127, 14),
    (188, 189, 34),
    (44, 160, 44),
    (31, 119, 180),
    (148, 103, 189),
)
CHASSIS_RGB = (70, 70, 80)
ROUTE_RGB = (50, 230, 50)
PLAN_RGB = (255, 140, 0)
SUPPORT_RGB = (20, 20, 20)
COM_RGB = (230, 0, 200)
REGION_RGB = (0, 200, 220)


def _need_viser() -> Any:
    try:
        import viser
    except ImportError:
        raise InvalidInput(
            "ao.viz.Viewer needs the viser package: pip install 'athlete-opt[viewer]' "
            "(or pip install viser)"
        ) from None
    return viser


def terrain_mesh(
    terrain: Any, max_vertices: int = 250_000
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices ``(n, 3)`` [m], triangles ``(m, 3)`` and RGB colours ``(n, 3)`` of a terrain.

    One vertex per elevation sample (every ``k``-th sample in x and y when the grid has more
    than ``max_vertices`` samples), two triangles per grid cell. The colours are the hill-shaded
    elevation colours of :func:`~athlete_opt.viz.plot_terrain` (lowest to highest elevation);
    unknown samples are grey and drawn at the lowest known elevation.

    Raises:
        InvalidInput: ``max_vertices`` < 4.
    """
    from matplotlib.colors import LightSource

    from athlete_opt.viz.terrain import elevation_cmap

    if max_vertices < 4:
        raise InvalidInput(f"max_vertices must be >= 4, got {max_vertices}")
    z = np.asarray(terrain.elevation, dtype=float)
    k = max(1, int(np.ceil(np.sqrt(z.size / max_vertices))))
    z = z[::k, ::k]
    x = np.asarray(terrain.x)[::k]
    y = np.asarray(terrain.y)[::k]
    known = np.isfinite(z)
    zf = np.where(known, z, np.nanmin(z) if known.any() else 0.0)
    lo, hi = float(zf.min()), float(zf.max())
    if hi - lo < 1e-9:
        hi = lo + 1.0
    res = terrain.resolution * k
    rgb = LightSource(azdeg=315, altdeg=45).shade(
        zf,
        cmap=elevation_cmap(),
        vert_exag=1.0,
        dx=res,
        dy=res,
        blend_mode="soft",
        vmin=lo,
        vmax=hi,
    )[..., :3]
    rgb[~known] = 0.6
    ny, nx = zf.shape
    xx, yy = np.meshgrid(x, y)
    verts = np.column_stack([xx.ravel(), yy.ravel(), zf.ravel()])
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    colors = np.round(rgb.reshape(-1, 3) * 255).astype(np.uint8)
    return verts, faces, colors


class Viewer:
    """A viser scene of the robot and its plans, served at ``http://host:port``.

    Args:
        robot: the :class:`~athlete_opt.robot.AthleteModel` (its URDF's visual shapes are drawn).
        terrain: drawn as a mesh if given (also :meth:`show_terrain`).
        port: HTTP port; the next free one is used if it is taken (see :attr:`port`).
        host: address to serve on (``"0.0.0.0"`` for every interface).
        environment: a viser environment map for image-based lighting (``"warehouse"``,
            ``"city"``, ...; looks best on a GPU), or None: a sky light, quick everywhere.

    Example::

        viewer = ao.viz.Viewer(robot, terrain)
        viewer.show_stance(stance)
        viewer.show_plan(mplan)          # the commands' stances, footholds and their regions
        viewer.play(results)             # a time slider over the executed telemetry
        viewer.close()

    Raises:
        InvalidInput: viser is not installed, or bad arguments.
    """

    def __init__(
        self,
        robot: Any,
        terrain: Any = None,
        port: int = 8080,
        host: str = "127.0.0.1",
        environment: str | None = None,
    ) -> None:
        import pinocchio as pin

        viser = _need_viser()
        if not (isinstance(port, int) and 0 < port < 65536):
            raise InvalidInput(f"port must be an integer in 1..65535, got {port!r}")
        self.robot = robot
        self.terrain = None
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner regardless
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port: int = int(self.server.get_port())
        # no shadow maps and no environment map by default: with software WebGL (headless
        # browsers, remote desktops) prefiltering an environment map takes minutes
        self.server.scene.configure_default_lights(True, cast_shadow=False)
        self.server.scene.configure_environment_map(environment)
        if environment is None:
            self.server.scene.add_light_hemisphere(
                "/lights/sky",
                sky_color=(255, 255, 255),
                ground_color=(150, 140, 130),
                intensity=1.6,
            )
        self.host = host
        self._pin = pin
        self._visual = pin.buildGeomFromUrdf(
            robot.model, str(robot.urdf_path), pin.GeometryType.VISUAL
        )
        self._vdata = pin.GeometryData(self._visual)
        self._kin = robot.model.createData()
        self._focus = np.zeros(3)
        self._lock = threading.Lock()
        self._player: dict[str, Any] = {}
        self._playing = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._polygon: Any = None
        self._robot_nodes = self._add_robot()
        self.server.on_client_connect(self._aim)
        if terrain is not None:
            self.show_terrain(terrain)
        self.show_q(self._nominal_q())

    # ------------------------------------------------------------------ scene building
    def _nominal_q(self) -> np.ndarray:
        from athlete_opt.geometry import Pose2
        from athlete_opt.terrain import Terrain

        t = self.terrain
        if t is not None:
            x0, x1, y0, y1 = t.bounds
            try:  # at the origin if the map holds it, else at its centre
                xy = (0.0, 0.0) if t.contains((0.0, 0.0)) else ((x0 + x1) / 2, (y0 + y1) / 2)
                return self.robot.nominal_stance(Pose2(*xy, 0.0), t).q
            except InvalidInput:  # e.g. unknown ground there: stand on a flat patch instead
                pass
        return self.robot.nominal_stance(Pose2(0.0, 0.0, 0.0), Terrain.flat(size=(8.0, 8.0))).q

    def _add_robot(self) -> list[tuple[int, Any]]:
        import trimesh

        nodes = []
        model = self.robot.model
        for i, go in enumerate(self._visual.geometryObjects):
            g = go.geometry
            kind = type(g).__name__
            if kind == "Cylinder":
                mesh = trimesh.creation.cylinder(
                    radius=g.radius, height=2 * g.halfLength, sections=24
                )
            elif kind == "Box":
                mesh = trimesh.creation.box(extents=2 * np.asarray(g.halfSide))
            elif kind == "Sphere":
                mesh = trimesh.creation.icosphere(subdivisions=2, radius=g.radius)
            elif kind == "Capsule":
                mesh = trimesh.creation.capsule(height=2 * g.halfLength, radius=g.radius)
            else:
                continue  # meshes: the product's URDF has none
            joint = model.names[go.parentJoint]
            leg = next((k for k in range(6) if joint.startswith(f"leg{k}_")), None)
            color = CHASSIS_RGB if leg is None else LEG_RGB[leg]
            if "wheel" in go.name and leg is not None:
                color = tuple(int(0.55 * c) for c in LEG_RGB[leg])
            h = self.server.scene.add_mesh_simple(
                f"/robot/{go.name}", mesh.vertices, mesh.faces, color=color, flat_shading=False
            )
            nodes.append((i, h))
        return nodes

    def _aim(self, client: Any) -> None:
        """Point a new client's camera at the robot from behind-left and above."""
        f = self._focus
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(float(v) for v in f + np.array([-6.5, -7.5, 6.0]))
        client.camera.look_at = tuple(float(v) for v in f)

    def show_terrain(self, terrain: Any, max_vertices: int = 250_000) -> None:
        """Draw ``terrain`` as a hill-shaded mesh in its elevation colours (replaces the last)."""
        import trimesh

        verts, faces, colors = terrain_mesh(terrain, max_vertices)
        mesh = trimesh.Trimesh(verts, faces, vertex_colors=colors, process=False)
        self.server.scene.add_mesh_trimesh(
            "/terrain", mesh, receive_shadow=False, cast_shadow=False
        )
        self.terrain = terrain

    def show_q(self, q: Any) -> None:
        """Put the robot at configuration ``q`` (``(nq,)``, Pinocchio order, free-flyer first)."""
        pin = self._pin
        q = np.asarray(q, dtype=float).ravel()
        if q.shape != (self.robot.model.nq,):
            raise InvalidInput(f"q must have {self.robot.model.nq} entries, got {q.shape}")
        pin.forwardKinematics(self.robot.model, self._kin, q)
        pin.updateGeometryPlacements(self.robot.model, self._kin, self._visual, self._vdata)
        with self.server.atomic():
            for i, h in self._robot_nodes:
                m = self._vdata.oMg[i]
                x, y, z, w = pin.Quaternion(m.rotation).coeffs()
                h.position = tuple(float(v) for v in m.translation)
                h.wxyz = (float(w), float(x), float(y), float(z))
        self._focus = q[:3].copy()

    def _support(self, feet: np.ndarray, contacts: np.ndarray, com: np.ndarray) -> None:
        from athlete_opt.geometry import convex_hull

        feet = np.asarray(feet, dtype=float).reshape(6, 3)
        on = np.asarray(contacts, dtype=bool).ravel()
        com = np.asarray(com, dtype=float).ravel()
        ground = float(np.mean(feet[on, 2])) if on.any() else float(com[2]) - 1.0
        if on.sum() >= 3:
            hull = convex_hull(feet[on, :2])
            zs = np.array(
                [feet[on][np.argmin(np.linalg.norm(feet[on, :2] - v, axis=1)), 2] for v in hull]
            )
            pts = np.column_stack([hull, zs + 0.02])
            segs = np.stack([pts, np.roll(pts, -1, axis=0)], axis=1)
            self._polygon = self.server.scene.add_line_segments(
                "/support/polygon", segs, colors=SUPPORT_RGB, thickness=0.03
            )
        elif self._polygon is not None:  # fewer than three feet down: no polygon
            self._polygon.visible = False
        self.server.scene.add_icosphere(
            "/support/com", radius=0.09, color=COM_RGB, position=tuple(com)
        )
        drop = np.array([[com, [com[0], com[1], ground]]])
        self.server.scene.add_line_segments(
            "/support/com_drop", drop, colors=COM_RGB, thickness=0.015
        )

    def show_stance(self, stance: Any, support: bool = True) -> None:
        """Put the robot in ``stance``; with ``support``, its support polygon and CoM too.

        The support polygon (black) joins the feet in contact; the CoM is a magenta ball with
        a line down to the feet's mean height.
        """
        self.show_q(stance.q)
        if support:
            self._support(stance.feet, stance.contacts, stance.com)

    def _height(self, xy: np.ndarray, lift: float) -> np.ndarray:
        if self.terrain is None:
            return np.full(len(xy), lift)
        return np.nan_to_num(self.terrain.height_at(xy, outside="nan"), nan=0.0) + lift

    def show_route(
        self, xy: Any, name: str = "route", color: tuple[int, int, int] = ROUTE_RGB
    ) -> None:
        """Draw a route polyline ``(n, 2)`` [m] 0.3 m above the terrain."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if len(xy) < 2:
            return
        dense = [xy[:1]]
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / 0.5)))
            dense.append(a + (b - a) * np.linspace(0, 1, n + 1)[1:, None])
        p = np.vstack(dense)
        pts = np.column_stack([p, self._height(p, 0.3)])
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        self.server.scene.add_line_segments(f"/plan/{name}", segs, colors=color, thickness=0.12)

    def show_chassis_plan(self, plan: Any, name: str = "chassis_plan") -> None:
        """Draw chassis poses (a ``ChassisPlan`` or ``(x, y, yaw)`` poses) as headed ticks."""
        poses = getattr(plan, "poses", plan)
        p = np.array(
            [
                [
                    float(getattr(s, "x", s[0])),
                    float(getattr(s, "y", s[1])),
                    float(getattr(s, "yaw", s[2])),
                ]
                for s in poses
            ]
        )
        if not len(p):
            return
        z = self._height(p[:, :2], 0.5)
        base = np.column_stack([p[:, :2], z])
        tip = base + 0.6 * np.column_stack([np.cos(p[:, 2]), np.sin(p[:, 2]), np.zeros(len(p))])
        segs = [np.stack([base, tip], axis=1)]
        if len(p) > 1:
            segs.append(np.stack([base[:-1], base[1:]], axis=1))
        self.server.scene.add_line_segments(
            f"/plan/{name}", np.concatenate(segs), colors=PLAN_RGB, thickness=0.06
        )

    def show_regions(self, regions: Sequence[Any], name: str = "regions") -> None:
        """Outline acceptable-terrain regions (``footholds.Region``) on their fitted planes."""
        segs = []
        for r in regions:
            poly = np.asarray(r.polygon, dtype=float)
            if len(poly) < 3:
                continue
            z = poly @ np.asarray(r.plane[:2]) + r.plane[2] + 0.03
            pts = np.column_stack([poly, z])
            segs.append(np.stack([pts, np.roll(pts, -1, axis=0)], axis=1))
        if segs:
            self.server.scene.add_line_segments(
                f"/footholds/{name}", np.concatenate(segs), colors=REGION_RGB, thickness=0.02
            )

    def show_footholds(self, points: Any, legs: Sequence[int], name: str = "footholds") -> None:
        """Mark footholds ``(n, 3)`` [m] with balls in their legs' colours."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        for k, (p, leg) in enumerate(zip(pts, legs, strict=True)):
            self.server.scene.add_icosphere(
                f"/footholds/{name}/{k}", radius=0.1, color=LEG_RGB[int(leg) % 6], position=tuple(p)
            )

    def show_foothold(self, result: Any) -> None:
        """A :class:`~athlete_opt.footholds.FootholdResult`: its regions (X) and candidates."""
        self.show_regions(result.regions, name=f"leg{result.leg}_regions")
        cands = [c.position for c in result.candidates]
        if cands:
            self.show_footholds(
                np.array(cands), [result.leg] * len(cands), name=f"leg{result.leg}_candidates"
            )
        self.show_stance(result.stance)

    def show_plan(self, plan: Any, regions: bool = True) -> None:
        """A :class:`~athlete_opt.moves.MovePlan`: its stances on a slider, footholds, regions.

        The robot shows the start stance; a slider steps through the stance after each command
        (with its rationale); every foot a command moved is marked in its leg's colour, and with
        ``regions`` the acceptable regions around each new foothold are outlined (cyan).
        """
        stances = [plan.start, *plan.stances]
        feet, legs = [], []
        for a, b in zip(stances[:-1], stances[1:], strict=True):
            moved = np.linalg.norm(b.feet - a.feet, axis=1) > 0.05
            for leg in np.nonzero(moved & b.contacts)[0]:
                if not a.contacts[leg] or np.linalg.norm(b.feet[leg] - a.feet[leg]) > 0.05:
                    feet.append(b.feet[leg])
                    legs.append(int(leg))
        if feet:
            self.show_footholds(np.array(feet), legs, name="plan")
        if regions and feet:
            self._regions_around(np.array(feet), name="plan_regions")
        texts = ["start", *(c.describe() for c in plan.commands)]
        why = ["the stance the plan starts from", *plan.rationale]
        self._stance_list("plan", stances, texts, why)
        self.show_stance(stances[0])

    def _regions_around(self, feet: np.ndarray, name: str = "regions", radius: float = 0.8) -> None:
        """Outline the acceptable regions within ``radius`` [m] of each foothold."""
        if self.terrain is None:
            return
        from athlete_opt.footholds import acceptable_regions

        rmap = acceptable_regions(self.terrain)
        near: dict[int, Any] = {}
        for f in np.asarray(feet, dtype=float).reshape(-1, 3):
            for r in rmap.regions_near(f, radius):
                near[r.index] = r
        self.show_regions(list(near.values()), name=name)

    def _stance_list(self, name: str, stances: list[Any], texts: list[str], why: list[str]) -> None:
        gui = self.server.gui
        folder = gui.add_folder(f"{name}: {len(stances) - 1} commands")
        with folder:
            slider = gui.add_slider(
                "stance", min=0, max=max(len(stances) - 1, 1), step=1, initial_value=0
            )
            md = gui.add_markdown(f"**{texts[0]}** — {why[0]}")

        @slider.on_update
        def _(_event: Any) -> None:
            k = int(slider.value)
            k = min(max(k, 0), len(stances) - 1)
            self.show_stance(stances[k])
            md.content = f"**{k}. {texts[k]}** — {why[k]}"

    # ------------------------------------------------------------------ playback
    def play(
        self,
        data: Any,
        commands: Sequence[str] | None = None,
        rationale: Sequence[str] | None = None,
        speed: float = 4.0,
        start: bool = True,
    ) -> None:
        """A time slider over an execution's telemetry, a play button and the command list.

        Args:
            data: a ``Telemetry``, an ``ExecutionResult``, a list of results (the executed
                commands), or the ``telemetry`` dict of :class:`RunData`.
            commands: the commands' texts (default: from the results).
            rationale: why each command was chosen (shown when it is picked).
            speed: simulated seconds per second of playback.
            start: start playing now.

        Each call adds its own slider and command list to the panel.

        Raises:
            InvalidInput: ``data`` has no samples or ``speed`` <= 0.
        """
        tel, texts, status, t0s, t1s = _as_playback(data)
        if commands is not None:
            texts = [str(c) for c in commands]
        why = list(rationale or [])
        why = (why + [""] * len(texts))[: len(texts)]
        if not speed > 0:
            raise InvalidInput(f"speed must be > 0, got {speed}")
        t = np.asarray(tel["t"], dtype=float)
        if not len(t):
            raise InvalidInput("the telemetry has no samples")
        self._player = {"tel": tel, "t": t, "speed": float(speed)}
        gui = self.server.gui
        with gui.add_folder("execution"):
            slider = gui.add_slider(
                "time [s]",
                min=float(t[0]),
                max=float(max(t[-1], t[0] + 1e-3)),
                step=float(max((t[-1] - t[0]) / 2000.0, 1e-3)),
                initial_value=float(t[0]),
            )
            button = gui.add_button("pause" if start else "play")
            now = gui.add_markdown("")
        options = [f"{k + 1}: {s}" for k, s in enumerate(texts)] or ["(none)"]
        with gui.add_folder("commands"):
            pick = gui.add_dropdown("command", options=options, initial_value=options[0])
            why_md = gui.add_markdown("")
        self._player.update({"slider": slider, "button": button})

        def current(tv: float) -> int:
            return int(np.searchsorted(np.asarray(t0s), tv + 1e-9, side="right")) - 1 if t0s else -1

        @slider.on_update
        def _(_event: Any) -> None:
            k = min(int(np.searchsorted(t, float(slider.value))), len(t) - 1)
            self._show_sample(tel, k)
            c = current(float(t[k]))
            if 0 <= c < len(texts):
                now.content = (
                    f"t = {t[k]:.1f} s — **{c + 1}/{len(texts)}** {texts[c]} ({status[c]})"
                )

        @button.on_click
        def _(_event: Any) -> None:
            if self._playing.is_set():
                self._playing.clear()
                button.label = "play"
            else:
                if float(slider.value) >= float(t[-1]) - 1e-9:
                    slider.value = float(t[0])
                self._playing.set()
                button.label = "pause"

        @pick.on_update
        def _(_event: Any) -> None:
            if not texts:
                return
            c = options.index(pick.value)
            self._playing.clear()
            button.label = "play"
            slider.value = float(t1s[c]) if c < len(t1s) else float(t[-1])
            why_md.content = f"**{texts[c]}** ({status[c]})  \n{why[c] or '(no rationale logged)'}"

        self._show_sample(tel, 0)
        if start:
            self._playing.set()
        if self._thread is None:
            self._thread = threading.Thread(target=self._run_player, daemon=True)
            self._thread.start()

    def _show_sample(self, tel: dict[str, np.ndarray], k: int) -> None:
        with self._lock:
            self.show_q(tel["q"][k])
            if "feet" in tel and "contacts" in tel and "com" in tel:
                self._support(tel["feet"][k], tel["contacts"][k], tel["com"][k])

    def _run_player(self) -> None:
        dt = 0.1
        while not self._stop.is_set():
            if self._playing.wait(timeout=0.2) and self._player:
                p = self._player
                s = p["slider"]
                tv = float(s.value) + dt * p["speed"]
                if tv >= float(p["t"][-1]):
                    tv = float(p["t"][-1])
                    self._playing.clear()
                    p["button"].label = "play"
                s.value = tv
                time.sleep(dt)

    def show_run(self, run: RunData, play: bool = False) -> None:
        """Everything a run folder holds: terrain, routes, chassis goals, telemetry, commands.

        The routes are drawn in planning order, the earlier ones grey, the last green; the
        robot starts at the first telemetry sample (the run's start), and ``play`` starts the
        playback at once.
        """
        if run.terrain is not None and run.terrain is not self.terrain:
            self.show_terrain(run.terrain)
        for k, xy in enumerate(run.routes):
            last = k == len(run.routes) - 1
            self.show_route(xy, name=f"route_{k}", color=ROUTE_RGB if last else (200, 200, 200))
        if run.chassis_goals:
            self.show_chassis_plan(run.chassis_goals, name="chassis_goals")
        if run.telemetry is not None:
            feet, legs = run_footholds(run.telemetry)
            if len(feet):
                self.show_footholds(feet, legs, name="executed")
                self._regions_around(feet)
        if run.telemetry is not None:
            self.play(run.telemetry, run.commands, run.rationale, start=play)
            with self.server.gui.add_folder("run"):
                s = run.summary
                self.server.gui.add_markdown(
                    f"**{s.get('scenario', run.path.name)}**: {s.get('message', '')}  \n"
                    f"{len(run.commands)} commands, {s.get('simulated_time_s', '?')} s simulated"
                )

    def close(self) -> None:
        """Stop playback and the server."""
        self._stop.set()
        self._playing.clear()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _as_playback(
    data: Any,
) -> tuple[dict[str, np.ndarray], list[str], list[str], list[float], list[float]]:
    """Telemetry arrays and per-command texts, statuses and intervals from any telemetry form."""
    from athlete_opt.sim.state import ExecutionResult, Telemetry

    if isinstance(data, dict):
        n = len(data.get("describe", ()))
        return (
            data,
            [str(s) for s in data.get("describe", ())],
            [str(s) for s in data.get("status", ["?"] * n)],
            [float(v) for v in data.get("t_start", ())],
            [float(v) for v in data.get("t_end", ())],
        )
    if isinstance(data, Telemetry):
        data = [data]
    if isinstance(data, ExecutionResult):
        data = [data]
    if not (isinstance(data, Sequence) and data):
        raise InvalidInput(
            "play needs a Telemetry, ExecutionResult(s) or RunData.telemetry, got "
            f"{type(data).__name__}"
        )
    texts, status, t0s, t1s, logs = [], [], [], [], []
    for d in data:
        if isinstance(d, ExecutionResult):
            logs.append(d.telemetry)
            texts.append(d.command.describe() if d.command is not None else "HOLD")
            status.append(d.status.value)
            t0s.append(float(d.telemetry.t[0]))
            t1s.append(float(d.telemetry.t[-1]))
        elif isinstance(d, Telemetry):
            logs.append(d)
        else:
            raise InvalidInput(f"play: not a Telemetry or ExecutionResult: {type(d).__name__}")
    tel = Telemetry.concat(logs)
    arrays = {k: np.asarray(getattr(tel, k)) for k in ("t", "q", "feet", "contacts", "com")}
    return arrays, texts, status, t0s, t1s
