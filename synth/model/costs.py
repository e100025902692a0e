"""Cost terms, objectives and the ranking of feasible compositions.

A *term* is one number per composition: the module terms (price, mass, module count, DOF) are
sums over the modules and are known before any physics; the verdict terms (torques, path,
manipulability, clearance) come from a survivor's final path (:mod:`synth.funnel.cost_terms`).
Every term has a sense: smaller is better (``min``) or larger is better (``max``); its *cost*
is the value for ``min`` terms and minus the value for ``max`` terms, so that every cost is
minimised.

An *objective* is a lexicographic order of keys, each key a weighted sum of term costs
(a single term is a key of weight 1). In a task file::

    [objective]
    weights = { price = 1.0, mass = 50.0 }   # optional: the first key, a weighted sum
    order = ["path_length", "clearance"]      # optional: keys after it, one term each

Ties of every key are broken by the enumeration index k, so a ranking is a total order.
A term that a composition does not have (no price on a module, a survivor without a path) costs
+inf: it ranks last on that key.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np

from synth.exceptions import TaskError
from synth.model.module import ModuleSpec

Sense = Literal["min", "max"]
Source = Literal["modules", "verdict"]


@dataclass(frozen=True)
class Term:
    """One cost term.

    Attributes:
        name: Its name in task files, records and tables.
        sense: ``min`` (smaller is better) or ``max`` (larger is better).
        source: ``modules`` (a sum over the modules) or ``verdict`` (from the final path).
        unit: Unit of the value.
        description: One line for documentation.
        floor: A lower bound of the term's cost over every feasible composition (used to bound
            the cost of undecided compositions); -inf when there is none.
    """

    name: str
    sense: Sense
    source: Source
    unit: str
    description: str
    floor: float = 0.0

    def cost(self, value: float | None) -> float:
        """The value as a cost to minimise; +inf when the value is missing."""
        if value is None or not math.isfinite(value):
            return math.inf
        return value if self.sense == "min" else -value


_INF = math.inf
TERMS: dict[str, Term] = {
    t.name: t
    for t in (
        Term("price", "min", "modules", "library currency", "sum of the modules' prices"),
        Term("mass", "min", "modules", "kg", "sum of the modules' masses (URDF inertials)"),
        Term("modules", "min", "modules", "-", "number of modules"),
        Term("dof", "min", "modules", "-", "degrees of freedom"),
        Term(
            "peak_torque",
            "min",
            "verdict",
            "-",
            "largest |tau_i| / tau_max_i along the final path (samples at dt)",
        ),
        Term(
            "margin_start",
            "max",
            "verdict",
            "-",
            "1 - largest |tau_i| / tau_max_i at the start configuration",
            -1.0,
        ),
        Term(
            "margin_goal",
            "max",
            "verdict",
            "-",
            "1 - largest |tau_i| / tau_max_i at the goal configuration",
            -1.0,
        ),
        Term("path_length", "min", "verdict", "m", "length of the TCP path (samples at dt)"),
        Term(
            "joint_path_length",
            "min",
            "verdict",
            "rad + m",
            "sum over joints of the distance each travels along the path",
        ),
        Term(
            "energy",
            "min",
            "verdict",
            "J",
            "sum |tau_i dq_i| of the holding torques along the path (samples at dt)",
        ),
        Term(
            "manipulability",
            "max",
            "verdict",
            "m^3 (revolute)",
            "smaller of sqrt(det(J_v J_v^T)) at the start and at the goal",
            -_INF,
        ),
        Term(
            "clearance",
            "max",
            "verdict",
            "m",
            "smallest distance between the robot and an obstacle along the path",
            -_INF,
        ),
    )
}
MODULE_TERMS: tuple[str, ...] = tuple(n for n, t in TERMS.items() if t.source == "modules")
VERDICT_TERMS: tuple[str, ...] = tuple(n for n, t in TERMS.items() if t.source == "verdict")


@dataclass(frozen=True)
class Key:
    """One key of an objective: the weighted sum of term costs ``sum_t w_t cost_t``.

    Attributes:
        weights: (term, weight > 0) pairs, in the order given.
    """

    weights: tuple[tuple[str, float], ...]

    @property
    def terms(self) -> tuple[str, ...]:
        return tuple(t for t, _ in self.weights)

    @property
    def module_only(self) -> bool:
        """True when the key depends only on the modules."""
        return all(TERMS[t].source == "modules" for t in self.terms)

    def cost(self, values: Mapping[str, float | None]) -> float:
        """The key's cost for a composition's term values (+inf if a term is missing)."""
        total = 0.0
        for term, weight in self.weights:
            c = TERMS[term].cost(values.get(term))
            if c == math.inf:
                return math.inf
            total += weight * c
        return total

    def floor(self, values: Mapping[str, float | None]) -> float:
        """A lower bound of the key's cost from the module terms alone: each verdict term is
        replaced by its floor (-inf when a verdict term has none)."""
        total = 0.0
        for term, weight in self.weights:
            t = TERMS[term]
            c = t.cost(values.get(term)) if t.source == "modules" else t.floor
            if c == math.inf:
                return math.inf
            total += weight * c
        return total

    def text(self) -> str:
        if len(self.weights) == 1 and self.weights[0][1] == 1.0:
            return self._signed(self.weights[0][0])
        return " + ".join(f"{w:g} {self._signed(t)}" for t, w in self.weights)

    @staticmethod
    def _signed(term: str) -> str:
        return term if TERMS[term].sense == "min" else f"-{term}"


@dataclass(frozen=True)
class Objective:
    """A lexicographic order of keys, ties broken by the enumeration index.

    Attributes:
        keys: The keys, most important first.
    """

    keys: tuple[Key, ...]

    @classmethod
    def by(cls, *terms: str, source: str = "<objective>", field: str = "order") -> Objective:
        """The lexicographic order of single terms (``Objective.by("price", "path_length")``)."""
        for i, term in enumerate(terms):
            _check_term(term, source, f"{field}[{i}]" if field else "")
        if not terms:
            raise TaskError(source, field, f"name at least one cost term; valid terms: {_valid()}")
        return cls(tuple(Key(((t, 1.0),)) for t in terms))

    @property
    def terms(self) -> tuple[str, ...]:
        """Every term the objective names, in order, without repeats."""
        seen: dict[str, None] = {}
        for key in self.keys:
            for t in key.terms:
                seen[t] = None
        return tuple(seen)

    def rank_key(self, values: Mapping[str, float | None], index: int) -> tuple[float | int, ...]:
        """The sort key of a composition: its key costs, then its index."""
        return (*(k.cost(values) for k in self.keys), index)

    def module_prefix(self) -> int:
        """How many leading keys depend only on the modules."""
        n = 0
        for key in self.keys:
            if not key.module_only:
                break
            n += 1
        return n

    def text(self) -> str:
        """E.g. ``price, then path_length`` (minus sign: larger is better)."""
        return ", then ".join(k.text() for k in self.keys) + ", then index"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: the keys as lists of [term, weight], and the text."""
        return {
            "keys": [[[t, w] for t, w in k.weights] for k in self.keys],
            "text": self.text(),
        }


def _valid() -> str:
    return ", ".join(TERMS)


def _check_term(term: Any, source: str, field: str) -> str:
    if not isinstance(term, str) or term not in TERMS:
        raise TaskError(source, field, f"unknown cost term {term!r}; valid terms: {_valid()}")
    return term


DEFAULT_OBJECTIVE: Objective = Objective.by("modules", "path_length")
"""The objective of a task file without ``[objective]``: fewest modules, then shortest path."""


def parse_objective(data: Any, source: str, field: str = "objective") -> Objective:
    """The objective of a task file's ``[objective]`` table (``weights`` and/or ``order``).

    Raises:
        TaskError: Unknown keys or terms, weights that are not finite positive numbers, or an
            empty objective; one line naming the field and what is valid.
    """
    if not isinstance(data, Mapping):
        raise TaskError(source, field, f"must be a table, got {type(data).__name__}")
    for key in data:
        if key not in ("weights", "order"):
            raise TaskError(source, f"{field}.{key}", "unknown key; valid keys: order, weights")
    keys: list[Key] = []
    weights = data.get("weights", {})
    if not isinstance(weights, Mapping):
        raise TaskError(source, f"{field}.weights", "must be a table of term = weight")
    pairs = []
    for term, weight in weights.items():
        where = f"{field}.weights.{term}"
        _check_term(term, source, where)
        if isinstance(weight, bool) or not isinstance(weight, int | float):
            raise TaskError(source, where, f"must be a number, got {weight!r}")
        if not math.isfinite(weight) or weight <= 0:
            raise TaskError(
                source,
                where,
                f"must be a finite number > 0, got {weight!r} (the sense is the term's)",
            )
        pairs.append((term, float(weight)))
    if pairs:
        keys.append(Key(tuple(pairs)))
    order = data.get("order", [])
    if not isinstance(order, list):
        raise TaskError(source, f"{field}.order", f"must be a list of term names, got {order!r}")
    for i, term in enumerate(order):
        keys.append(Key(((_check_term(term, source, f"{field}.order[{i}]"), 1.0),)))
    if not keys:
        raise TaskError(
            source, field, f"give order = [...] and/or weights = {{...}}; terms: {_valid()}"
        )
    return Objective(tuple(keys))


def module_terms(modules: Sequence[ModuleSpec]) -> dict[str, float | None]:
    """The module terms of a module sequence: price (None when a module has none), mass [kg],
    module count and DOF. Sums are exactly rounded (``math.fsum``), so they do not depend on
    the order of the modules."""
    prices = [m.price for m in modules]
    return {
        "price": None if None in prices else math.fsum(p for p in prices if p is not None),
        "mass": math.fsum(m.mass for m in modules),
        "modules": len(modules),
        "dof": sum(m.dof for m in modules),
    }


def missing_terms(modules: Iterable[ModuleSpec]) -> dict[str, list[str]]:
    """Module terms some modules lack: ``{"price": ["J2", ...]}`` (empty when all have all)."""
    lacking = [m.name for m in modules if m.price is None]
    return {"price": lacking} if lacking else {}


# --------------------------------------------------------------------------- ranking


class Ranked(NamedTuple):
    """One feasible composition in a ranking (a named tuple: rankings hold 10^5 of them).

    Attributes:
        rank: 1 for the best.
        index: Enumeration index k.
        name: Composition name.
        terms: Every term's value (None when unknown).
        key: The objective's key costs, most important first.
    """

    rank: int
    index: int  # type: ignore[assignment]  # the index k, over tuple.index
    name: str
    terms: Mapping[str, float | None]
    key: tuple[float, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: name, index, rank, then the terms."""
        return {"name": self.name, "index": self.index, "rank": self.rank, **self.terms}


@dataclass(frozen=True, eq=False)
class TermTable:
    """Term values of many compositions, in columns (the layout of the store's terms table).

    Attributes:
        index: (n,) enumeration indices.
        names: (n,) composition names.
        values: (n, len(TERMS)) term values in :data:`TERMS` order, NaN where unknown.
    """

    index: np.ndarray
    names: Sequence[str]
    values: np.ndarray

    @classmethod
    def of(cls, entries: Iterable[tuple[int, str, Mapping[str, float | None]]]) -> TermTable:
        """The table of (index, name, terms) entries."""
        rows = list(entries)
        values = np.array([[t.get(n) for n in TERMS] for _, _, t in rows], dtype=float)
        return cls(
            np.array([i for i, _, _ in rows], dtype=np.int64),
            [name for _, name, _ in rows],
            values.reshape(len(rows), len(TERMS)),
        )

    def costs(self, key: Key) -> np.ndarray:
        """The key's cost per composition, (n,): the arithmetic of :meth:`Key.cost`, in
        columns (a missing term makes it +inf)."""
        total = np.zeros(len(self.index))
        for term, weight in key.weights:
            value = self.values[:, _COLUMN[term]]
            cost = value if TERMS[term].sense == "min" else -value
            total = total + weight * np.where(np.isfinite(value), cost, np.inf)
        return total

    def terms(self, row: int) -> dict[str, float | None]:
        return {
            name: (None if math.isnan(v) else float(v))
            for name, v in zip(TERMS, self.values[row].tolist(), strict=True)
        }


_COLUMN = {name: i for i, name in enumerate(TERMS)}


class TermRow(Mapping[str, "float | None"]):
    """One composition's terms as a read-only mapping over a row of values in
    :data:`TERMS` order (NaN reads as None); built without a dict per row."""

    __slots__ = ("_values",)

    def __init__(self, values: Sequence[float]):
        self._values = values

    def __getitem__(self, term: str) -> float | None:
        value = self._values[_COLUMN[term]]
        return None if value != value else value

    def __iter__(self) -> Iterator[str]:
        return iter(TERMS)

    def __len__(self) -> int:
        return len(TERMS)

    def __repr__(self) -> str:
        return repr(dict(self))


def rank(
    entries: Iterable[tuple[int, str, Mapping[str, float | None]]] | TermTable,
    objective: Objective,
    limit: int | None = None,
) -> list[Ranked]:
    """Compositions best first by the objective, ties by index.

    Args:
        entries: The feasible compositions: (index, name, terms) entries, or a
            :class:`TermTable`.
        objective: The objective.
        limit: Keep only the best ``limit`` (all when None).
    """
    table = entries if isinstance(entries, TermTable) else TermTable.of(entries)
    columns = [table.costs(key) for key in objective.keys]
    order = np.lexsort((table.index, *reversed(columns)))  # the last key is the primary one
    if limit is not None:
        order = order[:limit]
    values = table.values[order].tolist()
    keys = np.stack(columns, axis=1)[order].tolist() if columns else [[]] * len(order)
    indices = table.index[order].tolist()
    return [
        Ranked(
            position + 1,
            indices[position],
            table.names[row],
            TermRow(values[position]),
            tuple(keys[position]),
        )
        for position, row in enumerate(order.tolist())
    ]


def check_terms_available(
    objective: Objective, missing: Mapping[str, Sequence[str]], source: str
) -> None:
    """Raise when the objective uses a module term that some modules lack (``missing`` maps a
    term to the modules without it, e.g. ``{"price": ["J2"]}``)."""
    for term in objective.terms:
        lacking = missing.get(term)
        if lacking:
            raise TaskError(
                source,
                "objective",
                f"term {term!r} needs a value on every module; {', '.join(lacking)} "
                f"{'has' if len(lacking) == 1 else 'have'} none (give <module ... price=...>)",
            )
