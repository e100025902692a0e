"""CPU time of one evaluation of the sampling planners, per call, on one composition of a task.

Times, on seeded uniform random configurations of the composition (``time.process_time``,
the best of ``--repeat`` passes): the collision model's ``clearances``, the payload test
(``holds_payload``, and the edge checker's own test where the version has one; the first
also on the configurations whose self pairs need no refinement), a state's
validity (``EdgeChecker._valid``: limits, collisions, payload) and the screen of an edge
(``EdgeChecker._screen`` on a new checker per pass, so no state is cached: edges from each
configuration to one ``--edge`` rad away in a random direction, clipped to the limits).
Prints the evaluations the screens counted, so that two versions can be compared::

    python scripts/bench_evaluations.py
    python scripts/bench_evaluations.py --composition B-J1-L1-J1-L1-J1-L1-EE1 --count 500
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence

import numpy as np

from synth.funnel.stage import Context
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.model.task import Task
from synth.physics.collision import REFINE
from synth.physics.torques import holds_payload
from synth.planning.edges import EdgeChecker


def best(calls: Callable[[], object], repeat: int) -> float:
    """The smallest CPU time [s] of ``repeat`` runs of ``calls``."""
    times = []
    for _ in range(repeat):
        t = time.process_time()
        calls()
        times.append(time.process_time() - t)
    return min(times)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--composition", default="B-J1-L3-J1-L3-J2-L3-J1-L1-J1-L1-EE2")
    parser.add_argument("--task", help="task file (default: the paper's task)")
    parser.add_argument("--count", type=int, default=2000, help="random configurations")
    parser.add_argument("--edge", type=float, default=1.0, help="edge length [rad]")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    task = Task.default() if args.task is None else Task.load(args.task)
    composition = Enumeration(load_library(), task.min_dof, task.max_dof).parse(args.composition)
    problem = Context().problem(composition, task)
    robot, model, load = problem.robot, problem.collisions, problem.loads[0]
    rng = np.random.default_rng(args.seed)
    Q = rng.uniform(robot.lower, robot.upper, size=(args.count, robot.nq))
    step = rng.normal(size=Q.shape)
    step *= args.edge / np.linalg.norm(step, axis=1, keepdims=True)
    B = np.clip(Q + step, robot.lower, robot.upper)
    pairs = len(model.pairs) - model.n_obstacle_pairs
    print(
        f"{args.composition}: {robot.nq} joints, {model.n_obstacle_pairs} obstacle pairs, "
        f"{pairs} self pairs; {args.count} configurations, best of {args.repeat} passes"
    )
    checker = EdgeChecker(problem)
    own = getattr(checker, "holds", None)
    timed: dict[str, Callable[[np.ndarray], object]] = {
        "CollisionModel.clearances": model.clearances,
        "holds_payload": lambda q: holds_payload(robot, load, q),
    }
    if own is not None:
        timed["EdgeChecker.holds"] = own
    timed["EdgeChecker._valid"] = checker._valid
    for name, function in timed.items():
        seconds = best(lambda f=function: [f(q) for q in Q], args.repeat)  # type: ignore[misc]
        print(f"  {name}: {seconds / len(Q) * 1e6:.1f} us per configuration")
    far = Q[[model.clearances(q)[2] > REFINE for q in Q]]  # no self pair refined (most states)
    seconds = best(lambda: [model.clearances(q) for q in far], args.repeat)
    print(
        f"  CollisionModel.clearances, no self pair within REFINE ({len(far)} of {len(Q)}): "
        f"{seconds / max(len(far), 1) * 1e6:.1f} us per configuration"
    )
    counts: list[int] = []

    def screens() -> None:
        fresh = EdgeChecker(problem)
        for a, b in zip(Q, B, strict=True):
            fresh._screen(a, b)
        counts.append(fresh.evaluations)

    seconds = best(screens, args.repeat)
    print(
        f"  EdgeChecker._screen: {seconds / len(Q) * 1e3:.3f} ms per edge "
        f"({counts[-1]} evaluations, {counts[-1] / len(Q):.2f} per edge)"
    )


if __name__ == "__main__":
    main()
