"""``synth view``: an interactive 3D view of a results folder in the browser, served by viser.

The task's obstacles, floor (when the task has one), start and goal (frames where oriented);
a composition loaded from its URDF (``viser.extras.ViserUrdf`` with yourdfpy) moving along
its path with play/pause and a time slider; the TCP trace of each planner's path; the
closest pair at the current time (a line between the closest points, labelled with the
distance); and for a rejected composition the configuration that shows why, with the
bodies at fault in red and the reason as text.

Needs viser (``pip install 'synth[view]'``). The server binds to 127.0.0.1 unless told
otherwise: the page controls a process on this machine.
"""

from __future__ import annotations

import io
import threading
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import MissingExtraError, ResultsError
from synth.io.results import read_record, read_summary, read_survivor
from synth.io.scene import (
    Failure,
    Motion,
    RobotScene,
    World,
    failure,
    planner_title,
    ranked_survivors,
    stored_paths,
)
from synth.model.shapes import Box, Capsule, Shape, Sphere

COLORS: Mapping[str, tuple[int, int, int]] = {
    "obstacle": (150, 150, 160),
    "hit": (220, 30, 30),
    "start": (30, 30, 30),
    "goal": (30, 150, 60),
    "clearance": (220, 30, 30),
    "obstacles": (214, 39, 40),
    "obstacles:rrt": (31, 119, 180),
    "path": (148, 103, 189),
}
PLAYBACK_SECONDS = 4.0
"""Wall time [s] of one pass along a path at normal speed."""


def _viser() -> Any:
    try:
        import viser
    except ImportError:
        raise MissingExtraError("synth view needs viser: pip install 'synth[view]'") from None
    return viser


def _draw_obstacle(scene: Any, path: str, shape: Shape) -> list[Any]:
    """An obstacle's solid as viser primitives (a capsule: a cylinder and two spheres)."""
    style: dict[str, Any] = {"color": COLORS["obstacle"], "opacity": 0.55}
    centre, R = np.asarray(shape.center, dtype=float), shape.rotation
    if isinstance(shape, Sphere):
        return [scene.add_icosphere(path, radius=shape.radius, position=tuple(centre), **style)]
    if isinstance(shape, Box):
        box = scene.add_box(
            path, dimensions=shape.size, position=tuple(centre), wxyz=_wxyz(R), **style
        )
        return [box]
    handles = [
        scene.add_cylinder(
            path,
            radius=shape.radius,
            height=shape.length,
            position=tuple(centre),
            wxyz=_wxyz(R),
            **style,
        )
    ]
    if isinstance(shape, Capsule):
        for j, sign in enumerate((-1.0, 1.0)):
            end = centre + sign * shape.length / 2 * R[:, 2]
            handles.append(
                scene.add_icosphere(
                    f"{path}/end{j}", radius=shape.radius, position=tuple(end), **style
                )
            )
    return handles


def _wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix as a unit quaternion (w, x, y, z) (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = (s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4)
    w, x, y, z = (float(v) for v in q)
    return w, x, y, z


def _segment_pose(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, tuple[float, ...], float]:
    """(centre, wxyz, length) of a z-axis cylinder from a to b."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    w = 1.0 + z[2]
    if w < 1e-9:  # pointing down: half a turn about x
        return (a + b) / 2, (0.0, 1.0, 0.0, 0.0), length
    q = np.array([w, -z[1], z[0], 0.0])
    q /= np.linalg.norm(q)
    return (a + b) / 2, tuple(float(v) for v in q), length


class Viewer:
    """The viser server and its scene for one results folder.

    Attributes:
        server: The ``viser.ViserServer``.
        folder: The results folder.
        names: The compositions offered in the drop-down (survivors best first, and the
            composition asked for when it was rejected).
    """

    def __init__(
        self,
        folder: Path | str,
        name: str | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
    ):
        viser = _viser()
        self.folder = Path(folder)
        self.summary = read_summary(self.folder)
        self.world = World.of(self.summary)
        self.names = [row["name"] for row in ranked_survivors(self.summary)]
        if name is not None and name not in self.names:
            self.names.insert(0, name)
        if not self.names:
            raise ResultsError(f"{folder}: the run has no survivors; give a composition's name")
        self.server = viser.ViserServer(host=host, port=port, label="synth", verbose=False)
        self._lock = threading.Lock()
        self._playing = False
        self._motions: dict[str, Motion] = {}
        self._scene: RobotScene | None = None
        self._urdf: Any = None
        self._draw_world()
        self._build_gui(name or self.names[0])
        self.show(name or self.names[0])
        self._player = threading.Thread(target=self._play_loop, daemon=True)
        self._player.start()

    # ------------------------------------------------------------------ static scene

    def _draw_world(self) -> None:
        scene, world = self.server.scene, self.world
        scene.set_up_direction("+z")
        # No shadows: software WebGL (a machine without a GPU) draws a frame faster. The
        # environment map stays: the URDF's materials are lit by it.
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        lower, upper = world.extent()
        size = float(max(2.0, 2 * np.ceil(np.abs(np.concatenate([lower, upper])).max() + 0.5)))
        if world.floor is not None:
            scene.add_grid(
                "/world/floor",
                width=size,
                height=size,
                position=(0.0, 0.0, world.floor.height),
                plane_color=(225, 225, 215),
                plane_opacity=0.8,
            )
        else:  # a reference grid in the xy plane of the world, not a floor
            scene.add_grid("/world/grid", width=size, height=size, cell_size=0.25, section_size=1.0)
        self._obstacles = [
            _draw_obstacle(scene, f"/world/obstacles/{i}", o) for i, o in enumerate(world.obstacles)
        ]
        for i, o in enumerate(world.obstacles):
            scene.add_label(
                f"/world/obstacles/{i}/label",
                o.name,
                position=(o.center[0], o.center[1], o.center[2] + o.bounding_radius),
            )
        for target in world.targets:
            color = COLORS[target.name]
            scene.add_icosphere(
                f"/world/targets/{target.name}",
                radius=0.03,
                color=color,
                position=tuple(target.position),
            )
            scene.add_label(
                f"/world/targets/{target.name}/label", target.name, position=(0.0, 0.0, 0.05)
            )
            if target.rotation is not None:
                scene.add_frame(
                    f"/world/targets/{target.name}/frame",
                    axes_length=0.2,
                    axes_radius=0.008,
                    wxyz=_wxyz(target.rotation),
                )
        centre = (lower + upper) / 2
        reach = float(np.linalg.norm(upper - lower))
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.position = tuple(centre + reach * np.array([0.75, -0.95, 0.7]))
        T = world.T_world_base
        scene.add_frame("/robot", show_axes=False, position=tuple(T[:3, 3]), wxyz=_wxyz(T[:3, :3]))

    # ------------------------------------------------------------------ GUI

    def _build_gui(self, first: str) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large")
        self._composition = gui.add_dropdown("composition", self.names, initial_value=first)
        self._planner = gui.add_dropdown("path", ["-"], initial_value="-")
        self._play = gui.add_button("play", icon=None)
        self._time = gui.add_slider("time t", min=0.0, max=1.0, step=0.004, initial_value=0.0)
        self._speed = gui.add_slider("speed", min=0.25, max=4.0, step=0.25, initial_value=1.0)
        self._info = gui.add_markdown("")
        self._composition.on_update(lambda _: self.show(self._composition.value))
        self._planner.on_update(lambda _: self._select_path(self._planner.value))
        self._time.on_update(lambda _: self._at(self._time.value))
        self._play.on_click(lambda _: self._toggle())

    def _toggle(self) -> None:
        self._playing = not self._playing
        self._play.label = "pause" if self._playing else "play"

    def _play_loop(self) -> None:
        step = 1.0 / 30.0
        while True:
            time.sleep(step)
            if not self._playing or self._current is None:
                continue
            t = self._time.value + step * self._speed.value / PLAYBACK_SECONDS
            self._time.value = 0.0 if t > 1.0 + 1e-9 else min(t, 1.0)

    # ------------------------------------------------------------------ a composition

    @property
    def _current(self) -> Motion | None:
        return self._motions.get(self._planner.value)

    def show(self, name: str) -> None:
        """Load a composition: a survivor with its paths, or a rejected one at its failure."""
        _viser()
        import yourdfpy
        from viser.extras import ViserUrdf

        with self._lock:
            scene = RobotScene(self.folder, name, summary=self.summary)
            self._scene = scene
            if self._urdf is not None:
                with warnings.catch_warnings():  # ViserUrdf removes children twice
                    warnings.simplefilter("ignore", UserWarning)
                    self._urdf.remove()
            self._clear_overlays()
            urdf = yourdfpy.URDF.load(io.StringIO(scene.urdf), load_meshes=False)
            self._urdf = ViserUrdf(self.server, urdf, root_node_name="/robot/model")
            self._motions = {}
            if name in self.summary.get("survivors", []):
                document = read_survivor(self.folder, name)
                for key, waypoints in stored_paths(document).items():
                    self._motions[planner_title(key)] = scene.motion(waypoints, key)
                self._draw_traces()
                keys = list(self._motions)
                self._planner.options = keys
                self._planner.value = keys[0]
                self._planner.disabled = len(keys) < 2
                self._select_path(keys[0])
            else:
                self._planner.options = ["-"]
                self._planner.value = "-"
                self._show_failure(scene, name)

    def _clear_overlays(self) -> None:
        for handle in getattr(self, "_overlays", []):
            handle.remove()
        self._overlays: list[Any] = []
        for handles in self._obstacles:
            for handle in handles:
                handle.color = COLORS["obstacle"]

    def _draw_traces(self) -> None:
        for motion in self._motions.values():
            points = np.stack([motion.tcp[:-1], motion.tcp[1:]], axis=1)
            self._overlays.append(
                self.server.scene.add_line_segments(
                    f"/traces/{motion.planner.replace(':', '_')}",
                    points,
                    COLORS.get(motion.planner, (90, 90, 90)),
                    thickness=3.0,
                    thickness_units="screen",
                )
            )

    def _select_path(self, key: str) -> None:
        if key not in self._motions:
            return
        self._at(self._time.value)

    def _at(self, t: float) -> None:
        """Pose the robot at normalised time t of the selected path, with its closest pair."""
        motion, scene = self._current, self._scene
        if motion is None or scene is None:
            return
        k = int(np.clip(np.searchsorted(motion.times, t - 1e-9), 0, len(motion.times) - 1))
        self._urdf.update_cfg(motion.q[k])
        self._draw_clearance(
            scene, motion.closest[k], float(motion.clearance[k]), int(motion.pair[k])
        )
        title = planner_title(motion.planner)
        lowest = int(np.argmin(motion.clearance))
        pair = scene.pair_label(int(motion.pair[k]))
        self._info.content = (
            f"**{motion.name}**, {title}\n\n"
            f"t = {motion.times[k]:.3f}: closest pair {' / '.join(pair)}"
            f", **{motion.clearance[k]:.3f} m** (closest self pair "
            f"{motion.self_clearance[k]:.3f} m)\n\n"
            f"smallest clearance along the path: {motion.clearance[lowest]:.3f} m "
            f"at t = {motion.times[lowest]:.3f}"
        )

    def _draw_clearance(self, scene: RobotScene, points: np.ndarray, d: float, pair: int) -> None:
        if pair < 0:
            return
        self.server.scene.add_line_segments(
            "/clearance/line",
            points[None],
            COLORS["clearance"],
            thickness=4.0,
            thickness_units="screen",
        )
        self.server.scene.add_label(
            "/clearance/label",
            f"{d:.3f} m",
            position=tuple((points[0] + points[1]) / 2),
            anchor="bottom-center",
        )

    def _show_failure(self, scene: RobotScene, name: str) -> None:
        record = read_record(self.folder, name)
        if record is None:
            raise ResultsError(f"{name!r} is not a composition of the run in {self.folder}")
        found: Failure = failure(scene, record)
        self._urdf.update_cfg(found.q)
        segments = scene.segments(found.q)
        for i in found.highlight:
            body = scene.bodies[i]
            a, b = segments[i]
            for j, p in enumerate((a, b) if body.shape == "capsule" else (a,)):
                self._overlays.append(
                    self.server.scene.add_icosphere(
                        f"/highlight/{i}/end{j}",
                        radius=body.radius * 1.02,
                        color=COLORS["hit"],
                        position=tuple(p),
                    )
                )
            if body.shape == "capsule":
                centre, wxyz, length = _segment_pose(a, b)
                self._overlays.append(
                    self.server.scene.add_cylinder(
                        f"/highlight/{i}/axis",
                        radius=body.radius * 1.02,
                        height=length,
                        color=COLORS["hit"],
                        position=tuple(centre),
                        wxyz=wxyz,
                    )
                )
        if found.obstacle is not None and found.obstacle < len(self._obstacles):  # not the floor
            for handle in self._obstacles[found.obstacle]:
                handle.color = COLORS["hit"]
        d, closest, pair = scene.closest_pairs(found.q[None])
        self._draw_clearance(scene, closest[0], float(d[0]), int(pair[0]))
        at_fault = ", ".join(scene.bodies[i].label for i in found.highlight) or "none"
        self._info.content = (
            f"**{name}**: rejected at stage **{found.stage}**\n\n{found.reason}\n\n"
            f"shown: {found.what}; in red: {at_fault}"
        )


def serve(
    folder: Path | str, name: str | None = None, *, host: str = "127.0.0.1", port: int = 8080
) -> Viewer:
    """Start the viewer's server (it runs in background threads) and return it."""
    return Viewer(folder, name, host=host, port=port)
