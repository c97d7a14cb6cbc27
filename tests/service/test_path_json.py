"""The compiled path renderer writes the JSON that dict building + orjson wrote."""

from __future__ import annotations

import json

import numpy as np
import orjson
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from service.path_json import POINT_KEYS, render_paths


def _parsed(table: np.ndarray) -> np.ndarray:
    paths = [json.loads(orjson.dumps(fragment)) for fragment in render_paths(table)]
    return np.array([[[point[k] for k in POINT_KEYS] for point in path] for path in paths])


def _reference_text(table: np.ndarray) -> bytes:
    """What the service wrote before: rounded floats in dicts, serialised by orjson."""
    rows = np.round(table, 6).tolist()
    return orjson.dumps([[dict(zip(POINT_KEYS, p, strict=True)) for p in path] for path in rows])


def test_values_parse_to_the_rounded_floats_exactly() -> None:
    rng = np.random.default_rng(0)
    table = rng.normal(size=(40, 25, 6)) * 10.0 ** rng.integers(-9, 8, size=(40, 25, 6))
    table[0, 0] = [0.2, 1.0, -0.0, 123456.7890125, -4e-7, 0.9999995]
    np.testing.assert_array_equal(_parsed(table), np.round(table, 6))


def test_text_matches_the_dict_serialisation() -> None:
    rng = np.random.default_rng(1)
    table = rng.normal(0.0, 300.0, size=(9, 25, 6))
    table[..., 0] = np.arange(1, 26) * 0.2
    got = orjson.dumps(render_paths(table))
    assert got == _reference_text(table)
    assert got.startswith(b'[[{"t":0.2,"x":')


@settings(max_examples=60, deadline=None)
@given(
    arrays(
        np.float64,
        st.tuples(st.integers(0, 4), st.integers(1, 5), st.just(6)),
        elements=st.floats(-1e11, 1e11, allow_nan=False),
    )
)
def test_any_finite_table_round_trips(table: np.ndarray) -> None:
    if table.shape[0] == 0:
        assert render_paths(table) == []
        return
    np.testing.assert_array_equal(_parsed(table), np.round(table, 6))


@pytest.mark.parametrize("bad", [np.nan, np.inf, 2e12])
def test_unrenderable_values_are_refused(bad: float) -> None:
    table = np.zeros((1, 2, 6))
    table[0, 1, 3] = bad
    with pytest.raises(ValueError, match="finite and below"):
        render_paths(table)


def test_wrong_shape_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\(P, F, 6\)"):
        render_paths(np.zeros((2, 3, 5)))
