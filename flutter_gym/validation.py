"""Checks of user input shared by every public function: clear errors naming the value.

One helper per kind of check; ``what`` names the argument in the message (e.g.
``"PanelParams.lam"`` or ``"evaluate: episodes"``), and the message says what is allowed.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

__all__ = ["InputError", "InputTypeError", "check_action_values", "finite", "flag", "integer", "positive", "real"]


class InputError(ValueError):
    """Bad input to the package (an argument, a file, an environment variable): the message
    names the value and what is allowed. ``flutter-gym`` prints it as one line (exit 2); any
    other exception is a bug and shows its traceback."""


class InputTypeError(InputError, TypeError):
    """Bad input of the wrong type (also a ``TypeError``)."""


def _as_float(value: object) -> float | None:
    """``float(value)`` for a real number (bools excluded), else None."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    return float(value)


def real(what: str, value: object) -> float:
    """``value`` as a finite float; TypeError if it is not a real number, ValueError if it
    is not finite."""
    out = _as_float(value)
    if out is None:
        raise InputTypeError(f"{what} must be a real number, got {value!r}")
    if not math.isfinite(out):
        raise InputError(f"{what} must be finite, got {value!r}")
    return out


def finite(what: str, value: object) -> float:
    """``value`` as a finite float, else ValueError ("must be a finite number")."""
    out = _as_float(value)
    if out is None or not math.isfinite(out):
        raise InputError(f"{what} must be a finite number, got {value!r}")
    return out


def positive(what: str, value: object, allow_zero: bool = False, allowed: str | None = None) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else ValueError.
    ``allowed`` replaces the message's "a finite number > 0"."""
    out = _as_float(value)
    if out is None or not math.isfinite(out) or not (out >= 0.0 if allow_zero else out > 0.0):
        allowed = allowed or f"a finite number {'>= 0' if allow_zero else '> 0'}"
        raise InputError(f"{what} must be {allowed}, got {value!r}")
    return out


def integer(
    what: str,
    value: object,
    minimum: int | None = None,
    maximum: int | None = None,
    allowed: str | None = None,
    type_error: bool = False,
) -> int:
    """``value`` as an int (numpy integers too, bools refused) in ``minimum..maximum`` (either
    bound optional), else ValueError ("must be an int >= 1", "an int in 0..5"); with
    ``type_error`` a value that is no int at all is a TypeError (as :func:`real` does).
    ``allowed`` replaces the message's description of the allowed values."""
    n = int(value) if not isinstance(value, bool) and isinstance(value, numbers.Integral) else None
    if n is None and type_error:
        raise InputTypeError(f"{what} must be an int, got {value!r}")
    if n is None or (minimum is not None and n < minimum) or (maximum is not None and n > maximum):
        if allowed is None:
            if minimum is not None and maximum is not None:
                allowed = f"an int in {minimum}..{maximum}"
            elif minimum is not None:
                allowed = f"an int >= {minimum}"
            elif maximum is not None:
                allowed = f"an int <= {maximum}"
            else:
                allowed = "an int"
        raise InputError(f"{what} must be {allowed}, got {value!r}")
    return n


def flag(what: str, value: object) -> bool:
    """``value`` as a bool if it is True or False (numpy's too), else ValueError."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{what} must be True or False, got {value!r}")
    return bool(value)


def check_action_values(values: Any) -> np.ndarray:
    """``action_values`` of a discrete policy: >= 2 distinct finite numbers in [-1, 1]."""
    v = np.asarray(values, dtype=float).ravel() if values is not None else np.zeros(0)
    if v.size < 2 or not np.all(np.isfinite(v)) or np.any(np.abs(v) > 1.0) or np.unique(v).size != v.size:
        raise InputError(f"action_values must be >= 2 distinct finite numbers in [-1, 1], got {values!r}")
    return v
