"""Census of the static stage's rejections on the paper's task: does any rejected composition
hold the payload at both targets after all?

Runs the funnel to the static stage, then, for EVERY static rejection, an exhaustive
load-aware search independent of the stage's own: from ``--starts`` uniform random
configurations per target, the Pinocchio IK (:func:`synth.physics.ik.solve_from`, not the stage's
batched screen) brings the TCP onto the target, then SLSQP
minimises the worst load ratio t = max_i |tau_i| / tau_max_i subject to the TCP on the target
and the joint limits. The torques come from Pinocchio's RNEA (``computeStaticTorque`` with the
payload as an external force on the TCP's joint), not from the stage's J^T F; a configuration
counts only when yourdfpy's FK (a second URDF consumer) puts the TCP within the tolerance.
The target the stage rejected is searched first; a composition is a miss when the search
finds a holding configuration at both targets.

    nice python scripts/static_census.py --starts 64 --workers 2
"""

from __future__ import annotations

import argparse
import io
import multiprocessing
import re
import time
import zlib
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import yourdfpy
from scipy.optimize import minimize
from scipy.stats import beta

from synth.funnel import Candidate, Context, KinematicsStage, ReachStage, StaticStage
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.targets import Target
from synth.model.task import Task
from synth.physics.ik import solve_from
from synth.physics.robot import Robot

TASK = Task.default()


@dataclass(frozen=True)
class TargetCensus:
    """The exhaustive search at one target: the least worst ratio found and its q."""

    ratio: float
    q: np.ndarray | None
    starts: int


def clopper_pearson_upper(k: int, n: int, level: float = 0.95) -> float:
    """Exact one-sided upper confidence bound of a binomial rate (k successes of n)."""
    return 1.0 if k >= n else float(beta.ppf(level, k + 1, n - k))


class Rnea:
    """Holding torques by Pinocchio's RNEA with the payload as an external force."""

    def __init__(self, robot: Robot, task: Task):
        self.model = robot.model.copy()
        self.data = self.model.createData()
        force, moment, gravity = task.load_base
        self.model.gravity.linear = np.zeros(3) if gravity is None else gravity
        self.force, self.moment = force, moment
        self.frame = robot.tcp_frame
        self.joint = self.model.frames[self.frame].parentJoint

    def __call__(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, q)
        p = self.data.oMf[self.frame].translation
        f = self.force
        p_x_f = np.array(
            [p[1] * f[2] - p[2] * f[1], p[2] * f[0] - p[0] * f[2], p[0] * f[1] - p[1] * f[0]]
        )
        world = pin.Force(f, self.moment + p_x_f)  # the payload's wrench about the origin
        fext = [pin.Force.Zero() for _ in range(self.model.njoints)]
        fext[self.joint] = self.data.oMi[self.joint].actInv(world)
        return pin.computeStaticTorque(self.model, self.data, q, fext).copy()


def search_target(robot: Robot, torques: Rnea, label: str, starts: int, seed: int) -> TargetCensus:
    """Least squares onto the target, then SLSQP on the worst ratio, from random starts;
    stops at the first configuration that holds the payload."""
    waypoint = TASK.start if label == "start" else TASK.goal
    p_target = TASK.target(waypoint).position
    settings = TASK.ik_settings(waypoint)
    effort, lower, upper, n = robot.effort, robot.lower, robot.upper, robot.nq
    rng = np.random.default_rng(
        [
            seed,
            zlib.crc32(f"{robot.composition.name if robot.composition else ''}/{label}".encode()),
        ]
    )
    best = TargetCensus(np.inf, None, 0)

    def tcp(q: np.ndarray) -> np.ndarray:
        return robot.tcp_position(np.clip(q, lower, upper))

    for k in range(starts):
        q0 = rng.uniform(lower, upper)
        fit, _, _, ok = solve_from(robot, Target(p_target), q0, settings)
        if not ok:
            continue
        x0 = np.concatenate([fit, [np.max(np.abs(torques(fit)) / effort)]])
        result = minimize(
            lambda x: x[n],
            x0,
            method="SLSQP",
            bounds=[*zip(lower, upper, strict=True), (0.0, None)],
            constraints=[
                {
                    "type": "eq",
                    "fun": lambda x: tcp(x[:n]) - p_target,
                    "jac": lambda x: np.hstack([robot.jacobian(x[:n])[:3], np.zeros((3, 1))]),
                },
                {
                    "type": "ineq",
                    "fun": lambda x: np.concatenate(
                        [x[n] - torques(x[:n]) / effort, x[n] + torques(x[:n]) / effort]
                    ),
                },
            ],
            options={"maxiter": 100, "ftol": 1e-10},
        )
        q = np.clip(result.x[:n], lower, upper)
        if np.linalg.norm(tcp(q) - p_target) > waypoint.tolerance:
            continue
        ratio = float(np.max(np.abs(torques(q)) / effort))
        if ratio < best.ratio:
            best = TargetCensus(ratio, q, k + 1)
        if ratio <= 1.0 + 1e-9:
            return TargetCensus(ratio, q, k + 1)
    return TargetCensus(best.ratio, best.q, starts)


def confirm(robot: Robot, label: str, q: np.ndarray) -> bool:
    """yourdfpy's FK puts the TCP on the target within its tolerance, q within the limits."""
    waypoint = TASK.start if label == "start" else TASK.goal
    urdf = yourdfpy.URDF.load(io.StringIO(robot.urdf), load_meshes=False)
    names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
    urdf.update_cfg(dict(zip(names, q, strict=True)))
    p = urdf.get_transform("tcp", urdf.base_link)[:3, 3]
    error = np.linalg.norm(p - TASK.target(waypoint).position)
    return bool(error <= waypoint.tolerance and robot.within_limits(q))


def census_one(job: tuple[str, str, int, int]) -> tuple[str, str, bool, dict[str, float], float]:
    """(name, rejected label, miss, least ratio per target searched, seconds)."""
    name, label, starts, seed = job
    started = time.perf_counter()
    robot = Robot.from_composition(Enumeration(load_library()).parse(name))
    torques = Rnea(robot, TASK)
    ratios: dict[str, float] = {}
    held = True
    for where in (label, "goal" if label == "start" else "start"):
        found = search_target(robot, torques, where, starts, seed)
        ratios[where] = found.ratio
        if found.q is None or found.ratio > 1.0 + 1e-9 or not confirm(robot, where, found.q):
            held = False
            break
    return name, label, held, ratios, time.perf_counter() - started


def static_rejections(task: Task) -> tuple[list[tuple[str, str]], int, float]:
    """([(name, rejected label)], candidates the static stage saw, its seconds)."""
    enumeration = Enumeration(load_library(), task.min_dof, task.max_dof)
    context = Context()
    reached = [
        v.candidate
        for v in ReachStage().evaluate([Candidate(c) for c in enumeration], task, context)
        if v.passed
    ]
    kept = []
    for i in range(0, len(reached), 1024):
        verdicts = KinematicsStage().evaluate(reached[i : i + 1024], task, context)
        kept += [v.candidate for v in verdicts if v.passed]
    started = time.perf_counter()
    static = []
    for i in range(0, len(kept), StaticStage.chunk):
        static += StaticStage().evaluate(kept[i : i + StaticStage.chunk], task, context)
    seconds = time.perf_counter() - started
    out = []
    for v in static:
        if not v.passed:
            match = re.search(r"at the (start|goal)", v.reason)
            assert match, v.reason
            out.append((v.candidate.name, match.group(1)))
    return out, len(kept), seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--starts", type=int, default=64, help="random starts per target")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--limit", type=int, default=0, help="first N rejections only (0: all)")
    parser.add_argument("--reverse", action="store_true", help="last rejection first")
    parser.add_argument("--skip", type=int, default=0, help="skip the first N rejections")
    parser.add_argument("--tsv", type=str, default="", help="write one line per composition")
    args = parser.parse_args()
    rejected, seen, seconds = static_rejections(TASK)
    print(f"static stage: {seen} candidates, {len(rejected)} rejected, {seconds:.1f} s", flush=True)
    if args.reverse:
        rejected = rejected[::-1]
    rejected = rejected[args.skip :]
    if args.limit:
        rejected = rejected[: args.limit]
    jobs = [(name, label, args.starts, args.seed) for name, label in rejected]
    started = time.perf_counter()
    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        results = []
        for result in pool.imap(census_one, jobs, chunksize=2):
            results.append(result)
            if args.tsv:
                with open(args.tsv, "a", encoding="utf-8") as out:
                    name, label, miss, ratios, seconds = result
                    out.write(f"{name}\t{label}\t{int(miss)}\t{ratios}\t{seconds:.1f}\n")
            if len(results) % 50 == 0:
                holding = sum(r[2] for r in results)
                elapsed = time.perf_counter() - started
                print(
                    f"  {len(results)} of {len(jobs)} done, {holding} hold, {elapsed:.0f} s",
                    flush=True,
                )
    results.sort()
    misses = [r for r in results if r[2]]
    rejected_ratio = np.array([r[3][r[1]] for r in results])
    print(
        f"census: {len(results)} rejections, up to {args.starts} starts per target, "
        f"{time.perf_counter() - started:.0f} s on {args.workers} workers"
    )
    print(
        f"holds the payload at both targets: {len(misses)} of {len(results)} "
        f"(95 % upper bound {100 * clopper_pearson_upper(len(misses), len(results)):.2f} %)"
    )
    finite = rejected_ratio[np.isfinite(rejected_ratio)]
    print(
        "least worst ratio found at the rejected target: "
        f"min {finite.min():.4f}, median {np.median(finite):.4f}; "
        f"{np.sum(~np.isfinite(rejected_ratio))} targets not reached by the search"
    )
    for name, label, _, ratios, _ in misses:
        print(f"  missed: {name} (rejected at the {label}; ratios {ratios})")
    for name, label, _, ratios, _ in sorted(results, key=lambda r: r[3][r[1]])[:5]:
        print(f"  closest: {name} at the {label}: {ratios[label]:.4f}")


if __name__ == "__main__":
    main()
