"""The best-K search: the lazy order against a brute-force sort, and its answers against the
exhaustive funnel's ranking on a small task."""

from __future__ import annotations

from dataclasses import replace

import pytest

import synth.funnel.best
from synth.exceptions import TaskError
from synth.funnel.best import ModuleOrder, SearchPlan
from synth.funnel.synthesis import SynthesisResult, synthesize
from synth.model.composition import Enumeration
from synth.model.costs import Objective, parse_objective
from synth.model.library import ModuleLibrary

OBJECTIVES = {
    "price": Objective.by("price"),
    "modules": Objective.by("modules"),
    "mass, price": Objective.by("mass", "price"),
    "weighted": parse_objective({"weights": {"price": 1.0, "mass": 100.0}}, "t"),
    "price, path": Objective.by("price", "path_length"),
    "bounded sum": parse_objective({"weights": {"price": 1.0, "path_length": 500.0}}, "t"),
}


def brute_force_key(objective: Objective, modules, index: int) -> tuple:
    """The search key from plain sums over the modules (verdict terms at their floors)."""
    values = {
        "price": sum(m.price for m in modules),
        "mass": sum(m.mass for m in modules),
        "modules": len(modules),
        "dof": sum(m.dof for m in modules),
    }
    floors = {"path_length": 0.0}
    key = []
    for k in objective.keys:
        key.append(sum(w * values.get(t, floors.get(t, 0.0)) for t, w in k.weights))
        if not k.module_only:
            break
    return (*key, index)


@pytest.mark.parametrize("label", list(OBJECTIVES))
def test_order_is_the_sorted_order(library: ModuleLibrary, label: str) -> None:
    objective = OBJECTIVES[label]
    enumeration = Enumeration(library, 2, 4)
    order = ModuleOrder(enumeration, objective, SearchPlan.of(objective))
    lazy = [c for _, c in order.take(10_000)]
    expected = sorted(enumeration, key=lambda c: brute_force_key(objective, c.modules, c.index))
    assert [c.index for c in lazy] == [c.index for c in expected]
    assert [c.name for c in lazy[:50]] == [c.name for c in expected[:50]]
    assert order.peek() is None and order.take(1) == []


def test_order_is_lazy(library: ModuleLibrary) -> None:
    enumeration = Enumeration(library, 2, 7)  # 111972 compositions
    order = ModuleOrder(enumeration, Objective.by("price"), SearchPlan.of(Objective.by("price")))
    first = order.take(20)
    assert len(first) == 20 and len(order._heap) < 500
    prices = [key[0] for key, _ in first]
    assert prices == sorted(prices) and prices[0] == 2500 + 2600 + 300 + 1200


def test_search_needs_a_module_term_first() -> None:
    with pytest.raises(TaskError, match="lead the objective with a module term"):
        SearchPlan.of(Objective.by("path_length", "price"), "t.toml")
    with pytest.raises(TaskError, match="clearance have no lower bound"):
        SearchPlan.of(parse_objective({"weights": {"price": 1, "clearance": 1}}, "t"), "t")


CASES = [("price", 1), ("price", 4), ("modules", 1), ("modules", 4), ("price, path", 2)]


@pytest.mark.parametrize(("label", "k"), CASES)
def test_best_k_equals_the_exhaustive_ranking(
    ranked_run: SynthesisResult, monkeypatch: pytest.MonkeyPatch, label: str, k: int
) -> None:
    monkeypatch.setattr(synth.funnel.best, "FIRST_BATCH", 16)
    objective = OBJECTIVES[label]
    full = ranked_run
    assert len(full.survivors) == 10
    task = replace(full.task, objective=objective)
    best = synthesize(task, full.library, workers=1, best=k)
    assert best.search is not None and best.search.proven
    assert [r.name for r in best.ranked(limit=k)] == [r.name for r in full.ranked(objective, k)]
    assert best.search.needed <= best.search.decided < full.total
    for index, record in best.records.items():  # the same verdicts as in the full funnel
        other = full.records[index]
        assert (record.stage, record.passed, record.reason) == (
            other.stage,
            other.passed,
            other.reason,
        )


def test_best_k_beyond_the_survivors_decides_everything(
    ranked_run: SynthesisResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(synth.funnel.best, "FIRST_BATCH", 256)
    task = replace(ranked_run.task, objective=OBJECTIVES["weighted"])
    best = synthesize(task, ranked_run.library, workers=1, best=12)
    assert best.search is not None and best.search.proven
    assert best.search.decided == ranked_run.total and best.search.found == 10
    assert [r.name for r in best.ranked()] == [r.name for r in ranked_run.ranked(task.objective)]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_order_with_random_prices(tmp_path, seed: int) -> None:
    """Random integer prices (many ties, many orders of the slots' cheapest modules)."""
    import numpy as np

    from synth.model.library import load_library
    from tests.utils import PAPER

    rng = np.random.default_rng(seed)
    folder = tmp_path / "lib"
    folder.mkdir()
    for path in PAPER.glob("*.xml"):
        text = path.read_text()
        price = int(rng.integers(0, 6))
        (folder / path.name).write_text(
            text.replace(
                text[text.index(' price="') : text.index('"', text.index(' price="') + 8) + 1],
                f' price="{price}"',
            )
        )
    library = load_library(folder)
    enumeration = Enumeration(library, 1, 4)
    for objective in (Objective.by("price", "mass"), Objective.by("price", "energy")):
        order = ModuleOrder(enumeration, objective, SearchPlan.of(objective))
        lazy = [c.index for _, c in order.take(10_000)]
        expected = sorted(enumeration, key=lambda c: brute_force_key(objective, c.modules, c.index))
        assert lazy == [c.index for c in expected]
