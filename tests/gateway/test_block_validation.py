"""The one-block pose check on the hot path never passes a frame that the exact checks would reject."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gateway.errors import ProtocolError
from gateway.hand_model import hand_rows
from gateway.handlers import _check_pose, _poses_plainly_valid


def _hand() -> np.ndarray:
    return np.concatenate([hand_rows(np.array([x, 1.1, -0.4]), np.array([0.0, 0.0, 0.0, 1.0]), 0.3, 0.5)
                           for x in (-0.2, 0.2)])


def _exact_ok(rows: np.ndarray) -> bool:
    try:
        _check_pose(rows, None)
    except ProtocolError:
        return False
    return True


def test_a_real_hand_is_plainly_valid() -> None:
    assert _poses_plainly_valid(_hand())


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, 11.0, -10.5, 1e200])
@pytest.mark.parametrize("column", range(8))
def test_a_bad_value_anywhere_is_not_plainly_valid(column: int, value: float) -> None:
    rows = _hand()
    rows[17, column] = value
    with warnings.catch_warnings():  # NaN and inf pass silently; only squaring 1e200 may warn (overflow)
        warnings.simplefilter("ignore" if value == 1e200 else "error", RuntimeWarning)
        assert not _poses_plainly_valid(rows)


def test_the_block_check_implies_the_exact_check_on_random_rows() -> None:
    rng = np.random.default_rng(0)
    agree = 0
    for scale in (0.5, 3.0, 6.0, 12.0):
        rows = rng.normal(0.0, scale, size=(4000, 8))
        q = rng.normal(size=(4000, 4))
        rows[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True) * rng.uniform(0.985, 1.015, size=(4000, 1))
        for row in rows:
            if _poses_plainly_valid(row[None]):
                assert _exact_ok(row[None]), row
                agree += 1
    assert agree > 1000  # the fast path is taken for most plausible rows
