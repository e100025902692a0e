"""Cost terms, objectives and rankings: parsing, lexicographic order, ties, errors."""

from __future__ import annotations

import math

import pytest

from synth.exceptions import TaskError
from synth.model.costs import (
    DEFAULT_OBJECTIVE,
    TERMS,
    Key,
    Objective,
    module_terms,
    parse_objective,
    rank,
)
from synth.model.task import Task
from tests.utils import paper_library, small_task


def entries() -> list[tuple[int, str, dict[str, float | None]]]:
    return [
        (5, "e", {"price": 100.0, "path_length": 2.0, "clearance": 0.1}),
        (2, "b", {"price": 100.0, "path_length": 1.0, "clearance": 0.3}),
        (9, "i", {"price": 50.0, "path_length": 9.0, "clearance": 0.2}),
        (1, "a", {"price": 100.0, "path_length": 1.0, "clearance": 0.2}),
        (7, "g", {"price": None, "path_length": 0.5, "clearance": 0.9}),
    ]


def test_lexicographic_order_uses_later_keys_only_on_ties() -> None:
    ranked = rank(entries(), Objective.by("price", "path_length"))
    # price first (50 < 100 < missing), then the path length, then the index (a before b)
    assert [r.name for r in ranked] == ["i", "a", "b", "e", "g"]
    assert [r.rank for r in ranked] == [1, 2, 3, 4, 5]
    assert ranked[0].key == (50.0, 9.0)


def test_max_terms_rank_larger_first() -> None:
    ranked = rank(entries(), Objective.by("clearance"))
    # a (index 1) and i (index 9) tie at 0.2: the index breaks the tie
    assert [r.name for r in ranked] == ["g", "b", "a", "i", "e"]
    assert ranked[0].key == (-0.9,)


def test_ties_are_broken_by_index_whatever_the_input_order() -> None:
    tied = [(k, f"c{k}", {"modules": 6.0}) for k in (40, 3, 17, 8, 25)]
    for order in (tied, tied[::-1], sorted(tied, key=lambda e: e[1])):
        assert [r.index for r in rank(order, Objective.by("modules"))] == [3, 8, 17, 25, 40]


def test_weighted_sum_and_limit() -> None:
    objective = parse_objective(
        {"weights": {"price": 1.0, "path_length": 100.0}, "order": ["clearance"]}, "t.toml"
    )
    ranked = rank(entries(), objective, limit=3)
    # price + 100 path_length: a 200, b 200, e 300, i 950, g missing; a, b tie: clearance
    assert [r.name for r in ranked] == ["b", "a", "e"]
    assert [r.key for r in ranked] == [(200.0, -0.3), (200.0, -0.2), (300.0, -0.1)]


def test_objective_text() -> None:
    objective = parse_objective({"weights": {"mass": 2, "clearance": 1.5}, "order": ["dof"]}, "x")
    assert objective.text() == "2 mass + 1.5 -clearance, then dof, then index"
    assert DEFAULT_OBJECTIVE.terms == ("modules", "path_length")


@pytest.mark.parametrize(
    ("data", "field", "says"),
    [
        ({"order": ["price", "prize"]}, "objective.order[1]", "unknown cost term 'prize'"),
        ({"weights": {"torque": 1.0}}, "objective.weights.torque", "unknown cost term 'torque'"),
        ({"weights": {"mass": -1.0}}, "objective.weights.mass", "finite number > 0"),
        ({"weights": {"mass": "a"}}, "objective.weights.mass", "must be a number"),
        ({"sort": ["price"]}, "objective.sort", "valid keys: order, weights"),
        ({"order": "price"}, "objective.order", "must be a list"),
        ({}, "objective", "give order"),
    ],
)
def test_bad_objectives_are_one_line_errors(data: dict, field: str, says: str) -> None:
    with pytest.raises(TaskError) as caught:
        parse_objective(data, "t.toml")
    message = str(caught.value)
    assert caught.value.field == field
    assert says in message and "\n" not in message
    if "unknown cost term" in says:
        assert "valid terms: " + ", ".join(TERMS) in message


def test_task_files_carry_the_objective() -> None:
    assert Task.default().objective == Objective.by("price", "path_length")
    assert small_task().objective == DEFAULT_OBJECTIVE
    ends = "start = { position = [1, 0, 0] }\ngoal = { position = [0, 1, 0] }\n"
    task = Task.from_toml(ends + '[objective]\norder = ["mass", "energy"]\n')
    assert task.objective == Objective.by("mass", "energy")
    with pytest.raises(TaskError, match=r"t\.toml: objective\.order\[0\]: unknown cost term"):
        Task.from_toml(ends + '[objective]\norder = ["weight"]\n', source="t.toml")


def test_module_terms_are_sums_over_the_modules() -> None:
    lib = paper_library()
    modules = [lib[n] for n in ("B", "J1", "L1", "J2", "L3", "EE2")]
    terms = module_terms(modules)
    assert terms == {
        "price": 2500 + 3200 + 450 + 2600 + 500 + 1200,
        "mass": pytest.approx(4 + 2 + 3 + 2.5 + 3 + 1),
        "modules": 6,
        "dof": 3,
    }
    assert module_terms(modules[::-1]) == terms  # exactly rounded sums: order-free


def test_missing_values_rank_last() -> None:
    key = Key((("price", 1.0),))
    assert key.cost({"price": None}) == math.inf
    assert key.cost({}) == math.inf
    assert TERMS["clearance"].cost(0.2) == -0.2
