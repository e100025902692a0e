"""Joint-space sampling planners from OMPL (RRTConnect, BIT*) between sets of configurations.

The state space is the joint box of the robot; a state is valid when it is collision-free
(obstacles and self) and holds the payload; a motion is valid when synth certifies the cubic
segment between its two states (:class:`~synth.planning.edges.EdgeChecker`). The planner
connects any of several start configurations to any of a goal set (a goal region that samples
the set in turn); the path it returns is shortcut greedily, each new edge certified again,
and then goes through the stage's fine re-check like every other path.

**Determinism.** A verdict must not depend on the machine's speed or on which worker plans
which composition. So (1) the budget is a number of evaluations (configurations whose
collision distances were computed, counted by the edge checker) checked by a custom
termination condition, never wall time; (2) OMPL's random generators are seeded per
composition: ``ompl.util.RNG.setSeed`` reseeds the generator from which every OMPL generator
created afterwards draws its seed, and it is called, with a seed drawn from the composition's
own generator (:func:`synth.physics.ik.seed_rng`), right before the planning problem is built; (3)
the goal set is sampled in a fixed order and the shortcutting is deterministic.
"""

from __future__ import annotations

import functools
import importlib
import operator
import struct
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Literal

import numpy as np

from synth.exceptions import MissingDependencyError
from synth.physics.path import JointPath
from synth.planning.avoidance import PlanResult
from synth.planning.edges import EdgeChecker, shortcut

OMPLPlanner = Literal["rrtconnect", "bitstar"]
OMPL_PLANNERS: tuple[str, ...] = ("rrtconnect", "bitstar")
LABELS = {"rrtconnect": "OMPL RRTConnect", "bitstar": "OMPL BIT*"}

SHORTCUT_SHARE = 0.25
"""Share of the budget (beyond it) that the shortcutting may spend."""
REFERENCE_ROUNDS = 64
"""The lazy rounds of the recall reference (``scripts/planner_recall.py``): eight times the
default of ``planner.rounds``."""


def load_ompl() -> tuple[ModuleType, ModuleType, ModuleType]:
    """OMPL's (base, geometric, util) modules, with its console output off.

    Raises:
        MissingDependencyError: ``import ompl`` fails.
    """
    try:
        base = importlib.import_module("ompl.base")
        geometric = importlib.import_module("ompl.geometric")
        util = importlib.import_module("ompl.util")
    except ImportError as e:
        raise MissingDependencyError(
            f"the obstacles stage's sampling planners need OMPL's Python bindings "
            f"(import ompl failed: {e}); install them with: pip install 'ompl>=2.0'"
        ) from None
    util.setLogLevel(util.LOG_NONE)
    return base, geometric, util


@dataclass(frozen=True)
class JointPlan:
    """The outcome of one OMPL planner on one composition.

    Attributes:
        result: The plan (ok, reason, path, evaluations).
        raw_states: Via points of the planner's own path before shortcutting.
        planning: Evaluations the planner spent before it stopped (the shortcutting not
            counted): with a budget b >= planning the outcome is the same.
        rounds: Lazy planning rounds (1 + the found paths with an edge that failed
            certification).
    """

    result: PlanResult
    raw_states: int
    planning: int
    rounds: int


def _values(state: Any, n: int) -> np.ndarray:
    return np.array([state[i] for i in range(n)], dtype=float)


def _key(n: int) -> Callable[[Any], bytes]:
    """A state's values as the float64 bytes of its configuration (``q.tobytes()``)."""
    pack, values = struct.Struct(f"={n}d").pack, operator.itemgetter(*range(n))
    if n == 1:
        return lambda state: pack(state[0])

    def key(state: Any) -> bytes:
        return pack(*values(state))

    return key


def _set(state: Any, q: np.ndarray) -> Any:
    for i, v in enumerate(q.tolist()):  # Python floats: float(q[i]), read at once
        state[i] = v
    return state


def plan_between(
    checker: EdgeChecker,
    starts: list[np.ndarray],
    goals: list[np.ndarray],
    *,
    planner: OMPLPlanner,
    budget: int,
    seed: int,
    rounds: int = 8,
) -> JointPlan:
    """A certified joint path from any of ``starts`` to any of ``goals`` (valid states).

    The planner plans lazily: its motion validity is the edge checker's screen
    (:meth:`~synth.planning.edges.EdgeChecker.screen_ok`), a few samples of each edge, and
    the edges of a path it finds are then certified one by one. When one fails, it is marked
    invalid and the planner plans again from scratch with the same seed, so it retraces its
    steps (answered from the checker's caches, at no cost) up to that edge and goes another
    way; the budget covers all the rounds. Most edges a planner tries are never on a path,
    so certifying only those on one saves most of the work.

    Args:
        checker: State and edge validity of the robot (its evaluation count is the budget's
            measure).
        starts: Start configurations (nq,), each valid.
        goals: Goal configurations (nq,), each valid.
        planner: ``rrtconnect`` or ``bitstar`` (stops at its first solution).
        budget: Evaluations the planner may spend (the shortcutting may spend a further
            SHORTCUT_SHARE of it).
        seed: Seed of OMPL's generators for this problem (1 .. 2**31 - 1).
        rounds: Most lazy rounds (``planner.rounds``).
    """
    spent_before = checker.evaluations
    limit = spent_before + budget
    states: list[np.ndarray] = []
    cap, rounds = rounds, 0
    distances: dict[bytes, float] = {}  # the goal set's distances, kept between the rounds
    while checker.evaluations < limit and rounds < cap:
        rounds += 1
        found = _solve(checker, starts, goals, planner, limit, seed, distances)
        if found is None:
            break
        # every edge of the path certified, so that all that fail are marked in one round
        failed = [i for i in range(len(found) - 1) if not checker.edge_ok(found[i], found[i + 1])]
        if not failed:
            states = found
            break
    planning = checker.evaluations - spent_before
    if not states:
        return JointPlan(
            PlanResult(
                False,
                f"no path within {budget} evaluations"
                if checker.evaluations >= limit or rounds < cap
                else f"no path in {cap} lazy rounds ({planning} of {budget} evaluations)",
                None,
                evaluations=planning,
            ),
            0,
            planning,
            rounds,
        )
    raw = len(states)
    states = _certified(states, checker)
    states = shortcut(states, checker, int(SHORTCUT_SHARE * budget))
    return JointPlan(
        PlanResult(
            True, "", JointPath(np.array(states)), evaluations=checker.evaluations - spent_before
        ),
        raw,
        planning,
        rounds,
    )


def _solve(
    checker: EdgeChecker,
    starts: list[np.ndarray],
    goals: list[np.ndarray],
    planner: OMPLPlanner,
    limit: int,
    seed: int,
    distances: dict[bytes, float] | None = None,
) -> list[np.ndarray] | None:
    """One OMPL solve on screened edges until the checker's evaluations reach ``limit``:
    the states of the path found, or None. ``distances`` keeps the goal set's distance of
    each state (by its key) from one solve to the next of the same goal set."""
    ob, og, ou = load_ompl()
    robot = checker.robot
    n = robot.nq
    ou.RNG.setSeed(int(seed))
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(robot.lower[i]))
        bounds.setHigh(i, float(robot.upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    si = setup.getSpaceInformation()
    key = _key(n)
    setup.setStateValidityChecker(lambda s: checker.state_ok_at(key(s)))

    Motions, GoalSet = _classes()
    motions = Motions(si, checker, key)
    si.setMotionValidator(motions)
    for q in starts:
        setup.addStartState(_set(space.allocState(), q))
    goal = GoalSet(si, np.array(goals), {} if distances is None else distances, key)
    setup.setGoal(goal)
    chosen = og.RRTConnect(si) if planner == "rrtconnect" else og.BITstar(si)
    setup.setPlanner(chosen)
    setup.setup()
    done = ob.PlannerTerminationCondition(lambda: bool(checker.evaluations >= limit))
    if planner == "bitstar":
        done = ob.plannerOrTerminationCondition(
            done, ob.exactSolnPlannerTerminationCondition(setup.getProblemDefinition())
        )
    solved = bool(setup.solve(done)) and bool(setup.haveExactSolutionPath())
    states: list[np.ndarray] | None = None
    if solved:
        path = setup.getSolutionPath()
        states = [_values(path.getState(i), n) for i in range(path.getStateCount())]
    setup.clear()
    del setup, si, motions, goal, chosen, done
    return states


@functools.cache
def _classes() -> tuple[type, type]:
    """The motion validator and the goal set (OMPL subclasses, made once per process)."""
    ob, _, _ = load_ompl()

    class Motions(ob.MotionValidator):  # type: ignore[name-defined]
        """The edge checker's screen of the motion between two states."""

        def __init__(self, si: Any, checker: EdgeChecker, key: Callable[[Any], bytes]):
            super().__init__(si)
            self.screen, self.key = checker.screen_ok_at, key

        def checkMotion(self, s1: Any, s2: Any) -> bool:
            return self.screen(self.key(s1), self.key(s2))

    class GoalSet(ob.GoalSampleableRegion):  # type: ignore[name-defined]
        """The goal configurations, sampled in turn; satisfied on (numerically) one of them."""

        def __init__(
            self,
            si: Any,
            configurations: np.ndarray,
            known: dict[bytes, float],
            key: Callable[[Any], bytes],
        ):
            super().__init__(si)
            self.configurations = configurations
            self.known = known
            self.key = key
            for q in configurations:
                known[q.tobytes()] = 0.0
            self.next = 0
            self.setThreshold(1e-9)

        def sampleGoal(self, state: Any) -> None:
            _set(state, self.configurations[self.next % len(self.configurations)])
            self.next += 1

        def maxSampleCount(self) -> int:
            return len(self.configurations)

        def distanceGoal(self, state: Any) -> float:
            """The Euclidean distance to the nearest configuration of the set: 0 for one of
            them, else the square root of the smallest sum of squares (the value of
            ``min(norm(C - q, axis=1))``, which takes the square root of each sum)."""
            q = self.key(state)
            known = self.known.get(q)
            if known is None:
                d = self.configurations - np.frombuffer(q)
                known = self.known[q] = float(np.sqrt(np.add.reduce(d * d, axis=1).min()))
            return known

    return Motions, GoalSet


def _certified(states: list[np.ndarray], checker: EdgeChecker) -> list[np.ndarray]:
    """The planner's path, each edge certified (they were when the planner added them: the
    checks come from the cache); drops repeated states."""
    out = [states[0]]
    for q in states[1:]:
        if np.array_equal(q, out[-1]):
            continue
        if not checker.edge_ok(out[-1], q):
            raise AssertionError("an edge of the planner's path is not certified")
        out.append(q)
    return out
