"""A record's data as the store writes it: the fast path for lists of floats gives the JSON
that the element-by-element conversion gives."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from synth.io.results import to_json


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
