"""Compositions: the serial structures of eq. (2), enumerated lazily in a fixed order.

A composition is ``Base - Joint - Link - ... - Joint - Link - End effector`` with ``i >= 1``
joint-link pairs. Its DOF is ``i`` plus the end effector's DOF. The enumeration order is:
by number of pairs ``i`` ascending; within one ``i``, the product order of
``(base, joint_1, link_1, ..., joint_i, link_i, end_effector)`` over the library order, the
last position varying fastest. Indices ``k`` run from 1 to N.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property

from synth.exceptions import CompositionError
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

    @property
    def name(self) -> str:
        """Readable name: module names joined by ``-``, e.g. ``B-J1-L1-J1-L3-EE2``."""
        return SEPARATOR.join(m.name for m in self.modules)

    @property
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

    Iterating is lazy (one composition at a time); ``len`` and ``at`` are closed-form.

    Attributes:
        library: The module library.
        min_dof: Smallest DOF, inclusive (>= 1).
        max_dof: Largest DOF, inclusive.
    """

    library: ModuleLibrary
    min_dof: int = 2
    max_dof: int = 6

    def __post_init__(self) -> None:
        if self.min_dof < 1 or self.max_dof < self.min_dof:
            raise CompositionError(
                f"DOF range [{self.min_dof}, {self.max_dof}] is empty; give 1 <= min_dof <= max_dof"
            )

    @cached_property
    def _blocks(self) -> tuple[tuple[int, tuple[ModuleSpec, ...], int], ...]:
        """Per number of pairs i: (i, end effectors allowed, count), in order."""
        lib = self.library
        b, j, n_links = len(lib.bases), len(lib.joints), len(lib.links)
        blocks = []
        for i in range(1, self.max_dof + 1):
            ees = tuple(e for e in lib.end_effectors if self.min_dof <= i + e.dof <= self.max_dof)
            if ees:
                blocks.append((i, ees, b * (j * n_links) ** i * len(ees)))
        return tuple(blocks)

    def counts_by_dof(self) -> dict[int, int]:
        """Number of compositions per DOF (the terms of eq. 2, split by end effector DOF)."""
        lib = self.library
        b, j, n_links = len(lib.bases), len(lib.joints), len(lib.links)
        counts: dict[int, int] = {}
        for i, ees, _ in self._blocks:
            for e in ees:
                counts[i + e.dof] = counts.get(i + e.dof, 0) + b * (j * n_links) ** i
        return dict(sorted(counts.items()))

    @cached_property
    def size(self) -> int:
        """Eq. (2): N = sum_i b * j^i * l^i * e (per end effector DOF); any size."""
        return sum(count for _, _, count in self._blocks)

    def __len__(self) -> int:
        """N, when it fits a machine integer (see :attr:`size`)."""
        return self.size

    def __iter__(self) -> Iterator[Composition]:
        lib = self.library
        k = 0
        for i, ees, _ in self._blocks:
            slots: list[Sequence[ModuleSpec]] = [lib.bases]
            slots += [lib.joints, lib.links] * i
            slots.append(ees)
            for modules in itertools.product(*slots):
                k += 1
                yield Composition(k, modules)

    def at(self, index: int) -> Composition:
        """The composition with index k (1-based), computed without enumerating."""
        if not 1 <= index <= self.size:
            raise CompositionError(f"index {index} is out of range; valid: 1 to {self.size}")
        lib = self.library
        rest = index - 1
        for i, ees, count in self._blocks:
            if rest >= count:
                rest -= count
                continue
            slots: list[Sequence[ModuleSpec]] = [lib.bases]
            slots += [lib.joints, lib.links] * i
            slots.append(ees)
            picks = []
            for slot in reversed(slots):
                rest, r = divmod(rest, len(slot))
                picks.append(slot[r])
            return Composition(index, tuple(reversed(picks)))
        raise AssertionError("unreachable")  # pragma: no cover

    def index_of(self, modules: Sequence[ModuleSpec]) -> int:
        """The enumeration index k of a module sequence, or 0 when it is outside the DOF range."""
        lib = self.library
        i = (len(modules) - 2) // 2
        offset = 0
        for block_i, ees, count in self._blocks:
            if block_i != i:
                offset += count
                continue
            slots: list[Sequence[ModuleSpec]] = [lib.bases]
            slots += [lib.joints, lib.links] * i
            slots.append(ees)
            if modules[-1] not in ees:
                return 0
            rank = 0
            for slot, module in zip(slots, modules, strict=True):
                rank = rank * len(slot) + slot.index(module)
            return offset + rank + 1
        return 0

    def parse(self, name: str) -> Composition:
        """The composition named ``name`` (e.g. ``B-J1-L1-J1-L3-EE2``), with its index.

        Raises:
            CompositionError: An unknown module, a wrong structure, or a DOF outside the range.
        """
        composition = parse_composition(name, self.library)
        index = self.index_of(composition.modules)
        if index == 0:
            raise CompositionError(
                f"{name!r} has {composition.dof} DOF, outside the range "
                f"[{self.min_dof}, {self.max_dof}]"
            )
        return Composition(index, composition.modules)


def count_compositions(library: ModuleLibrary, min_dof: int = 2, max_dof: int = 6) -> int:
    """Eq. (2): the number of compositions of ``library`` with DOF in [min_dof, max_dof]."""
    return len(Enumeration(library, min_dof, max_dof))


def parse_composition(name: str, library: ModuleLibrary) -> Composition:
    """Parse a composition name into modules (index 0), checking the structure.

    Raises:
        CompositionError: Names an unknown module or breaks
            ``Base - (Joint - Link)+ - End effector``.
    """
    parts = name.strip().split(SEPARATOR)
    unknown = [p for p in parts if p not in library]
    if unknown:
        raise CompositionError(
            f"{name!r}: unknown module {unknown[0]!r}; library "
            f"{library.name!r} has {', '.join(library.modules)}"
        )
    modules = tuple(library[p] for p in parts)
    expected = ["base"] + ["joint", "link"] * max(1, (len(parts) - 2) // 2) + ["end_effector"]
    kinds = [m.kind for m in modules]
    if len(parts) < 4 or len(parts) % 2 or kinds != expected:
        shown = "-".join(kinds)
        raise CompositionError(
            f"{name!r} is {shown}; a composition is base-(joint-link)"
            "...-end_effector with at least one joint-link pair"
        )
    return Composition(0, modules)
