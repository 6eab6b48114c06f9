"""flutter_gym.validation: one helper per kind of check, used everywhere."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.analysis import lyapunov_exponent
from flutter_gym.validation import finite, flag, integer, positive, real
from tests.helpers import PACKAGE

#: Files being rewritten on other branches (remove once those are merged).
NOT_YET = {"analysis/flutter.py"}


def test_integer_accepts_ints_and_numpy_ints_in_range():
    assert integer("n", 3, minimum=1) == 3
    assert type(integer("n", np.int64(4), minimum=0, maximum=4)) is int


@pytest.mark.parametrize(
    "value, kw, message",
    [
        (0, {"minimum": 1}, "evaluate: episodes must be an int >= 1, got 0"),
        (True, {"minimum": 1}, "evaluate: episodes must be an int >= 1, got True"),
        (2.0, {"minimum": 1}, "evaluate: episodes must be an int >= 1, got 2.0"),
        (6, {"minimum": 0, "maximum": 5}, "evaluate: episodes must be an int in 0..5, got 6"),
        (9, {"maximum": 5}, "evaluate: episodes must be an int <= 5, got 9"),
        ("3", {}, "evaluate: episodes must be an int, got '3'"),
        (7, {"maximum": 3, "allowed": "an int in [0, 4)"}, r"evaluate: episodes must be an int in \[0, 4\), got 7"),
    ],
)
def test_integer_names_the_value_and_what_is_allowed(value, kw, message):
    with pytest.raises(ValueError, match=f"^{message}$"):
        integer("evaluate: episodes", value, **kw)


def test_integer_type_error_for_a_non_int_only():
    with pytest.raises(TypeError, match="n_modes must be an int, got 6.0"):
        integer("n_modes", 6.0, 1, 32, type_error=True)
    with pytest.raises(ValueError, match="n_modes must be an int in 1..32, got 33"):
        integer("n_modes", 33, 1, 32, type_error=True)


def test_real_finite_positive():
    assert real("x", np.float32(0.5)) == 0.5 and finite("x", -2) == -2.0 and positive("x", 0, allow_zero=True) == 0.0
    with pytest.raises(TypeError, match="x must be a real number, got '1'"):
        real("x", "1")
    with pytest.raises(ValueError, match="x must be finite, got inf"):
        real("x", float("inf"))
    with pytest.raises(ValueError, match="t must be a finite number, got nan"):
        finite("t", float("nan"))
    with pytest.raises(ValueError, match="t must be a finite number, got True"):
        finite("t", True)
    with pytest.raises(ValueError, match="dt must be a finite number > 0, got 0"):
        positive("dt", 0)
    with pytest.raises(ValueError, match="dt must be a finite number >= 0, got -1"):
        positive("dt", -1, allow_zero=True)
    with pytest.raises(ValueError, match="p must be a finite number > 0 or None, got -1"):
        positive("p", -1, allowed="a finite number > 0 or None")


def test_flag():
    assert flag("f", np.bool_(True)) is True and flag("f", False) is False
    with pytest.raises(ValueError, match="f must be True or False, got 1"):
        flag("f", 1)


def test_no_hand_rolled_int_checks_outside_validation():
    """``isinstance(x, bool) or not isinstance(x, int)`` belongs in validation.py only."""
    pattern = re.compile(r"isinstance\(\w[\w.]*, bool\)\s+or\s+not\s+isinstance")
    found = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel == "validation.py" or rel in NOT_YET:
            continue
        found += [f"{rel}:{i}" for i, line in enumerate(path.read_text().splitlines(), 1) if pattern.search(line)]
    assert not found, "use flutter_gym.validation (integer, real, finite, positive, flag): " + ", ".join(found)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_analysis_t_start_must_be_finite(bad):
    with pytest.raises(ValueError, match="t_start must be a finite number"):
        lyapunov_exponent(fg.PanelParams(), t_transient=1.0, t_measure=1.0, t_start=bad)
    with pytest.raises(ValueError, match="t_start must be a finite number"):
        fg.classify(fg.PanelParams(), t_start=bad)
