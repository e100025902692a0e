"""Compositions: serial chains whose connectors match, enumerated lazily in a fixed order.

A composition is a base, intermediate modules and an end effector, each module's out connector
mating with the next one's in connector, within the library's rules
(:class:`~synth.model.connectors.ChainRules`, ``library.toml``) and a DOF range. The order is
by number of modules, then lexicographic in library order (the base varying slowest, the end
effector fastest); indices ``k`` run from 1 to N. Counting, ``at(k)`` and ``index_of`` use the
dynamic programme of :class:`~synth.model.connectors.ChainCounter`, never a list.

For the paper's library (implicit connectors) the compositions are eq. (2)'s
``Base - Joint - Link - ... - Joint - Link - End effector`` with ``i >= 1`` joint-link pairs,
ordered by ``i``, then by the product order of ``(base, joint_1, link_1, ..., end_effector)``
with the last position fastest: the same order, and N is eq. (2)'s closed form.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

from synth.exceptions import CompositionError
from synth.model.connectors import ChainCounter, ChainRules
from synth.model.library import ModuleLibrary
from synth.model.module import ModuleSpec

SEPARATOR = "-"


@dataclass(frozen=True)
class Composition:
    """One serial composition of modules.

    Attributes:
        index: Its position k in the enumeration (1-based), or 0 when built outside one.
        modules: The module specs from base to end effector.
    """

    index: int
    modules: tuple[ModuleSpec, ...]

    @cached_property  # read by every stage, the seeds and the store (the fields are frozen)
    def name(self) -> str:
        """Readable name: module names joined by ``-``, e.g. ``B-J1-L1-J1-L3-EE2``."""
        return SEPARATOR.join(m.name for m in self.modules)

    @cached_property
    def dof(self) -> int:
        """Degrees of freedom: joint modules plus the end effector's."""
        return sum(m.dof for m in self.modules)

    @property
    def pairs(self) -> int:
        """Number of joint-link pairs."""
        return (len(self.modules) - 2) // 2

    @property
    def reach_length(self) -> float:
        """Eq. (3): the sum of the module lengths, prismatic joints at their maximum [m]."""
        return sum(m.length for m in self.modules)

    def __str__(self) -> str:
        return self.name

    def __repr__(self) -> str:
        return f"Composition(index={self.index}, name={self.name!r})"


@dataclass(frozen=True)
class Enumeration:
    """All compositions of a library within a DOF range, in enumeration order.

    Iterating is lazy (one composition at a time); ``len``, ``at`` and ``index_of`` count
    without enumerating (the connector graph's dynamic programme).

    Attributes:
        library: The module library (its ``rules`` beyond the DOF range apply).
        min_dof: Smallest DOF, inclusive (>= 1).
        max_dof: Largest DOF, inclusive.
    """

    library: ModuleLibrary
    min_dof: int = 2
    max_dof: int = 6

    def __post_init__(self) -> None:
        self.rules  # noqa: B018 - validates the range

    @cached_property
    def rules(self) -> ChainRules:
        """The library's rules with this DOF range."""
        return replace(self.library.rules, min_dof=self.min_dof, max_dof=self.max_dof)

    @cached_property
    def _counter(self) -> ChainCounter:
        return ChainCounter(tuple(self.library), self.rules)

    @cached_property
    def _blocks(self) -> tuple[tuple[int, tuple[ModuleSpec, ...], int], ...]:
        """Per number of pairs i of the paper's grammar: (i, end effectors allowed, count).

        Raises:
            CompositionError: The library declares connectors (no joint-link slots).
        """
        lib = self.library
        if not lib.paper_grammar:
            raise CompositionError(
                f"library {lib.name!r} declares connectors; this needs the paper's grammar "
                "of joint-link pairs"
            )
        b, j, n_links = len(lib.bases), len(lib.joints), len(lib.links)
        blocks = []
        for i in range(1, self.max_dof + 1):
            ees = tuple(e for e in lib.end_effectors if self.min_dof <= i + e.dof <= self.max_dof)
            if ees:
                blocks.append((i, ees, b * (j * n_links) ** i * len(ees)))
        return tuple(blocks)

    def counts_by_dof(self) -> dict[int, int]:
        """Number of compositions per DOF (for the paper, the terms of eq. 2)."""
        parts = tuple(self.library)
        counts = {}
        for dof in range(self.min_dof, self.max_dof + 1):
            rules = replace(self.rules, min_dof=dof, max_dof=dof)
            count = ChainCounter(parts, rules).size
            if count:
                counts[dof] = count
        return counts

    @cached_property
    def size(self) -> int:
        """N, the number of compositions; any size."""
        return self._counter.size

    def __len__(self) -> int:
        """N, when it fits a machine integer (see :attr:`size`)."""
        return self.size

    def _modules(self, chain: Sequence[int]) -> tuple[ModuleSpec, ...]:
        parts = self._counter.parts
        return tuple(parts[i] for i in chain)  # type: ignore[misc]

    def __iter__(self) -> Iterator[Composition]:
        for k, chain in enumerate(self._counter, start=1):
            yield Composition(k, self._modules(chain))

    def at(self, index: int) -> Composition:
        """The composition with index k (1-based), computed without enumerating."""
        return Composition(index, self._modules(self._counter.unrank(index)))

    def run(self, first: int, last: int) -> list[Composition]:
        """The compositions with indices ``first`` to ``last`` (1-based, inclusive), in
        order: one :meth:`at`, then a step per composition (about 10 times cheaper)."""
        chains = self._counter.chains_from(first)
        return [
            Composition(k, self._modules(chain))
            for k, chain in zip(range(first, last + 1), chains, strict=False)
        ]

    def index_of(self, modules: Sequence[ModuleSpec]) -> int:
        """The enumeration index k of a module sequence, or 0 when it is not a composition
        of this enumeration (connectors, rules or DOF range)."""
        names = [m.name for m in modules]
        if any(self.library.modules.get(n) is not m for n, m in zip(names, modules, strict=True)):
            return 0
        try:
            chain = self._counter.check(names)
        except CompositionError:
            return 0
        return self._counter.rank(chain)

    def parse(self, name: str) -> Composition:
        """The composition named ``name`` (e.g. ``B-J1-L1-J1-L3-EE2``), with its index.

        Raises:
            CompositionError: An unknown module, a wrong structure, connectors that do not
                mate, a broken rule or a DOF outside the range.
        """
        composition = parse_composition(name, self.library)
        chain = self._counter.check([m.name for m in composition.modules])
        return Composition(self._counter.rank(chain), composition.modules)


def count_compositions(library: ModuleLibrary, min_dof: int = 2, max_dof: int = 6) -> int:
    """The number of compositions of ``library`` with DOF in [min_dof, max_dof] (eq. 2 for
    the paper's library)."""
    return len(Enumeration(library, min_dof, max_dof))


def parse_composition(name: str, library: ModuleLibrary) -> Composition:
    """Parse a composition name into modules (index 0), checking the structure, the
    connectors and the library's rules other than the DOF range.

    Raises:
        CompositionError: Names an unknown module, breaks the paper's
            ``Base - (Joint - Link)+ - End effector`` (for its library), joins connectors
            that do not mate or breaks a rule.
    """
    parts = name.strip().split(SEPARATOR)
    unknown = [p for p in parts if p not in library]
    if unknown:
        raise CompositionError(
            f"{name!r}: unknown module {unknown[0]!r}; library "
            f"{library.name!r} has {', '.join(library.modules)}"
        )
    modules = tuple(library[p] for p in parts)
    if library.paper_grammar:
        expected = ["base"] + ["joint", "link"] * max(1, (len(parts) - 2) // 2) + ["end_effector"]
        kinds = [m.kind for m in modules]
        if len(parts) < 4 or len(parts) % 2 or kinds != expected:
            shown = "-".join(kinds)
            raise CompositionError(
                f"{name!r} is {shown}; a composition is base-(joint-link)"
                "...-end_effector with at least one joint-link pair"
            )
    dof = sum(m.dof for m in modules)
    longest = library.rules.max_modules or max(2, len(parts))
    rules = replace(library.rules, min_dof=1, max_dof=max(1, dof), max_modules=longest)
    ChainCounter(tuple(library), rules).check(parts)
    return Composition(0, modules)
