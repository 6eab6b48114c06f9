"""Checks of user input shared by every public function: clear errors naming the value."""

from __future__ import annotations

import math
import numbers

__all__ = ["positive", "real"]


def real(what: str, value: object) -> float:
    """``value`` as a finite float; TypeError if it is not a real number, ValueError if it
    is not finite. ``what`` names the argument in the message (e.g. ``"PanelParams.lam"``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{what} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return value


def positive(what: str, value: object, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else ValueError."""
    ok = not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)
    if ok:
        ok = value >= 0 if allow_zero else value > 0
    if not ok:
        raise ValueError(f"{what} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return float(value)
