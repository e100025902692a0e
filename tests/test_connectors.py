"""Connector matching and the chain counter: brute force against the dynamic programme."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth.exceptions import CompositionError
from synth.model.composition import Enumeration
from synth.model.connectors import ChainCounter, ChainRules, Connector
from synth.model.library import shipped_libraries_root


@dataclass(frozen=True)
class Part:
    name: str
    kind: str
    dof: int
    in_connector: Connector
    out_connector: Connector


def test_genders_and_types_mate_as_timor_says():
    def c(t: str, g: str, size: tuple[float, ...] = (1.0,)) -> Connector:
        return Connector("c", "in", t, size, g)  # type: ignore[arg-type]

    assert c("a", "m").mates(c("a", "f")) and c("a", "f").mates(c("a", "m"))
    assert c("a", "h").mates(c("a", "h"))
    assert not c("a", "m").mates(c("a", "m")) and not c("a", "f").mates(c("a", "f"))
    assert not c("a", "h").mates(c("a", "m")) and not c("a", "f").mates(c("a", "h"))
    assert not c("a", "m").mates(c("b", "f"))
    assert not c("a", "m").mates(c("a", "f", (2.0,)))


def _valid(chain: tuple[Part, ...], rules: ChainRules) -> bool:
    """The rules, checked directly on a whole sequence (a second implementation)."""
    kinds = [p.kind for p in chain]
    if kinds[0] != "base" or kinds[-1] != "end_effector" or len(chain) < 2:
        return False
    if "base" in kinds[1:] or "end_effector" in kinds[:-1]:
        return False
    if any(not a.out_connector.mates(b.in_connector) for a, b in itertools.pairwise(chain)):
        return False
    if any(a.name in rules.before_end_effector for a in chain[:-2]):
        return False
    if not rules.min_dof <= sum(p.dof for p in chain) <= rules.max_dof:
        return False
    if kinds.count("joint") < rules.min_joint_modules:
        return False
    if rules.max_consecutive_links is not None:
        runs = "".join("L" if k == "link" else "." for k in kinds).split(".")
        if max(len(r) for r in runs) > rules.max_consecutive_links:
            return False
    return True


TYPES = ("a", "b")
GENDER = ("m", "f", "h")


@st.composite
def kits(draw: st.DrawFn) -> tuple[tuple[Part, ...], ChainRules]:
    connector = st.builds(
        lambda t, g, s: Connector("c", "f", t, (s,), g),
        st.sampled_from(TYPES),
        st.sampled_from(GENDER),
        st.sampled_from((1.0, 2.0)),
    )
    kinds = ["base", *draw(st.lists(st.sampled_from(("joint", "link")), min_size=1, max_size=4))]
    kinds += ["end_effector"] * draw(st.integers(1, 2))
    parts = []
    for i, kind in enumerate(kinds):
        dof = {"base": 0, "link": 0}.get(kind, draw(st.integers(0 if kind != "joint" else 1, 2)))
        parts.append(Part(f"P{i}", kind, dof, draw(connector), draw(connector)))
    names = [p.name for p in parts if p.kind in ("joint", "link")]
    rules = ChainRules(
        min_dof=draw(st.integers(1, 2)),
        max_dof=draw(st.integers(2, 4)),
        max_modules=draw(st.integers(2, 6)),
        max_consecutive_links=draw(st.none() | st.integers(0, 2)),
        min_joint_modules=draw(st.integers(0, 1)),
        before_end_effector=frozenset(draw(st.lists(st.sampled_from(names), max_size=1))),
    )
    return tuple(parts), rules


@settings(max_examples=60, deadline=None)
@given(kits())
def test_dynamic_programme_equals_brute_force(kit):
    parts, rules = kit
    counter = ChainCounter(parts, rules)
    assert rules.max_modules is not None
    brute = [
        tuple(parts.index(p) for p in chain)
        for n in range(2, rules.max_modules + 1)
        for chain in itertools.product(parts, repeat=n)
        if _valid(chain, rules)
    ]  # by length, then lexicographic in library order: the enumeration's order
    assert counter.size == len(brute)
    assert list(counter) == brute
    for k, chain in enumerate(brute, start=1):
        assert counter.unrank(k) == chain
        if k % 7 == 1 or k == len(brute):
            assert list(counter.chains_from(k)) == brute[k - 1 :]
        assert counter.rank(counter.check([parts[i].name for i in chain])) == k


def test_paper_library_is_eq_2_in_the_product_order(library):
    """The connector enumeration of the paper's library is eq. (2)'s, in the old order."""
    assert len(Enumeration(library, 2, 6)) == 18660
    lib = library
    old = []
    for i in range(1, 4):
        slots = [lib.bases, *([lib.joints, lib.links] * i), lib.end_effectors]
        old += [
            "-".join(m.name for m in chain)
            for chain in itertools.product(*slots)
            if 2 <= sum(m.dof for m in chain) <= 4
        ]
    assert [c.name for c in Enumeration(lib, 2, 4)] == old


def test_rules_are_enforced_and_named():
    improv = Enumeration(_kit("improv"), 2, 6)
    with pytest.raises(CompositionError, match="nothing attaches after the end effector L3"):
        improv.parse("base-PB21-L3-PB21-L3")
    with pytest.raises(CompositionError, match="link module"):
        improv.parse("base-L1-L2-PB21-L3")  # two links in a row
    with pytest.raises(CompositionError, match="ends with an end effector"):
        improv.parse("base-PB21")
    with pytest.raises(CompositionError, match="outside the range"):
        Enumeration(_kit("improv"), 2, 2).parse("base-PB21-PB22-L3")


def test_a_mismatch_names_both_connectors():
    m, f = Connector("out", "out", "a", (1.0,), "m"), Connector("in", "in", "a", (2.0,), "f")
    parts = (Part("B", "base", 0, f, m), Part("E", "end_effector", 1, f, m))
    counter = ChainCounter(parts, ChainRules(min_joint_modules=0))
    assert counter.size == 0
    with pytest.raises(CompositionError, match=r"out connector \(out: a \[1\] m\) does not mate"):
        counter.check(["B", "E"])


def test_unbounded_links_are_refused():
    loop = Connector("c", "f", "a", (), "h")
    parts = (
        Part("B", "base", 0, loop, loop),
        Part("L", "link", 0, loop, loop),
        Part("E", "end_effector", 0, loop, loop),
    )
    with pytest.raises(CompositionError, match="without end"):
        ChainCounter(parts, ChainRules(min_joint_modules=0))
    bounded = ChainCounter(parts, ChainRules(min_joint_modules=0, max_consecutive_links=3))
    assert bounded.size == 0  # no DOF: nothing within [1, 6]


def test_before_end_effector():
    parts = list(_kit("timor_primitives"))
    rules = replace(ChainRules(min_dof=1, max_dof=2), max_consecutive_links=1, max_modules=6)
    free = ChainCounter(parts, rules)
    only = ChainCounter(parts, replace(rules, before_end_effector=frozenset({"i_45"})))
    assert only.size < free.size
    names = ["Base", "J2", "i_45", "J2", "eef"]
    free.check(names)
    with pytest.raises(CompositionError, match="only directly before the end effector"):
        only.check(names)


def _kit(name: str):
    from synth.model.library import load_library

    return load_library(shipped_libraries_root() / name)


@pytest.mark.parametrize("links", [0, 1, 2])
def test_improv_count_equals_brute_force(links):
    """IMPROV's chains of at most 4 modules: the counter against every module sequence."""
    parts = tuple(_kit("improv"))
    rules = ChainRules(min_dof=1, max_dof=6, max_modules=4, max_consecutive_links=links)
    brute = sum(
        _valid(chain, rules)  # type: ignore[arg-type]
        for n in range(2, 5)
        for chain in itertools.product(parts, repeat=n)
    )
    assert ChainCounter(parts, rules).size == brute
    assert brute > 0
