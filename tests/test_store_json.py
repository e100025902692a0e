"""A record's data as the store writes it: the fast path for lists of floats gives the JSON
that the element-by-element conversion gives, and so does the encoder that writes most
records without converting them first."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from synth.io.results import Record, record_row, to_json


def _reference(value: Any) -> Any:
    """to_json element by element (as it was before the fast path)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.floating | np.integer | np.bool_):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _reference(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_reference(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _value(rng: np.random.Generator, depth: int) -> Any:
    kind = int(rng.integers(0, 9 if depth < 3 else 5))
    if kind == 0:
        return float(rng.choice([rng.normal(), np.nan, np.inf, -np.inf, 0.0, -0.0]))
    if kind == 1:
        return int(rng.integers(-5, 5))
    if kind == 2:
        return np.float64(rng.normal()) if rng.random() < 0.5 else np.int64(3)
    if kind == 3:
        return "text"
    if kind == 4:
        return [float(x) for x in rng.normal(size=int(rng.integers(0, 6)))]
    if kind == 5:
        return rng.normal(size=(2, 3))
    if kind == 6:
        items = [_value(rng, depth + 1) for _ in range(int(rng.integers(0, 4)))]
        return tuple(items) if rng.random() < 0.3 else items
    if kind == 7 and rng.random() < 0.5:  # numpy scalars of other widths, int keys
        return {3: np.float32(rng.normal()), "b": np.bool_(True), "f": np.float64(2.5)}
    if kind == 7:
        floats = [float(x) for x in rng.normal(size=4)]
        floats[int(rng.integers(0, 4))] = float(rng.choice([np.nan, np.inf]))
        return floats
    return {f"k{i}": _value(rng, depth + 1) for i in range(int(rng.integers(0, 4)))}


def test_to_json_equals_the_element_by_element_conversion():
    rng = np.random.default_rng(2)
    for _ in range(500):
        value = {"data": _value(rng, 0), "q": [[0.5, -1.25], (1.0, float("nan"))]}
        ours, theirs = to_json(value), _reference(value)
        assert json.dumps(ours, allow_nan=False) == json.dumps(theirs, allow_nan=False)


def test_record_rows_equal_the_converted_json():
    """record_row's text is ``json.dumps(to_json(data))`` (compact) whether the encoder writes
    the data itself (finite floats, numpy values) or falls back on the conversion (a
    non-finite float, one in a numpy array); both kinds occur below."""
    rng = np.random.default_rng(4)
    fast = 0
    for k in range(500):
        data = {"stage": _value(rng, 0), "q": (np.arange(3.0), [0.5, np.float64(-1.25)])}
        if k % 7 == 0:  # a numpy NaN (written as NaN, as the conversion leaves it)
            data["nan"] = np.float64(np.nan)
        (*_, text) = record_row(Record(k, "B-J1-EE1", 1, "kinematics", False, "", data))
        assert text == json.dumps(to_json(data), separators=(",", ":"))
        fast += "NaN" not in text and "null" not in text
    assert 0 < fast < 500
