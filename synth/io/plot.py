"""Figures: a survivor's paths like the seed paper's Fig. 4, and the funnel of stage counts.

Needs matplotlib (``pip install 'synth[plot]'``). Figures are drawn off-screen (Agg) to PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import MissingExtraError, ResultsError
from synth.io.report import PLANNER_LABELS
from synth.io.results import SURVIVORS, read_summary, read_survivor
from synth.model.shapes import Shape, shape_from_dict


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise MissingExtraError("plots need matplotlib: pip install 'synth[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _robot(folder: Path, name: str, summary: dict[str, Any]) -> Any:
    from synth.model.composition import parse_composition
    from synth.model.library import load_library
    from synth.physics.robot import Robot

    library = load_library(summary["library"]["path"])
    urdf = (folder / SURVIVORS / f"{name}.urdf").read_text(encoding="utf-8")
    return Robot(urdf, parse_composition(name, library))


def _solid(ax: Any, shape: Shape) -> None:
    """An obstacle's surface: along each direction u of a sphere grid, the point where the ray
    from the centre leaves the solid (bisection on its distance; the solids are convex)."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    d = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1).reshape(-1, 3)
    low, high = np.zeros(len(d)), np.full(len(d), shape.bounding_radius)
    for _ in range(40):
        middle = (low + high) / 2
        inside = shape.local_distance(middle[:, None] * d) < 0.0
        low, high = np.where(inside, middle, low), np.where(inside, high, middle)
    surface = (high[:, None] * d) @ shape.rotation.T + np.asarray(shape.center)
    x, y, z = (surface[:, k].reshape(u.shape) for k in range(3))
    ax.plot_surface(x, y, z, color="grey", alpha=0.35, linewidth=0)


def _draw_robot(ax: Any, robot: Any, q: np.ndarray, T: np.ndarray, alpha: float) -> None:
    segments = robot.segments(q) @ T[:3, :3].T + T[:3, 3]
    for body, (a, b) in zip(robot.bodies, segments, strict=True):
        if body.kind in ("base", "link"):
            ax.plot(*np.stack([a, b]).T, color="tab:blue", linewidth=3, alpha=alpha)
        elif body.kind == "joint":
            mid = (a + b) / 2
            ax.scatter(*mid, color="tab:orange", s=18, alpha=alpha)
    tcp = T[:3, :3] @ robot.tcp_position(q) + T[:3, 3]
    ax.scatter(*tcp, color="tab:green", s=18, alpha=alpha)


def _equal_axes(
    ax: Any, trace: np.ndarray, robot: Any, Q: np.ndarray, T: np.ndarray, task: dict[str, Any]
) -> None:
    """The same scale on x, y and z, so that spheres look round."""
    points = [trace, T[:3, 3][None]]
    for q in Q[:: max(1, len(Q) // 5)]:
        points.append(robot.segments(q).reshape(-1, 3) @ T[:3, :3].T + T[:3, 3])
    for obstacle in task["obstacles"]:
        shape = shape_from_dict(obstacle)
        c, r = np.asarray(shape.center), shape.bounding_radius
        points.append(np.stack([c - r, c + r]))
    cloud = np.vstack(points)
    middle = (cloud.max(axis=0) + cloud.min(axis=0)) / 2
    half = float((cloud.max(axis=0) - cloud.min(axis=0)).max()) / 2
    ax.set_xlim(middle[0] - half, middle[0] + half)
    ax.set_ylim(middle[1] - half, middle[1] + half)
    ax.set_zlim(middle[2] - half, middle[2] + half)
    ax.set_box_aspect((1, 1, 1))


def plot_paths(folder: Path | str, name: str, output: Path | str) -> None:
    """Draw a survivor's path for each planner that found one (the Fig. 4 analogue): the TCP
    trace, the robot at a few times, the obstacles, start and goal, and the TS-RRT tree."""
    from synth.physics.path import JointPath

    plt = _pyplot()
    folder = Path(folder)
    summary = read_summary(folder)
    document = read_survivor(folder, name)
    task = summary["task"]
    robot = _robot(folder, name, summary)
    T = np.asarray(document["T_world_base"])
    planner = document.get("obstacles", {})
    solved_by = str(planner.get("solved_by", "proposed")) if planner else ""
    panels = [
        (
            PLANNER_LABELS.get(solved_by, solved_by) if planner else "obstacle-free path",
            document["path"]["waypoints"],
            None,
        )
    ]
    rrt = document.get("obstacles:rrt")
    if rrt and rrt.get("passed"):
        panels.append(("TS-RRT", rrt["waypoints"], rrt.get("tree")))
    figure = plt.figure(figsize=(6.5 * len(panels), 6.0))
    for index, (title, waypoints, tree) in enumerate(panels):
        ax = figure.add_subplot(1, len(panels), index + 1, projection="3d")
        path = JointPath(np.asarray(waypoints, dtype=float))
        _, Q = path.sample(task["dt"])
        trace = np.array([T[:3, :3] @ robot.tcp_position(q) + T[:3, 3] for q in Q])
        if tree:
            points = np.asarray(tree["points"])
            for parent, child in tree["edges"]:
                ax.plot(*points[[parent, child]].T, color="tab:blue", linewidth=0.6, alpha=0.6)
        ax.plot(*trace.T, color="tab:red", linewidth=2, label="TCP path")
        if index == 0 and planner.get("intermediate_points"):
            via = np.asarray(planner["intermediate_points"])
            ax.scatter(*via.T, color="tab:purple", marker="^", s=40, label="intermediate point")
        for k in np.linspace(0, len(Q) - 1, 5).astype(int):
            _draw_robot(ax, robot, Q[k], T, alpha=0.25 + 0.75 * k / max(1, len(Q) - 1))
        for obstacle in task["obstacles"]:
            _solid(ax, shape_from_dict(obstacle))
        ax.scatter(*task["start"]["position"], color="black", marker="o", s=30, label="start")
        ax.scatter(*task["goal"]["position"], color="black", marker="x", s=40, label="goal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        _equal_axes(ax, trace, robot, Q, T, task)
        ax.set_title(f"({'ab'[index]}) {title}")
        ax.legend(loc="upper left", fontsize=8)
    figure.suptitle(name, fontsize=10)
    figure.tight_layout()
    figure.savefig(output, dpi=110)
    plt.close(figure)


def plot_funnel(folder: Path | str, output: Path | str) -> None:
    """Bar chart of the compositions left after each stage (log scale), with the paper's."""
    plt = _pyplot()
    summary = read_summary(Path(folder))
    stages = summary["stages"]
    if not stages:
        raise ResultsError(f"{folder}: the run finished no stage")
    names = ["total", *[s["name"] for s in stages]]
    counts = [summary["total"], *[s["remaining"] for s in stages]]
    figure, ax = plt.subplots(figsize=(8, 4.5))
    x = np.arange(len(names))
    width = 0.4 if summary.get("paper") else 0.8
    bars = ax.bar(x - (width / 2 if summary.get("paper") else 0), counts, width, label="synth")
    ax.bar_label(bars, fontsize=8)
    if summary.get("paper"):
        paper = {s["name"]: s["remaining"] for s in summary["paper"]["stages"]}
        reference = [summary["paper"]["total"], *[paper.get(n, 0) for n in names[1:]]]
        ax.bar_label(ax.bar(x + width / 2, reference, width, label="seed paper"), fontsize=8)
        ax.legend()
    ax.set_yscale("log")
    ax.set_xticks(x, names, rotation=20)
    ax.set_ylabel("compositions left")
    ax.set_title(f"synthesis funnel: task {summary['task']['name']!r}")
    figure.tight_layout()
    figure.savefig(output, dpi=110)
    plt.close(figure)
