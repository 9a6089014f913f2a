"""The message types' input checks: what they accept and refuse, element by element."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead._checks import all_finite, diagonal_non_negative
from intelligent_lead.errors import InvalidInputError
from intelligent_lead.messages import EncoderReading, ImuSample, LaserScan, check_vector

_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)


@given(st.lists(_ANY_FLOAT, min_size=3, max_size=3))
def test_check_vector_refuses_exactly_the_vectors_with_a_non_finite_element(
    values: list[float],
) -> None:
    if all(math.isfinite(v) for v in values):
        out = check_vector("v", values, 3)
        assert out.tolist() == values
        assert not out.flags.writeable
    else:
        with pytest.raises(InvalidInputError, match="must be finite"):
            check_vector("v", values, 3)


def test_check_vector_accepts_finite_values_whose_sum_overflows() -> None:
    big = np.finfo(np.float64).max
    assert check_vector("v", [big, big, -0.0], 3)[0] == big
    with pytest.raises(InvalidInputError):
        check_vector("v", [math.inf, -math.inf, 0.0], 3)  # the sum is NaN


def test_check_vector_copies_and_checks_the_shape() -> None:
    src = np.array([1.0, 2.0, 3.0])
    out = check_vector("v", src, 3)
    src[0] = 9.0
    assert out[0] == 1.0
    with pytest.raises(InvalidInputError, match="shape"):
        check_vector("v", [1.0, 2.0], 3)
    with pytest.raises(InvalidInputError, match="shape"):
        check_vector("v", [[1.0, 2.0, 3.0]], 3)


def test_imu_sample_checks_each_vector() -> None:
    ok = ImuSample(0.0, [0.0, 0.0, 0.1], [0.0, 0.0, 9.8], [1.0, 0.0, 0.0])
    assert ok.magnetic_field is not None
    for bad in ([math.nan, 0.0, 0.0], [0.0, math.inf, 0.0]):
        with pytest.raises(InvalidInputError):
            ImuSample(0.0, bad, [0.0, 0.0, 9.8])
        with pytest.raises(InvalidInputError):
            ImuSample(0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 9.8], bad)


@pytest.mark.parametrize("dtype", [np.int16, np.int64, np.uint16, np.uint64])
def test_encoder_counts_of_any_integer_type_are_taken_as_int64(dtype: type) -> None:
    reading = EncoderReading(0.0, np.array([0, 4095, 17], dtype=dtype))
    assert reading.counts.dtype == np.int64
    assert reading.counts.tolist() == [0, 4095, 17]


@pytest.mark.parametrize(
    "counts",
    [
        np.array([True, False]),  # booleans are not counts
        np.array([1.0, 2.0]),
        np.array([], dtype=np.int64),
        np.array([[1, 2]]),
        np.array([3, -1]),
    ],
)
def test_encoder_readings_refuse_what_is_not_non_negative_integer_counts(
    counts: np.ndarray,
) -> None:
    with pytest.raises(InvalidInputError):
        EncoderReading(0.0, counts)


def _scan(ranges: list[float]) -> LaserScan:
    return LaserScan(0.0, -1.0, 0.5, 0.1, 30.0, np.array(ranges))


def test_a_scan_takes_inf_for_no_echo_and_refuses_nan_and_negative_ranges() -> None:
    assert math.isinf(_scan([1.0, math.inf, 2.0]).ranges[1])
    for bad in ([1.0, math.nan], [-0.5, 1.0], [1.0, -math.inf]):
        with pytest.raises(InvalidInputError, match="non-negative"):
            _scan(bad)


@given(
    st.lists(_ANY_FLOAT, min_size=0, max_size=40),
    st.sampled_from([(-1,), (2, -1)]),
)
def test_all_finite_agrees_with_numpy_elementwise(
    values: list[float], shape: tuple[int, ...]
) -> None:
    arr = np.array(values, dtype=np.float64)
    if len(shape) == 2:
        arr = arr[: 2 * (arr.size // 2)]
    arr = arr.reshape(shape)
    assert all_finite(arr) == bool(np.isfinite(arr).all())


def test_all_finite_on_large_arrays_and_integers() -> None:
    big = np.full(1000, np.finfo(np.float64).max)
    assert all_finite(big)  # the sum overflows, every element is finite
    big[500] = math.nan
    assert not all_finite(big)
    assert all_finite(np.arange(100, dtype=np.int64))
    assert all_finite(np.zeros(0))


@given(
    st.lists(
        st.floats(min_value=-1.0, max_value=1.0, allow_nan=False).map(
            lambda v: 0.0 if abs(v) < 0.5 else v
        ),
        min_size=9,
        max_size=9,
    )
)
def test_a_diagonal_non_negative_matrix_is_symmetric_psd(entries: list[float]) -> None:
    cov = np.array(entries).reshape(3, 3)
    if diagonal_non_negative(cov):
        assert np.array_equal(cov, np.diag(np.diag(cov)))
        assert float(np.linalg.eigvalsh(cov).min()) >= 0.0
    else:
        off = cov - np.diag(np.diag(cov))
        assert off.any() or float(np.diag(cov).min()) < 0.0


@pytest.mark.parametrize(
    "src",
    [
        np.array([1.0, -2.0, 3.5]),
        np.arange(6.0)[::2],  # a strided view
        np.array([1.0, 2.0, 3.0], dtype=">f8"),  # another byte order
        np.array([1, 2, 3]),  # integers
        np.array([1.0, 2.0, 3.0], dtype=np.float32),
    ],
)
def test_check_vector_of_an_array_is_np_arrays_read_only_copy(src: np.ndarray) -> None:
    src.flags.writeable = False
    out = check_vector("v", src, 3)
    expected = np.array(src, dtype=np.float64)
    assert out.dtype == np.float64
    assert out.shape == (3,)
    np.testing.assert_array_equal(out, expected)
    assert not out.flags.writeable
    assert not np.shares_memory(out, src)
