"""Connectors, and the serial chains whose connections match, counted without enumerating.

A module has an *in* connector (proximal, towards the base) and an *out* connector (distal);
the out connector of one module mates with the in connector of the next when their types and
sizes are equal and their genders are male and female, or both hermaphroditic (Timor's rule).
A chain runs from a base to an end effector through any number of intermediate modules.

:class:`ChainCounter` counts the chains that satisfy a :class:`ChainRules` by dynamic
programming over the connector graph: the number of ways to finish a chain depends only on
the last module, the DOF so far, the current run of links, whether a joint module has been
placed and how many modules are still to come, so each count is computed once. The chains are
ordered by length, then lexicographically in library order (the first module varying
slowest); :meth:`ChainCounter.unrank` and :meth:`ChainCounter.rank` map between that order's
1-based index and the module sequence in a few lookups per position.

The paper's grammar ``B-(J-L)+-EE`` is the special case of its implicit connectors
(:func:`paper_connectors`) with at least one joint module: its count is eq. (2).
"""

from __future__ import annotations

import bisect
import functools
import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple, Protocol, get_args

from synth.exceptions import CompositionError

Gender = Literal["m", "f", "h"]
GENDERS: tuple[Gender, ...] = get_args(Gender)
BASE_TYPE = "base"
"""Type of a base's in connector (Timor's convention: it attaches to the world)."""
EEF_TYPE = "eef"
"""Type of an end effector's out connector (Timor's convention: the TCP)."""


@dataclass(frozen=True)
class Connector:
    """One connector of a module.

    Attributes:
        name: The connector's name within its module.
        frame: The link (without prefix) whose frame is the connector's pose. synth's
            convention: the z axis points along the chain, away from the base, and the in
            frame of a module coincides with the out frame of the module before it.
        type: The mechanical interface, e.g. ``"schunk"``; only equal types mate.
        size: The interface's size parameters (units by type); only equal sizes mate.
        gender: ``"m"`` (male), ``"f"`` (female) or ``"h"`` (hermaphroditic).
    """

    name: str
    frame: str
    type: str
    size: tuple[float, ...] = ()
    gender: Gender = "h"

    def mates(self, other: Connector) -> bool:
        """True when ``other`` can attach to this connector: equal type and size, genders
        male-female or hermaphroditic-hermaphroditic."""
        if self.type != other.type or self.size != other.size:
            return False
        if "h" in (self.gender, other.gender):
            return self.gender == other.gender
        return self.gender != other.gender


_PAPER_TYPES = {"joint": ("paper_joint", "paper_link"), "link": ("paper_link", "paper_joint")}


def paper_connectors(kind: str, in_frame: str, out_frame: str) -> tuple[Connector, Connector]:
    """The implicit (in, out) connectors of a module file that declares none.

    They encode the paper's grammar: a base's out and a link's out take a joint or an end
    effector (type ``paper_joint``), a joint's out takes a link (``paper_link``); a base's
    in connector has type ``base`` and an end effector's out connector type ``eef``. With
    at least one joint module per chain, the chains are eq. (2)'s ``B-(J-L)+-EE``.
    """
    if kind == "base":
        types = (BASE_TYPE, "paper_joint")
    elif kind == "end_effector":
        types = ("paper_joint", EEF_TYPE)
    else:
        types = _PAPER_TYPES[kind]
    return (
        Connector("in", in_frame, types[0], (), "f"),
        Connector("out", out_frame, types[1], (), "m"),
    )


@dataclass(frozen=True)
class ChainRules:
    """Which connector-matching chains count as compositions.

    Attributes:
        min_dof: Smallest DOF of a chain, inclusive (>= 1).
        max_dof: Largest DOF, inclusive.
        max_modules: Most modules in a chain, base and end effector included; None derives
            the bound from the DOF range and the links' runs (an error when they are
            unbounded).
        max_consecutive_links: Most link modules (kind ``link``) in a row anywhere in the
            chain; None for no limit beyond what the connectors allow.
        min_joint_modules: Fewest joint modules (kind ``joint``) in a chain; the paper's
            grammar needs 1.
        before_end_effector: Modules allowed only directly before the end effector
            (extensions, tool changers).
    """

    min_dof: int = 1
    max_dof: int = 6
    max_modules: int | None = None
    max_consecutive_links: int | None = None
    min_joint_modules: int = 1
    before_end_effector: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if self.min_dof < 1 or self.max_dof < self.min_dof:
            raise CompositionError(
                f"DOF range [{self.min_dof}, {self.max_dof}] is empty; give 1 <= min_dof <= max_dof"
            )
        for name, value, low in (
            ("max_modules", self.max_modules, 2),
            ("max_consecutive_links", self.max_consecutive_links, 0),
        ):
            if value is not None and value < low:
                raise CompositionError(f"{name} must be >= {low}, got {value}")
        if self.min_joint_modules < 0:
            raise CompositionError(f"min_joint_modules must be >= 0, got {self.min_joint_modules}")


class Part(Protocol):
    """What the counter needs of a module (a :class:`~synth.model.module.ModuleSpec`)."""

    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def in_connector(self) -> Connector: ...
    @property
    def out_connector(self) -> Connector: ...


State = tuple[int, int, int, int]
"""(last module, DOF so far, links in a row at the end, joint modules placed, capped)."""


class _Branches(NamedTuple):
    picks: tuple[int, ...]
    states: tuple[State, ...]
    totals: tuple[int, ...]


class ChainCounter:
    """The chains of a module list (in library order) under a rule set, by index.

    Args:
        parts: The modules, in library order (the order of the enumeration).
        rules: The rules.

    Raises:
        CompositionError: The chains' length is unbounded (a cycle of links and no
            ``max_modules`` or ``max_consecutive_links``).
    """

    def __init__(self, parts: Sequence[Part], rules: ChainRules):
        self.parts = tuple(parts)
        self.rules = rules
        self._position = {p.name: i for i, p in enumerate(self.parts)}
        self._bases = tuple(i for i, p in enumerate(self.parts) if p.kind == "base")
        self._next = tuple(self._successors(i) for i in range(len(self.parts)))
        self.max_modules = self._bound()
        self._memo: dict[tuple[State, int], int] = {}
        self._branches: dict[tuple[State | None, int], _Branches] = {}

    @functools.cached_property
    def _lengths(self) -> tuple[tuple[int, int], ...]:
        """(number of modules, number of chains) for every length up to the bound."""
        return tuple((n, self.count_of_length(n)) for n in range(2, self.max_modules + 1))

    def count_of_length(self, n: int) -> int:
        """The number of chains of exactly ``n`` modules."""
        return sum(self.completions(self._start(b), n - 1) for b in self._bases)

    @functools.cached_property
    def size(self) -> int:
        """The number of chains (computed on first use)."""
        return sum(count for _, count in self._lengths)

    # ------------------------------------------------------------------ graph

    def _successors(self, i: int) -> tuple[int, ...]:
        part = self.parts[i]
        if part.kind == "end_effector":
            return ()
        last = part.name in self.rules.before_end_effector
        return tuple(
            j
            for j, other in enumerate(self.parts)
            if other.kind != "base"
            and (not last or other.kind == "end_effector")
            and part.out_connector.mates(other.in_connector)
        )

    def _bound(self) -> int:
        if self.rules.max_modules is not None:
            return self.rules.max_modules
        run = self._longest_link_run()
        if self.rules.max_consecutive_links is not None:
            run = min(run, self.rules.max_consecutive_links)
        moving = self.rules.max_dof  # every joint module adds >= 1 DOF
        return 2 + moving + (moving + 1) * run

    def _longest_link_run(self) -> int:
        links = [i for i, p in enumerate(self.parts) if p.kind == "link"]
        longest: dict[int, int] = {}
        active: set[int] = set()

        def depth(i: int) -> int:
            if i in longest:
                return longest[i]
            if i in active:
                if self.rules.max_consecutive_links is not None:
                    return self.rules.max_consecutive_links
                raise CompositionError(
                    f"links can follow each other without end (through {self.parts[i].name}); "
                    "set max_modules or max_consecutive_links in the library's library.toml"
                )
            active.add(i)
            nxt = [j for j in self._next[i] if self.parts[j].kind == "link"]
            value = 1 + max((depth(j) for j in nxt), default=0)
            active.discard(i)
            longest[i] = value
            return value

        return max((depth(i) for i in links), default=0)

    # ------------------------------------------------------------------ counting

    def _start(self, i: int) -> State:
        return self._step(None, i)

    def _step(self, state: State | None, j: int) -> State:
        part = self.parts[j]
        dof, run, joints = (0, 0, 0) if state is None else state[1:]
        run = run + 1 if part.kind == "link" else 0
        joints = min(joints + (part.kind == "joint"), self.rules.min_joint_modules)
        return (j, dof + part.dof, run, joints)

    def _allowed(self, state: State) -> bool:
        limit = self.rules.max_consecutive_links
        return state[1] <= self.rules.max_dof and (limit is None or state[2] <= limit)

    def completions(self, state: State, remaining: int) -> int:
        """The number of ways to finish a chain from ``state`` with exactly ``remaining``
        more modules."""
        key = (state, remaining)
        found = self._memo.get(key)
        if found is not None:
            return found
        last, dof, _, joints = state
        if remaining == 0:
            count = int(
                self.parts[last].kind == "end_effector"
                and self.rules.min_dof <= dof <= self.rules.max_dof
                and joints >= self.rules.min_joint_modules
            )
        else:
            count = 0
            for j in self._next[last]:
                after = self._step(state, j)
                if self._allowed(after):
                    count += self.completions(after, remaining - 1)
        self._memo[key] = count
        return count

    def _branch(self, state: State | None, remaining: int) -> _Branches:
        """The modules that may follow ``state`` with ``remaining`` more after them: their
        positions, states and cumulative completion counts (cached)."""
        key = (state, remaining)
        found = self._branches.get(key)
        if found is not None:
            return found
        options = self._bases if state is None else self._next[state[0]]
        picks, states, totals = [], [], []
        total = 0
        for j in options:
            after = self._step(state, j)
            count = self.completions(after, remaining) if self._allowed(after) else 0
            if count:
                total += count
                picks.append(j)
                states.append(after)
                totals.append(total)
        branches = _Branches(tuple(picks), tuple(states), tuple(totals))
        self._branches[key] = branches
        return branches

    def counts_by_length(self) -> dict[int, int]:
        """Number of chains per number of modules (lengths with none left out)."""
        return {n: c for n, c in self._lengths if c}

    # ------------------------------------------------------------------ order

    def unrank(self, index: int) -> tuple[int, ...]:
        """The module positions of the chain with 1-based ``index``.

        Raises:
            CompositionError: ``index`` is outside 1 to :attr:`size`.
        """
        if not 1 <= index <= self.size:
            raise CompositionError(f"index {index} is out of range; valid: 1 to {self.size}")
        rest = index - 1
        for n, count in self._lengths:
            if rest >= count:
                rest -= count
                continue
            chosen: list[int] = []
            state: State | None = None
            for position in range(n):
                branches = self._branch(state, n - 1 - position)
                k = bisect.bisect_right(branches.totals, rest)
                rest -= branches.totals[k - 1] if k else 0
                chosen.append(branches.picks[k])
                state = branches.states[k]
            return tuple(chosen)
        raise AssertionError("unreachable")  # pragma: no cover

    def chains_from(self, index: int) -> Iterator[tuple[int, ...]]:
        """The chains with 1-based indices ``index``, ``index + 1``, ... to the last, lazily:
        :meth:`unrank` once, then a step to the next chain changes the last position that
        has a further branch and takes the first branch after it (an odometer over the
        cached branches; a few microseconds a chain instead of a bisection per position).

        Raises:
            CompositionError: ``index`` is outside 1 to :attr:`size`.
        """
        chain = list(self.unrank(index))
        lengths = [n for n, count in self._lengths if count]
        at = lengths.index(len(chain))
        stack: list[_Branches] = []
        ks: list[int] = []
        state: State | None = None
        for position, j in enumerate(chain):
            branches = self._branch(state, len(chain) - 1 - position)
            stack.append(branches)
            ks.append(branches.picks.index(j))
            state = branches.states[ks[-1]]
        while True:
            yield tuple(chain)
            position = len(stack) - 1
            while position >= 0 and ks[position] + 1 == len(stack[position].picks):
                position -= 1
            if position < 0:  # the last chain of this length: the first of the next
                at += 1
                if at == len(lengths):
                    return
                state, stack, ks, chain = None, [], [], [0] * lengths[at]
            else:
                ks[position] += 1
                chain[position] = stack[position].picks[ks[position]]
                if position == len(stack) - 1:
                    continue
                state = stack[position].states[ks[position]]
                del stack[position + 1 :], ks[position + 1 :]
            for after in range(len(stack), len(chain)):
                branches = self._branch(state, len(chain) - 1 - after)
                stack.append(branches)
                ks.append(0)
                chain[after] = branches.picks[0]
                state = branches.states[0]

    def check(self, names: Sequence[str]) -> tuple[int, ...]:
        """The module positions of a chain given by module names, checked against the
        connectors and the rules.

        Raises:
            CompositionError: An unknown module, a connection that does not match, or a
                broken rule, named.
        """
        shown = "-".join(names)
        unknown = [n for n in names if n not in self._position]
        if unknown:
            raise CompositionError(
                f"{shown!r}: unknown module {unknown[0]!r}; valid: "
                + ", ".join(p.name for p in self.parts)
            )
        chain = tuple(self._position[n] for n in names)
        if len(chain) < 2 or self.parts[chain[0]].kind != "base":
            raise CompositionError(f"{shown!r}: a composition starts with a base module")
        if self.parts[chain[-1]].kind != "end_effector":
            raise CompositionError(f"{shown!r}: a composition ends with an end effector")
        if len(chain) > self.max_modules:
            raise CompositionError(
                f"{shown!r} has {len(chain)} modules; at most {self.max_modules}"
            )
        state = self._start(chain[0])
        for a, b in itertools.pairwise(chain):
            if b not in self._next[a]:
                raise CompositionError(f"{shown!r}: {self._why_not(a, b)}")
            state = self._step(state, b)
            limit = self.rules.max_consecutive_links
            if limit is not None and state[2] > limit:
                raise CompositionError(
                    f"{shown!r}: more than {limit} link module(s) in a row (max_consecutive_links)"
                )
        if not self.rules.min_dof <= state[1] <= self.rules.max_dof:
            raise CompositionError(
                f"{shown!r} has {state[1]} DOF, outside the range "
                f"[{self.rules.min_dof}, {self.rules.max_dof}]"
            )
        if state[3] < self.rules.min_joint_modules:
            raise CompositionError(
                f"{shown!r}: a composition has at least {self.rules.min_joint_modules} "
                "joint module(s)"
            )
        return chain

    def _why_not(self, a: int, b: int) -> str:
        first, second = self.parts[a], self.parts[b]
        if first.kind == "end_effector":
            return f"nothing attaches after the end effector {first.name}"
        if second.kind == "base":
            return f"a base ({second.name}) can only come first"
        if first.name in self.rules.before_end_effector:
            return f"{first.name} is allowed only directly before the end effector"
        out, into = first.out_connector, second.in_connector
        return (
            f"{first.name}'s out connector ({_show(out)}) does not mate with "
            f"{second.name}'s in connector ({_show(into)})"
        )

    def rank(self, chain: Sequence[int]) -> int:
        """The 1-based index of a valid chain (see :meth:`check`)."""
        n = len(chain)
        index = 1 + sum(self.count_of_length(m) for m in range(2, n))
        state: State | None = None
        for position, pick in enumerate(chain):
            branches = self._branch(state, n - 1 - position)
            k = branches.picks.index(pick)
            index += branches.totals[k - 1] if k else 0
            state = branches.states[k]
        return index

    def __iter__(self) -> Iterator[tuple[int, ...]]:
        """Every chain in index order, depth first (lazy)."""
        for n, count in self._lengths:
            if count:
                yield from self._walk(n, None, (), self._bases)

    def _walk(
        self, n: int, state: State | None, prefix: tuple[int, ...], options: Sequence[int]
    ) -> Iterator[tuple[int, ...]]:
        left = n - 1 - len(prefix)
        for j in options:
            after = self._step(state, j)
            if not self._allowed(after) or not self.completions(after, left):
                continue
            chain = (*prefix, j)
            if left == 0:
                yield chain
            else:
                yield from self._walk(n, after, chain, self._next[j])


def _show(connector: Connector) -> str:
    size = ",".join(f"{s:g}" for s in connector.size)
    return (
        f"{connector.name}: {connector.type}"
        + (f" [{size}]" if size else "")
        + (f" {connector.gender}")
    )
