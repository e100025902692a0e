"""Measure the IK's misses on a built-in task (the paper's by default; ``--task pick-place``
has an oriented goal): how many compositions rejected as unreachable (kinematics) or as
overloaded (static) does a far more exhaustive search accept?

``--reason orientation`` retries only the kinematics rejections whose reason names the
orientation (the position was screened and reached, no solution met the orientation).

Takes seeded samples of the compositions each stage rejects and runs the Pinocchio solver
(the other IK implementation) on each from many more seeds (default 256 per target, against
the screen's 8). A kinematics miss reaches both targets; a static miss has, at both
targets, a solution whose torques hold the payload.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.stats import beta

from synth.funnel import Candidate, Context, KinematicsStage, ReachStage, StaticStage
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.task import Task
from synth.physics.ik import draw_seeds, solve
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
    args = parser.parse_args()
    task = Task.built_in(args.task)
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
        for waypoint in (task.start, task.goal):
            seeds = draw_seeds(robot.lower, robot.upper, args.seeds, rng)
            if not solve(
                robot,
                task.target(waypoint),
                task.ik_settings(waypoint),
                seeds=seeds,
                max_solutions=1,
            ):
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
    print(f"exhaustive retry: {len(sample)} of them, {args.seeds} seeds per target, {retry:.1f} s")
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
            for waypoint in (task.start, task.goal):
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


def _upper(k: int, n: int, level: float = 0.95) -> float:
    """Exact (Clopper-Pearson) one-sided upper confidence bound of a binomial rate: the p at
    which k or fewer successes in n trials have probability 1 - level."""
    return 1.0 if k >= n else float(beta.ppf(level, k + 1, n - k))


if __name__ == "__main__":
    main()
