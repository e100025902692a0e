"""Shared helpers for the tests: the shipped library, small libraries and tasks, random data."""

from __future__ import annotations

import io
import math
import shutil
from pathlib import Path

import numpy as np
import yourdfpy

from synth.model.composition import Composition, Enumeration
from synth.model.library import ModuleLibrary, load_library, shipped_libraries_root
from synth.model.task import Task

PAPER = shipped_libraries_root() / "paper"

SMALL_TASK = """
name = "small"
seed = 3
[start]
position = [1.2, 0.3, 1.0]
[goal]
position = [-0.6, 1.0, 0.6]
[payload]
force = [0.0, 0.0, -80.0]
[[obstacles]]
name = "ball"
center = [0.3, 0.8, 1.0]
radius = 0.2
[dof]
min = 2
max = 4
[planner]
method = "both"
rrt_max_nodes = 150
rrt_max_samples = 600
budget = 2000
"""


def paper_library() -> ModuleLibrary:
    return load_library()


def small_library(
    folder: Path, modules: tuple[str, ...] = ("B", "J1", "J2", "L1", "L3", "EE1")
) -> ModuleLibrary:
    """A copy of some shipped modules in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in modules:
        shutil.copy(PAPER / f"{name}.xml", folder / f"{name}.xml")
    return load_library(folder)


def small_task(**replace_text: str) -> Task:
    text = SMALL_TASK
    for old, new in replace_text.items():
        text = text.replace(old, new)
    return Task.from_toml(text, source="<small>")


def random_compositions(
    library: ModuleLibrary, count: int, seed: int, min_dof: int = 2, max_dof: int = 6
) -> list[Composition]:
    enumeration = Enumeration(library, min_dof, max_dof)
    rng = np.random.default_rng(seed)
    return [enumeration.at(int(k)) for k in rng.integers(1, len(enumeration) + 1, size=count)]


def random_q(lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(lower, upper)


def yourdfpy_tcp(urdf_text: str, joint_names: list[str], q: np.ndarray) -> np.ndarray:
    """T_base_tcp from yourdfpy's own FK."""
    robot = yourdfpy.URDF.load(io.StringIO(urdf_text), load_meshes=False)
    robot.update_cfg(dict(zip(joint_names, q, strict=True)))
    return robot.get_transform("tcp", robot.base_link)


def write_module(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.xml"
    path.write_text(text, encoding="utf-8")
    return path


def without_seconds(value):
    """A record's data without its wall times (``seconds``), which differ run to run."""
    if isinstance(value, dict):
        return {k: without_seconds(v) for k, v in value.items() if k != "seconds"}
    if isinstance(value, list):
        return [without_seconds(v) for v in value]
    return value


def numpy_trig_is_libm() -> bool:
    """numpy's float64 sin, cos and arcsin give libm's values (``math``'s, which the compiled
    kernels call) on this CPU; where numpy takes vectorised versions (e.g. SVML with
    AVX-512) they can differ in the last bits, and a numpy reference is not the kernels'
    bit for bit."""
    x = np.random.default_rng(0).uniform(-10.0, 10.0, 20_000)
    return (
        np.sin(x).tolist() == list(map(math.sin, x.tolist()))
        and np.cos(x).tolist() == list(map(math.cos, x.tolist()))
        and np.arcsin(x / 10).tolist() == list(map(math.asin, (x / 10).tolist()))
    )


LIBM_ONLY = "numpy's sin/cos/arcsin are not libm's on this CPU: no bit-for-bit numpy reference"
