"""Module prices and the library's currency: parsing, errors, the module table."""

from __future__ import annotations

import pytest

from synth.exceptions import LibraryError, ModuleError
from synth.io.library_table import module_table
from synth.model.library import load_library
from synth.model.module import parse_module
from tests.utils import PAPER, small_library

J1 = (PAPER / "J1.xml").read_text()


def test_the_paper_library_has_prices_in_euro(library) -> None:
    assert library.currency == "EUR"
    assert {m.name: m.price for m in library} == {
        "B": 2500,
        "J1": 3200,
        "J2": 2600,
        "L1": 450,
        "L2": 300,
        "L3": 500,
        "EE1": 1500,
        "EE2": 1200,
    }
    table = module_table(library)
    assert "price [EUR]" in table and "mass [kg]" in table
    assert table.splitlines()[4].split()[-2:] == ["2", "3200"]  # J1: 2 kg, 3200


def test_a_module_without_price_has_none(tmp_path) -> None:
    spec = parse_module(tmp_path / "J1.xml", J1.replace(' price="3200"', ""))
    assert spec.price is None


@pytest.mark.parametrize(
    ("price", "says"),
    [("-5", "'price' must be >= 0"), ("cheap", "'price' must be an ASCII decimal number")],
)
def test_bad_prices_are_one_line_errors(tmp_path, price: str, says: str) -> None:
    with pytest.raises(ModuleError, match=says) as caught:
        parse_module(tmp_path / "J1.xml", J1.replace('price="3200"', f'price="{price}"'))
    assert 'J1.xml:3: <module name="J1">' in str(caught.value) and "\n" not in str(caught.value)


def test_library_currency_file(tmp_path) -> None:
    folder = tmp_path / "lib"
    small_library(folder, ("B", "J1", "L1", "EE1"))
    assert load_library(folder).currency == ""
    (folder / "library.toml").write_text('currency = "USD"\n')
    assert load_library(folder).currency == "USD"
    (folder / "library.toml").write_text('currency = "USD"\nvat = 0.2\n')
    with pytest.raises(
        LibraryError, match=r"library\.toml: vat: unknown key; valid keys: currency"
    ):
        load_library(folder)
    (folder / "library.toml").write_text("currency = 3\n")
    with pytest.raises(LibraryError, match="currency: must be a string"):
        load_library(folder)
