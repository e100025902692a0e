"""Cost-optimal synthesis: the K best compositions without deciding every composition.

The module terms (price, mass, module count, DOF) are sums over a composition's modules, so a
cost built from them is known before any physics. :class:`ModuleOrder` enumerates the
compositions lazily in ascending order of that cost, then of the index k: a best-first search
over partial compositions (a heap keyed by the cost of the modules chosen so far plus, per
remaining slot, the smallest cost any of its modules adds; this never overestimates, so
compositions come out in exact order). :func:`search_best` takes them in batches through the
funnel's stages and stops as soon as K feasible compositions are known and no undecided
composition can rank before the K-th.

The *search key* of a composition is the objective's leading keys that depend only on the
modules, exactly; then, when a key with verdict terms follows, its *floor*: its module terms
plus each verdict term's smallest possible cost (``Term.floor``: 0 for lengths, torques and
energy, -1 for the torque margins). The undecided compositions rank after the K-th feasible one
when the next search key exceeds the K-th's keys (or, for an objective of module terms alone,
as soon as the K-th is found, since the order is then the ranking's own).
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from synth.exceptions import TaskError
from synth.funnel.executor import Executor, Portable, units_of
from synth.funnel.stage import Stage
from synth.io.results import Record, RecordStore, StageSummary
from synth.model.composition import Composition, Enumeration
from synth.model.costs import (
    TERMS,
    Objective,
    Ranked,
    check_terms_available,
    missing_terms,
    module_terms,
    rank,
)
from synth.model.library import ModuleLibrary
from synth.model.module import ModuleSpec
from synth.model.task import Task

if TYPE_CHECKING:
    from synth.funnel.synthesis import SynthesisResult

SearchKey = tuple[float, ...]
FIRST_BATCH = 128
"""Compositions in the first batch; each later batch doubles, up to :data:`MAX_BATCH`."""
MAX_BATCH = 4096


@dataclass(frozen=True)
class SearchPlan:
    """How an objective orders the search.

    Attributes:
        exact: Leading keys of the objective that depend only on the modules.
        bound: The key after them, bounded from below by its floor (None when every key is
            exact).
    """

    exact: int
    bound: int | None

    @classmethod
    def of(cls, objective: Objective, source: str = "<task>") -> SearchPlan:
        """The plan of an objective; TaskError when its first key has no module term to order
        by or a verdict term without a floor."""
        exact = objective.module_prefix()
        if exact == len(objective.keys):
            return cls(exact, None)
        key = objective.keys[exact]
        has_module = any(TERMS[t].source == "modules" for t in key.terms)
        unbounded = [t for t in key.terms if TERMS[t].floor == -math.inf]
        if exact == 0 and (not has_module or unbounded):
            why = (
                f"its verdict term(s) {', '.join(unbounded)} have no lower bound"
                if unbounded
                else "it has no module term (price, mass, modules, dof)"
            )
            raise TaskError(
                source,
                "objective",
                f"--best orders compositions by the objective's first key ({key.text()}), but "
                f"{why}; lead the objective with a module term",
            )
        return cls(exact, None if unbounded else exact)

    def describe(self, objective: Objective) -> str:
        """One line: what the search key is and whether the order is exact."""
        keys = objective.keys
        exact = ", then ".join(k.text() for k in keys[: self.exact])
        if self.bound is None and self.exact == len(keys):
            return f"exact: the compositions are decided in the ranking's order ({exact})"
        if self.bound is None:
            return (
                f"module terms as a bound: the order is by {exact}; the next key "
                f"({keys[self.exact].text()}) is known only from the verdict"
            )
        floor = keys[self.bound].text()
        lead = f"{exact}, then " if exact else ""
        return (
            f"module terms as a lower bound: the order is by {lead}a lower bound of "
            f"{floor} (its verdict terms at their floors)"
        )


class ModuleOrder:
    """The compositions of an enumeration in ascending (search key, index) order, lazily."""

    def __init__(self, enumeration: Enumeration, objective: Objective, plan: SearchPlan):
        self.enumeration = enumeration
        self.keys = objective.keys
        self.plan = plan
        lib = enumeration.library
        self._heap: list[tuple[SearchKey, int, int, int, tuple[ModuleSpec, ...]]] = []
        self._counter = itertools.count()
        self._blocks: list[tuple[list[Sequence[ModuleSpec]], list[SearchKey], int]] = []
        offset = 0
        for i, ees, count in enumeration._blocks:
            slots: list[Sequence[ModuleSpec]] = [lib.bases, *([lib.joints, lib.links] * i), ees]
            lows = [self._lowest(slot) for slot in slots]
            suffix = [tuple(0.0 for _ in lows[0])] * (len(slots) + 1)
            for s in range(len(slots) - 1, -1, -1):
                suffix[s] = tuple(a + b for a, b in zip(lows[s], suffix[s + 1], strict=True))
            self._blocks.append((slots, suffix, offset))
            self._push(len(self._blocks) - 1, ())
            offset += count

    # ---------------------------------------------------------------- keys

    def key_of(self, modules: Sequence[ModuleSpec]) -> SearchKey:
        """The exact search key of a whole composition (the ranking's own arithmetic)."""
        terms = module_terms(modules)
        key = [k.cost(terms) for k in self.keys[: self.plan.exact]]
        if self.plan.bound is not None:
            key.append(self.keys[self.plan.bound].floor(terms))
        return tuple(key)

    def _vector(self, module: ModuleSpec) -> SearchKey:
        """One module's additive share of the search key (the bound key's floors excluded)."""
        return self._shares([module], floors=False)

    def _shares(self, modules: Sequence[ModuleSpec], *, floors: bool) -> SearchKey:
        terms = {
            "price": math.fsum(m.price if m.price is not None else math.inf for m in modules),
            "mass": math.fsum(m.mass for m in modules),
            "modules": len(modules),
            "dof": sum(m.dof for m in modules),
        }
        out = []
        chosen = list(self.keys[: self.plan.exact])
        if self.plan.bound is not None:
            chosen.append(self.keys[self.plan.bound])
        for key in chosen:
            total = 0.0
            for term, weight in key.weights:
                t = TERMS[term]
                if t.source == "modules":
                    total += weight * terms[term]
                elif floors:
                    total += weight * t.floor
            out.append(total)
        return tuple(out)

    def _lowest(self, slot: Sequence[ModuleSpec]) -> SearchKey:
        vectors = [self._vector(m) for m in slot]
        return tuple(min(column) for column in zip(*vectors, strict=True))

    def _push(self, block: int, prefix: tuple[ModuleSpec, ...]) -> None:
        slots, suffix, offset = self._blocks[block]
        rank = 0
        for slot, module in zip(slots, prefix, strict=False):
            rank = rank * len(slot) + slot.index(module)
        for slot in slots[len(prefix) :]:
            rank *= len(slot)  # the completion with every remaining slot's first module
        if len(prefix) == len(slots):
            key = self.key_of(prefix)
        else:
            own = self._shares(prefix, floors=True) if prefix else self._floor_only()
            key = tuple(
                a + b - 1e-9 * (1.0 + abs(a + b))
                for a, b in zip(own, suffix[len(prefix)], strict=True)
            )
        heapq.heappush(self._heap, (key, offset + rank + 1, next(self._counter), block, prefix))

    def _floor_only(self) -> SearchKey:
        return self._shares([], floors=True)

    # ---------------------------------------------------------------- order

    def peek(self) -> tuple[SearchKey, int] | None:
        """(search key, index) of the next composition, or None when all are taken."""
        while self._heap:
            key, index, _, block, prefix = self._heap[0]
            slots = self._blocks[block][0]
            if len(prefix) == len(slots):
                return key, index
            heapq.heappop(self._heap)
            for module in slots[len(prefix)]:
                self._push(block, (*prefix, module))
        return None

    def take(self, count: int) -> list[tuple[SearchKey, Composition]]:
        """The next ``count`` compositions (fewer at the end) with their search keys."""
        out: list[tuple[SearchKey, Composition]] = []
        while len(out) < count and self.peek() is not None:
            key, index, _, _, prefix = heapq.heappop(self._heap)
            out.append((key, Composition(index, prefix)))
        return out


@dataclass(frozen=True)
class SearchReport:
    """What a best-K search decided and why its answer is the K best.

    Attributes:
        k: K, the number of best compositions asked for.
        found: Feasible compositions among the decided ones.
        decided: Compositions decided (taken through the funnel, in batches).
        needed: The fewest compositions in search order that prove the answer (the batches
            overshoot it).
        total: N.
        proven: True when no undecided composition can rank among the K best.
        order: How the compositions were ordered (exact, or module terms as a lower bound).
        batches: Batches run.
        seconds: Wall time of the search [s].
    """

    k: int
    found: int
    decided: int
    needed: int
    total: int
    proven: bool
    order: str
    batches: int
    seconds: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "k": self.k,
            "found": self.found,
            "decided": self.decided,
            "needed": self.needed,
            "total": self.total,
            "proven": self.proven,
            "order": self.order,
            "batches": self.batches,
            "seconds": round(self.seconds, 4),
        }

    def describe(self) -> str:
        verdict = "proven optimal" if self.proven else "NOT proven (the run stopped early)"
        return (
            f"best {self.k}: {verdict}; {self.decided} of {self.total} compositions decided "
            f"({self.needed} needed for the proof), {self.batches} batch(es), "
            f"{self.seconds:.2f} s; {self.order}"
        )


def _proves(plan: SearchPlan, head: SearchKey | None, kth: Ranked) -> bool:
    """Whether no undecided composition (search keys >= head) can rank before kth."""
    if head is None:
        return True
    if plan.bound is None and plan.exact == len(kth.key):
        return True  # the order is the ranking's: every undecided one comes after
    width = plan.exact + (1 if plan.bound is not None else 0)
    return head[:width] > kth.key[:width]


def search_best(
    objective: Objective,
    k: int,
    enumeration: Enumeration,
    stages: Sequence[Stage],
    executor: Executor,
    block_size: int,
    store: RecordStore | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    source: str = "<task>",
    records: dict[int, Record] | None = None,
) -> tuple[dict[int, Record], list[StageSummary], SearchReport]:
    """Decide compositions in search order, in batches through the stages, until the K best
    are proven (see the module docstring); baseline stages are not run.

    Args:
        records: Filled with the decided records as they come (kept on Ctrl-C).

    Returns:
        The decided records by index, the stage summaries (counts summed over the batches,
        times cumulative), and the search report.
    """
    if k < 1:
        raise TaskError("--best", "", f"must be >= 1, got {k}")
    check_terms_available(objective, missing_terms(enumeration.library), source)
    plan = SearchPlan.of(objective, source)
    order = ModuleOrder(enumeration, objective, plan)
    funnel = [(p, s) for p, s in enumerate(stages) if not s.baseline]
    records = {} if records is None else records
    entered = [0] * len(funnel)
    remaining = [0] * len(funnel)
    seconds = [0.0] * len(funnel)
    taken: list[tuple[SearchKey, int]] = []
    started = time.perf_counter()
    batch, batches, proven = FIRST_BATCH, 0, False  # read at call time (tests shrink it)
    while True:
        chosen = order.take(batch)
        if not chosen:
            proven = True
            break
        batches += 1
        taken.extend((key, c.index) for key, c in chosen)
        pool = [Portable(c.index) for _, c in chosen]
        for slot, (position, stage) in enumerate(funnel):
            entered[slot] += len(pool)
            t0 = time.perf_counter()
            passed: list[Portable] = []
            for _, outcome in executor.map(units_of(stage, position, pool, block_size)):
                passed.extend(outcome.passed)
                for r in outcome.records:
                    records[r.index] = r
                if store:
                    store.write(outcome.records)
            seconds[slot] += time.perf_counter() - t0
            pool = sorted(passed, key=lambda p: p.index)
            remaining[slot] += len(pool)
            if not pool:
                break
        if progress:
            progress("best-first", len(taken), enumeration.size)
        ranking = _ranking(records, objective)
        if len(ranking) >= k:
            head = order.peek()
            if _proves(plan, None if head is None else head[0], ranking[k - 1]):
                proven = True
                break
        batch = min(MAX_BATCH, 2 * batch)
    ranking = _ranking(records, objective)
    summaries = []
    cumulative = 0.0
    for slot, (_, stage) in enumerate(funnel):
        cumulative += seconds[slot]
        summaries.append(
            StageSummary(stage.name, remaining[slot], cumulative, seconds[slot], entered[slot])
        )
    report = SearchReport(
        k=k,
        found=len(ranking),
        decided=len(taken),
        needed=_needed(plan, taken, ranking, k),
        total=enumeration.size,
        proven=proven,
        order=plan.describe(objective),
        batches=batches,
        seconds=time.perf_counter() - started,
    )
    return records, summaries, report


def _ranking(records: dict[int, Record], objective: Objective) -> list[Ranked]:
    return rank(
        ((r.index, r.name, r.data.get("terms", {})) for r in records.values() if r.passed),
        objective,
    )


def _needed(
    plan: SearchPlan, taken: list[tuple[SearchKey, int]], ranking: list[Ranked], k: int
) -> int:
    """The shortest prefix of the search order after which the answer was proven."""
    if len(ranking) < k:
        return len(taken)
    best = {r.index for r in ranking[:k]}
    kth = ranking[k - 1]
    seen = 0
    for n, (_, index) in enumerate(taken):
        seen += index in best
        if seen == k:
            head = taken[n + 1][0] if n + 1 < len(taken) else None
            if head is None or _proves(plan, head, kth):
                return n + 1
            for m in range(n + 1, len(taken)):
                after = taken[m + 1][0] if m + 1 < len(taken) else None
                if after is None or _proves(plan, after, kth):
                    return m + 1
    return len(taken)


def synthesize_best(
    task: Task,
    library: ModuleLibrary,
    stages: Sequence[Stage],
    executor: Executor,
    folder: Path | None,
    store: RecordStore,
    k: int,
    block_size: int,
    progress: Callable[[str, int, int], None] | None = None,
) -> SynthesisResult:
    """``synthesize(..., best=k)``: the search of :func:`search_best` on the task's objective,
    as a synthesis result (its records are the decided compositions') and results folder."""
    from synth.funnel.synthesis import SynthesisResult, finish_results

    enumeration = Enumeration(library, task.min_dof, task.max_dof)
    records: dict[int, Record] = {}
    summaries: list[StageSummary] = []
    report = None
    interrupted = False
    try:
        SearchPlan.of(task.objective, task.source)  # a bad objective fails before any work
        records, summaries, report = search_best(
            task.objective,
            k,
            enumeration,
            stages,
            executor,
            block_size,
            store,
            progress,
            task.source,
            records,
        )
    except KeyboardInterrupt:
        interrupted = True
        executor.close(wait=False)
    except BaseException:
        executor.close(wait=False)
        store.close()
        raise
    executor.close()
    result = SynthesisResult(
        task,
        library,
        enumeration.size,
        tuple(summaries),
        records,
        executor.workers,
        interrupted,
        folder,
        report,
        executor.kind,
    )
    return finish_results(result, folder, store)
