"""StampStats (constant-memory ``log info`` statistics) against numpy on the whole list."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead.io.stamps import StampStats

stamps = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=200)


def _stream(values: list[float]) -> StampStats:
    acc = StampStats(values[0])
    for v in values[1:]:
        acc.add(v)
    return acc


@given(stamps)
def test_in_order_stamps_match_the_sorted_array(values: list[float]) -> None:
    ordered = sorted(values)
    acc = _stream(ordered)
    arr = np.asarray(ordered)
    assert acc.count == arr.size
    assert acc.first == arr.min()
    assert acc.last == arr.max()
    assert acc.max_gap == (np.diff(arr).max() if arr.size > 1 else 0.0)
    assert acc.out_of_order == 0


@given(stamps)
def test_any_order_keeps_count_and_extremes(values: list[float]) -> None:
    acc = _stream(values)
    assert acc.count == len(values)
    assert acc.first == min(values)
    assert acc.last == max(values)
    running = np.maximum.accumulate(np.asarray(values))
    assert acc.out_of_order == int(np.sum(np.asarray(values[1:]) < running[:-1]))
