"""The shared input checks: one message style, bools refused where a number is meant."""

from __future__ import annotations

import numpy as np
import pytest

from lc_env.validation import require_bool, require_choice, require_float, require_int


def test_require_int():
    assert require_int("n", np.int64(4), minimum=1) == 4 and type(require_int("n", 4)) is int
    for bad, needle in [
        (True, "n must be an integer >= 1, got True"),
        (0, "n must be an integer >= 1, got 0"),
        (2.0, "got 2.0"),
        ("3", "got '3'"),
    ]:
        with pytest.raises(ValueError, match=needle):
            require_int("n", bad, minimum=1)
    with pytest.raises(ValueError, match=r"k must be an integer in \[1, 3\], got 4"):
        require_int("k", 4, minimum=1, maximum=3)


def test_require_float():
    assert require_float("x", 2, 0.0, strict=True) == 2.0
    for bad in (0.0, float("nan"), float("inf"), True, "1"):
        with pytest.raises(ValueError, match="x must be a finite number > 0"):
            require_float("x", bad, 0.0, strict=True)
    with pytest.raises(ValueError, match="gamma must be a finite number >= 0 and <= 1, got 1.5"):
        require_float("gamma", 1.5, 0.0, 1.0)


def test_require_choice_and_bool():
    assert require_choice("traffic", "highway", ("highway", "synthetic")) == "highway"
    with pytest.raises(ValueError, match="traffic must be one of 'highway', 'synthetic', got 'x'"):
        require_choice("traffic", "x", ("highway", "synthetic"))
    assert require_bool("flag", np.bool_(True)) is True
    with pytest.raises(ValueError, match="flag must be True or False, got 1"):
        require_bool("flag", 1)
