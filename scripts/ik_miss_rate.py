"""Measure the IK's misses on a built-in task (the paper's by default; ``--task pick-place``
has an oriented goal): how many compositions rejected as unreachable (kinematics) or as
overloaded (static) does a far more exhaustive search accept?

``--reason orientation`` retries only the kinematics rejections whose reason names the
orientation (the position was screened and reached, no solution met the orientation);
``--orientation-tolerance 0.001,0.001,3.15`` runs the task with its oriented waypoints'
tolerance replaced (here: the TCP's z axis held within 1 mrad, free about it).

Takes seeded samples of the compositions each stage rejects and runs the Pinocchio solver
(the other IK implementation) on each from many more seeds (default 256 per target, against
the screen's 8). A kinematics miss reaches both targets; a static miss has, at both
targets, a solution whose torques hold the payload.

``--solver scipy`` retries the kinematics rejections with a different algorithm instead:
scipy's bounded trust-region least squares (``least_squares``, method ``trf``, the joint
limits as bounds, finite-difference Jacobians) on the position error and, at an oriented
target, the goal-frame rotation vector's components that the tolerance bounds (scipy's
``Rotation``), accepted by Pinocchio's check (``ik.verify``, the same test as the stage's).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation
from scipy.stats import beta

from synth.funnel import Candidate, Context, KinematicsStage, ReachStage, StaticStage
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.targets import FREE, IKSettings, Target, per_axis
from synth.model.task import Task, Waypoint
from synth.physics.ik import draw_seeds, solve, verify
from synth.physics.robot import Robot
from synth.physics.torques import Load, holds_payload


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sample", type=int, default=300, help="rejected compositions to retry")
    parser.add_argument("--seeds", type=int, default=256, help="seeds per target in the retry")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--task", default="paper", help="a built-in task (synth task --list)")
    parser.add_argument("--reason", default="", help="retry only rejections whose reason has this")
    parser.add_argument(
        "--static-sample", type=int, default=100, help="static rejections to retry (0: none)"
    )
    parser.add_argument(
        "--solver",
        choices=("pinocchio", "scipy"),
        default="pinocchio",
        help="the kinematics retry's solver: synth's Pinocchio IK or scipy's least squares",
    )
    parser.add_argument(
        "--orientation-tolerance",
        default="",
        help="override the oriented waypoints' tolerance: an angle or x,y,z [rad], e.g. "
        "0.001,0.001,3.15 (the TCP's z axis held, free about it)",
    )
    args = parser.parse_args()
    task = _with_tolerance(Task.built_in(args.task), args.orientation_tolerance)
    enumeration = Enumeration(load_library(), task.min_dof, task.max_dof)
    candidates = [Candidate(c) for c in enumeration]
    context = Context()
    reached = [v.candidate for v in ReachStage().evaluate(candidates, task, context) if v.passed]
    started = time.perf_counter()
    verdicts = []
    for i in range(0, len(reached), 1024):
        verdicts += KinematicsStage().evaluate(reached[i : i + 1024], task, context)
    screen = time.perf_counter() - started
    rejected = [
        v.candidate.composition for v in verdicts if not v.passed and args.reason in v.reason
    ]
    rng = np.random.default_rng(args.seed)
    count = min(args.sample, len(rejected))
    sample = [rejected[i] for i in sorted(rng.choice(len(rejected), count, replace=False))]
    settings = task.ik
    misses = []
    started = time.perf_counter()
    for composition in sample:
        robot = Robot.from_composition(composition)
        found = True
        for waypoint in task.waypoints:
            seeds = draw_seeds(robot.lower, robot.upper, args.seeds, rng)
            target, settings = task.target(waypoint), task.ik_settings(waypoint)
            if args.solver == "scipy":
                hit = _least_squares(robot, target, settings, seeds)
            else:
                hit = bool(solve(robot, target, settings, seeds=seeds, max_solutions=1))
            if not hit:
                found = False
                break
        if found:
            misses.append(composition.name)
    retry = time.perf_counter() - started
    rate = len(misses) / len(sample)
    print(
        f"screen: {len(reached)} compositions, {len(rejected)} rejected as unreachable"
        + (f" (reason with {args.reason!r})" if args.reason else "")
        + ", "
        f"{screen:.1f} s ({settings.seeds} seeds per target)"
    )
    print(
        f"exhaustive retry ({args.solver}): {len(sample)} of them, {args.seeds} seeds per "
        f"target, {retry:.1f} s"
    )
    print(
        f"misses: {len(misses)} of {len(sample)} = {100 * rate:.2f} % "
        f"(95 % upper bound {100 * _upper(len(misses), len(sample)):.2f} %)"
    )
    for name in misses:
        print(f"  missed: {name}")
    if args.static_sample:
        kept = [v.candidate for v in verdicts if v.passed]
        static = StaticStage().evaluate(kept, task, context)
        overloaded = [v.candidate.composition for v in static if not v.passed]
        count = min(args.static_sample, len(overloaded))
        picks = sorted(rng.choice(len(overloaded), count, replace=False))
        held = []
        started = time.perf_counter()
        for composition in (overloaded[i] for i in picks):
            robot = Robot.from_composition(composition)
            both = True
            for waypoint in task.waypoints:
                seeds = draw_seeds(robot.lower, robot.upper, args.seeds, rng)
                solutions = solve(
                    robot,
                    task.target(waypoint),
                    task.ik_settings(waypoint),
                    seeds=seeds,
                    max_solutions=args.seeds,
                )
                if not any(holds_payload(robot, Load.of(task), q) for q in solutions):
                    both = False
                    break
            if both:
                held.append(composition.name)
        print(
            f"static: {len(overloaded)} rejected as overloaded; retried {count} with up to "
            f"{args.seeds} solutions per target, {time.perf_counter() - started:.1f} s"
        )
        print(
            f"static misses: {len(held)} of {count} = {100 * len(held) / max(1, count):.2f} % "
            f"(95 % upper bound {100 * _upper(len(held), max(1, count)):.2f} %)"
        )
        for name in held:
            print(f"  missed: {name}")


def _with_tolerance(task: Task, text: str) -> Task:
    """The task with its oriented waypoints' orientation tolerance replaced (unchanged for '')."""
    if not text:
        return task
    values = [float(v) for v in text.split(",")]
    tolerance = values[0] if len(values) == 1 else (values[0], values[1], values[2])

    def change(waypoint: Waypoint) -> Waypoint:
        if waypoint.rpy is None:
            return waypoint
        return replace(waypoint, orientation_tolerance=tolerance)

    return replace(task, start=change(task.start), goal=change(task.goal))


def _least_squares(robot: Robot, target: Target, settings: IKSettings, seeds: np.ndarray) -> bool:
    """True when scipy's bounded least squares from one of the seeds ends on the target
    (Pinocchio's check). The residual: the position error [m] and, for an oriented target,
    the components of the rotation vector of R_goal^T R_tcp (scipy's) that the tolerance
    bounds (all three for an angle, the non-free ones per axis)."""
    tol = settings.orientation_tolerance
    bounded = np.asarray(tol, dtype=float) < FREE if per_axis(tol) else np.ones(3, dtype=bool)
    goal = None if target.rotation is None else Rotation.from_matrix(target.rotation)

    def residual(q: np.ndarray) -> np.ndarray:
        T = robot.tcp_pose(q)
        e = T[:3, 3] - target.position
        if goal is None:
            return e
        turn = (goal.inv() * Rotation.from_matrix(T[:3, :3])).as_rotvec()
        return np.concatenate([e, turn[bounded]])

    span = robot.upper - robot.lower
    lower, upper = robot.lower, robot.upper + 1e-12 * np.maximum(span, 1.0)
    for q0 in seeds:
        fit = least_squares(
            residual,
            np.clip(q0, lower, upper),
            bounds=(lower, upper),
            method="trf",
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=200,
        )
        if verify(robot, target, np.clip(fit.x, robot.lower, robot.upper), settings)[0]:
            return True
    return False


def _upper(k: int, n: int, level: float = 0.95) -> float:
    """Exact (Clopper-Pearson) one-sided upper confidence bound of a binomial rate: the p at
    which k or fewer successes in n trials have probability 1 - level."""
    return 1.0 if k >= n else float(beta.ppf(level, k + 1, n - k))


if __name__ == "__main__":
    main()
