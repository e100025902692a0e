"""Tampering detection: does a results folder still hold what synth wrote, and agree with itself?

``synth check`` runs this before the independent re-check (:mod:`synth.io.recheck`). Every
comparison names the file and the field:

* the store's meta (task, its hash, the library's hash) against ``summary.json`` and against
  the module files as they are now;
* the survivor list of ``summary.json`` against the store's passed records;
* every file the run wrote against the sha256 the store holds for it;
* each survivor's JSON against its store record and against what it implies: ``q_start`` and
  ``q_goal`` are the path's ends, ``path.times`` the task's samples, ``path.q`` the cubic
  segments through ``path.waypoints`` at those times, the IK solutions the store's, each one
  within its joint limits and reaching its target (forward kinematics of the URDF by yourdfpy);
* each survivor's URDF joint limits and efforts against the library's modules.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from synth.exceptions import ResultsError, SynthError
from synth.io.folder import library_hash, sha256_file, task_hash
from synth.io.results import (
    DATABASE,
    SUMMARY,
    SURVIVOR_SHAPE,
    SURVIVORS,
    check_shape,
    read_file_hashes,
    read_json_file,
    read_meta,
    read_records,
    read_summary,
)
from synth.model.library import ModuleLibrary
from synth.model.targets import (
    describe_error,
    describe_tolerance,
    orientation_error,
    orientation_within,
)
from synth.physics.path import JointPath, sample_times

SAMPLE_TOLERANCE = 1e-9  # [rad | m]: JSON keeps doubles exactly; this allows reformatting


def differences(a: Any, b: Any, at: str = "") -> list[str]:
    """Dotted names where two JSON values differ (numbers compared to 1e-12 relative)."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        found = []
        for key in sorted(set(a) | set(b), key=str):
            name = f"{at}.{key}" if at else str(key)
            if key not in a or key not in b:
                found.append(name)
            else:
                found.extend(differences(a[key], b[key], name))
        return found
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [at]
        found = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found.extend(differences(x, y, f"{at}[{i}]"))
        return found
    if isinstance(a, bool) or isinstance(b, bool):
        return [] if a is b else [at]
    if isinstance(a, int | float) and isinstance(b, int | float):
        return [] if math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15) else [at]
    return [] if a == b else [at]


def verify_results(folder: Path | str) -> list[str]:
    """Every way a results folder differs from what synth wrote into it (empty: none).

    Raises:
        ResultsError: The folder, its summary or its store is missing or damaged.
    """
    folder = Path(folder)
    summary = read_summary(folder)
    meta = read_meta(folder)
    problems: list[str] = []
    db = DATABASE
    for key in ("task", "task_sha256", "library_sha256", "library_path"):
        if key not in meta:
            raise ResultsError(f"{folder / db}: meta.{key}: missing; not a store of this synth")
    if task_hash(meta["task"]) != meta["task_sha256"]:
        problems.append(f"{db}: meta.task: does not match the task hash stored beside it")
    for name in differences(summary["task"], meta["task"])[:5]:
        problems.append(f"{SUMMARY}: task.{name}: differs from the task in {db}")
    if summary["library"]["path"] != meta["library_path"]:
        problems.append(f"{SUMMARY}: library.path: differs from the library in {db}")
    problems += _library_problems(meta)
    library = _library(meta)

    records = {r.name: r for r in read_records(folder, passed=True)}
    listed = [str(n) for n in summary["survivors"]]
    if not summary["interrupted"]:
        missing = sorted(set(records) - set(listed))
        extra = sorted(set(listed) - set(records))
        if missing or extra:
            problems.append(
                f"{SUMMARY}: survivors: differs from {db} "
                f"(missing {missing[:3]}, not survivors there {extra[:3]})"
            )
    problems += _hash_problems(folder, read_file_hashes(folder), listed)
    task = meta["task"]
    for name in listed:
        if name in records:
            problems += _survivor_problems(folder, name, records[name].data, task, library)
    return problems


def _library(meta: Mapping[str, Any]) -> ModuleLibrary | None:
    from synth.model.library import load_library

    try:
        return load_library(meta["library_path"])
    except SynthError:
        return None  # reported by _library_problems


def _library_problems(meta: Mapping[str, Any]) -> list[str]:
    path = Path(meta["library_path"])
    from synth.model.library import module_files

    try:
        now = library_hash(module_files(path))
    except (OSError, SynthError) as e:
        return [f"library {path}: cannot be read to compare with the run's ({e})"]
    if now != meta["library_sha256"]:
        return [f"library {path}: module files changed since the run (their sha256 differs)"]
    return []


def _hash_problems(folder: Path, hashes: Mapping[str, str], survivors: Sequence[str]) -> list[str]:
    problems = []
    for relative, digest in sorted(hashes.items()):
        path = folder / relative
        if not path.is_file():
            problems.append(f"{relative}: missing (the run wrote it)")
        elif sha256_file(path) != digest:
            problems.append(f"{relative}: sha256 differs from the one in {DATABASE} (changed)")
    for name in survivors:
        for ext in ("urdf", "json"):
            relative = f"{SURVIVORS}/{name}.{ext}"
            if relative not in hashes:
                problems.append(f"{relative}: not written by the run ({DATABASE} has no hash)")
    return problems


def _survivor_problems(
    folder: Path,
    name: str,
    record: Mapping[str, Any],
    task: Mapping[str, Any],
    library: ModuleLibrary | None,
) -> list[str]:
    where = f"{SURVIVORS}/{name}.json"
    path = folder / where
    if not path.is_file():
        return []  # reported by the hash check
    document = read_json_file(path, "survivor file")
    if not isinstance(document, dict):
        return [f"{where}: not a JSON object"]
    try:
        check_shape(Path(where), document, SURVIVOR_SHAPE)
    except ResultsError as e:
        return [str(e)]
    problems = []
    try:
        problems += _path_problems(where, document, record, float(task["dt"]))
        problems += _ik_problems(folder, where, name, document, record, task, library)
    except (KeyError, TypeError, ValueError, IndexError) as e:
        problems.append(f"{where}: malformed ({type(e).__name__}: {e})")
    return problems


def _close(a: Any, b: Any) -> bool:
    try:
        x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return False
    return x.shape == y.shape and bool(np.all(np.abs(x - y) <= SAMPLE_TOLERANCE))


def _path_problems(
    where: str, document: Mapping[str, Any], record: Mapping[str, Any], dt: float
) -> list[str]:
    path = document["path"]
    waypoints = np.asarray(path["waypoints"], dtype=float)
    problems = []
    if not _close(waypoints, record["path_waypoints"]):
        problems.append(f"{where}: path.waypoints: differ from the store's record")
    times = sample_times(dt)
    if not _close(path["times"], times) or not math.isclose(float(path["dt"]), dt):
        problems.append(f"{where}: path.times: are not the task's samples at dt = {dt:g}")
    if not _close(path["q"], JointPath(waypoints).at(times)):
        problems.append(f"{where}: path.q: differs from the cubic path through path.waypoints")
    if not _close(document["q_start"], waypoints[0]):
        problems.append(f"{where}: q_start: is not the path's first waypoint")
    if not _close(document["q_goal"], waypoints[-1]):
        problems.append(f"{where}: q_goal: is not the path's last waypoint")
    return problems


def _ik_problems(
    folder: Path,
    where: str,
    name: str,
    document: Mapping[str, Any],
    record: Mapping[str, Any],
    task: Mapping[str, Any],
    library: ModuleLibrary | None,
) -> list[str]:
    from synth.io.recheck import UrdfKinematics, _rpy

    problems: list[str] = []
    solutions = document["ik_solutions"]
    urdf_path = folder / SURVIVORS / f"{name}.urdf"
    if not urdf_path.is_file():
        return problems
    kin = UrdfKinematics(urdf_path.read_text(encoding="utf-8"))
    problems += _limit_problems(f"{SURVIVORS}/{name}.urdf", kin, library, name)
    T_wb = np.eye(4)
    T_wb[:3, :3] = _rpy(task["base_rpy"])
    T_wb[:3, 3] = task["base_position"]
    joints = {j.name: j for j in kin.urdf.robot.joints}
    lower = np.array([joints[n].limit.lower for n in kin.actuated])
    upper = np.array([joints[n].limit.upper for n in kin.actuated])
    for label in ("start", "goal"):
        field = f"ik_solutions.{label}"
        if not _close(solutions[label], record.get(f"q_{label}", [])):
            problems.append(f"{where}: {field}: differs from the store's record")
        Q = np.asarray(solutions[label], dtype=float).reshape(-1, len(kin.actuated))
        if len(Q) == 0:
            problems.append(f"{where}: {field}: empty")
            continue
        if np.any(lower - 1e-9 > Q) or np.any(upper + 1e-9 < Q):
            problems.append(f"{where}: {field}: a solution leaves the URDF's joint limits")
        T = np.einsum("ij,mjk->mik", T_wb, kin.frames(Q)["tcp"])
        error = np.linalg.norm(
            T[:, :3, 3] - np.asarray(task[label]["position"], dtype=float), axis=1
        )
        worst = int(np.argmax(error))
        if error[worst] > float(task[label]["tolerance"]) * (1 + 1e-6):
            problems.append(
                f"{where}: {field}[{worst}]: misses the {label} by {error[worst]:.3g} m"
            )
        if task[label].get("rpy") is not None:  # the IK's orientation test
            tolerance = task[label]["orientation_tolerance"]
            tolerance = tuple(tolerance) if isinstance(tolerance, list) else float(tolerance)
            turn = orientation_error(_rpy(task[label]["rpy"]), T[:, :3, :3].transpose(1, 2, 0))
            off = np.flatnonzero(~orientation_within(turn, tolerance, slack=1e-6))
            if len(off):
                k = int(off[0])
                problems.append(
                    f"{where}: {field}[{k}]: turned {describe_error(turn[:, k], tolerance)} from "
                    f"the {label}'s orientation (tolerance {describe_tolerance(tolerance)})"
                )
    return problems


def _limit_problems(where: str, kin: Any, library: ModuleLibrary | None, name: str) -> list[str]:
    """The URDF's joint limits and efforts against the library's modules."""
    if library is None:
        return []
    problems = []
    for position, module in enumerate(name.split("-")):
        if module not in library:
            return [f"{where}: module {module!r} is not in the library"]
        for spec in library[module].joints:
            joint_name = f"m{position}_{module}_{spec.name}"
            joint = next((j for j in kin.urdf.robot.joints if j.name == joint_name), None)
            if joint is None or joint.limit is None:
                problems.append(f"{where}: joint {joint_name}: missing")
                continue
            for field in ("lower", "upper", "effort", "velocity"):
                ours, theirs = getattr(spec, field), getattr(joint.limit, field)
                if theirs is None or not math.isclose(ours, theirs, rel_tol=1e-12, abs_tol=1e-12):
                    problems.append(
                        f"{where}: joint {joint_name} <limit {field}>: {theirs} differs from "
                        f"the library's {ours:g}"
                    )
    return problems
