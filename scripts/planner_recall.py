"""Measure the obstacles stage's misses: how many compositions the cascade rejects does a
reference planner with 10x the budget and more IK solutions solve?

Reads a results folder of ``synth run`` (with the cascade), takes a seeded sample of the
compositions the obstacles stage rejected, and plans each again with OMPL's planners of the
cascade, ``--factor`` times the budget, ``--ik-factor`` times the valid start and goal
configurations wanted, ``REFERENCE_ROUNDS`` lazy rounds (8 times the default), another seed
(an independent run, not a continuation), and without the cut in joints 1 and 2 (what it
proves impossible is planned for, so a reference that solves one would show the proof wrong).
Every path the reference finds goes through the same fine re-check. Prints the misses with an
exact one-sided 95 % Clopper-Pearson upper bound on the miss rate, and how many retries
stopped at the lazy planner's cap of rounds (there the reference had fewer than ``--factor``
times the evaluations). ``--sample`` above the number of rejections retries all of them (a
census).
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from synth.funnel.obstacles import ObstaclesStage
from synth.funnel.stage import Candidate, Context
from synth.io.results import Record, read_records
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.task import Task
from synth.physics.path import JointPath
from synth.planning.ompl import REFERENCE_ROUNDS


def clopper_pearson_upper(k: int, n: int, level: float = 0.95) -> float:
    """The exact one-sided upper bound p with P(X <= k; n, p) = 1 - level (bisection)."""
    if k >= n:
        return 1.0

    def cdf(p: float) -> float:
        term, total = (1.0 - p) ** n, 0.0
        for i in range(k + 1):
            total += term
            term *= (n - i) / (i + 1) * p / (1.0 - p)
        return total

    lo, hi = k / n, 1.0
    for _ in range(100):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if cdf(mid) > 1.0 - level else (lo, mid)
    return hi


def reference_task(task: Task, factor: int, ik_factor: int) -> Task:
    """The reference: the cascade's sampling planners, factor x budget, more IK, a new seed."""
    planners = tuple(p for p in task.planner.cascade if p != "proposed") or ("rrtconnect",)
    settings = replace(
        task.planner,
        cascade=planners,
        budget=factor * task.planner.budget,
        goal_samples=ik_factor * task.planner.goal_samples,
        rounds=max(REFERENCE_ROUNDS, task.planner.rounds),
        cut=False,  # the reference plans on what the cut proves: a check of the proofs too
    )
    return replace(task, planner=settings, seed=task.seed + 1)


def _candidate(enumeration: Enumeration, record: Record) -> Candidate:
    data = record.data
    return Candidate(
        enumeration.at(record.index),
        tuple(np.asarray(q, dtype=float) for q in data["q_start"]),
        tuple(np.asarray(q, dtype=float) for q in data["q_goal"]),
        JointPath(np.asarray(data["path_waypoints"], dtype=float)),
    )


def _sets(step: dict) -> str:
    """'starts 40/196 valid, goals 128/130, 2 rounds, 4210 evaluations' of an OMPL step."""
    text = []
    for key in ("starts", "goals"):
        if key in step:
            tried, valid = step[key]
            text.append(f"{key} {valid}/{tried} valid")
    if "planning_evaluations" in step:
        text.append(f"{step.get('rounds', 1)} rounds, {step['planning_evaluations']} evaluations")
    return ", ".join(text)


def _retry(job: tuple[Task, int, Record]) -> tuple[str, bool, float, str, bool]:
    task, _, record = job
    enumeration = Enumeration(load_library(), task.min_dof, task.max_dof)
    started = time.process_time()
    verdict = ObstaclesStage("cascade").evaluate(
        [_candidate(enumeration, record)], task, Context()
    )[0]
    steps = verdict.candidate.data["obstacles"]["steps"]
    own = record.data["obstacles"]["steps"][-1]
    detail = f"reference: {_sets(steps[-1])}; the cascade's: {_sets(own)}"
    capped = steps[-1].get("rounds", 0) >= task.planner.rounds and not verdict.passed
    return record.name, verdict.passed, time.process_time() - started, detail, capped


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("results", type=Path, help="results folder of 'synth run' (cascade)")
    parser.add_argument(
        "--sample", type=int, default=150, help="rejections to retry (more than there are: all)"
    )
    parser.add_argument("--seed", type=int, default=1, help="seed of the sample")
    parser.add_argument("--factor", type=int, default=10, help="budget multiple")
    parser.add_argument("--ik-factor", type=int, default=4, help="start/goal set multiple")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    task = Task.default()
    rejected = sorted(
        (r for r in read_records(args.results, stage="obstacles") if not r.passed),
        key=lambda r: r.index,
    )
    rng = np.random.default_rng(args.seed)
    size = min(args.sample, len(rejected))
    sample = [rejected[i] for i in rng.choice(len(rejected), size, replace=False)]  # any prefix
    # of this order is itself a uniform sample (a run stopped early still measures something)
    reference = reference_task(task, args.factor, args.ik_factor)
    print(
        f"{len(rejected)} obstacles-stage rejections in {args.results}; retrying {size} "
        f"(seed {args.seed}) with {', '.join(reference.planner.cascade)}, budget "
        f"{reference.planner.budget} evaluations, {reference.planner.goal_samples} valid "
        f"configurations wanted per target, task seed {reference.seed}"
    )
    started = time.perf_counter()
    jobs = [(reference, i, r) for i, r in enumerate(sample)]
    outcomes = []
    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        for outcome in pool.imap(_retry, jobs, chunksize=1):
            name, ok, cpu, detail, capped = outcome
            outcomes.append(outcome)
            verdict = "MISS: solved by the reference" if ok else "rejected by the reference too"
            if capped:
                verdict += f", at the cap of {reference.planner.rounds} lazy rounds"
            print(f"  {len(outcomes):4d} {name}: {verdict} ({cpu:.2f} s; {detail})", flush=True)
    misses = [(name, cpu) for name, ok, cpu, _, _ in outcomes if ok]
    at_cap = sum(o[4] for o in outcomes)
    k, n = len(misses), len(outcomes)
    print(
        f"misses: {k} of {n} ({100 * k / n:.2f} %), exact 95 % upper bound "
        f"{100 * clopper_pearson_upper(k, n):.2f} % (Clopper-Pearson, one-sided); reference "
        f"CPU {sum(o[2] for o in outcomes):.0f} s, wall {time.perf_counter() - started:.0f} s; "
        f"{at_cap} reference runs stopped at the cap of {reference.planner.rounds} "
        "lazy rounds"
    )


if __name__ == "__main__":
    main()
