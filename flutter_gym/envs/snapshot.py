"""Snapshots of one panel's episode: everything that defines its future.

:class:`EnvSnapshot` is what ``env.unwrapped.get_state()`` returns and ``set_state``
takes (the scalar env, one lane of the vector env or of the SB3 adapter). It is a small
frozen dataclass of numpy arrays and numbers, so it pickles and can be stored, sent to
another process or restored into another env of the same configuration. Subclassed envs
add their own state through ``context`` (e.g. a flight condition drawn per episode) and
``extra`` (a dict of further named values).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..kernels.layout import BOOK_CHAOS, BOOK_IMPULSE, BOOK_K
from ..validation import InputError

__all__ = ["EnvSnapshot", "restore_rng", "rng_state"]


@dataclass(frozen=True, eq=False)
class EnvSnapshot:
    """State of one panel and its episode.

    Attributes:
        x: panel state ``(a_1..a_N, a_1'..a_N')`` (2N,).
        y: unit direction of the shadow trajectory of the chaos estimate (2N,).
        nload: load factor n now.
        book: episode bookkeeping ``(k, impulse, chaos EMA, previous command)`` (4,):
            k the control steps taken, impulse ``int (n - 1) dtau``.
        obs: the observation at this state (float32).
        rng: ``bit_generator.state`` of the generator that draws the next starting state.
        started: whether the episode goes on (False: the next step needs a reset, or for a
            vector lane, starts the next episode).
        history: the sensor history ``(w, w')`` drawn by ``render`` (T, 2), or None when
            the env does not render.
        context: the episode's context where an env has one (None here).
        extra: further named values of subclassed envs.
    """

    x: np.ndarray
    y: np.ndarray
    nload: float
    book: np.ndarray
    obs: np.ndarray
    rng: dict[str, Any] | None
    started: bool
    history: np.ndarray | None = None
    context: Any = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def step(self) -> int:
        """Control steps taken in the episode."""
        return int(self.book[BOOK_K])

    @property
    def turn_impulse(self) -> float:
        """``int (n - 1) dtau`` so far."""
        return float(self.book[BOOK_IMPULSE])

    @property
    def chaos(self) -> float:
        """The exponential moving average of the finite-time Lyapunov estimate."""
        return float(self.book[BOOK_CHAOS])

    def time(self, control_interval: float) -> float:
        """Time since the episode start, tau."""
        return self.step * control_interval

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EnvSnapshot):
            return NotImplemented
        arrays = ("x", "y", "book", "obs")
        if not all(np.array_equal(getattr(self, a), getattr(other, a)) for a in arrays):
            return False
        if (self.history is None) != (other.history is None):
            return False
        if self.history is not None and other.history is not None and not np.array_equal(self.history, other.history):
            return False
        return (
            self.nload == other.nload
            and self.rng == other.rng
            and self.started == other.started
            and _same(self.context, other.context)
            and _same(self.extra, other.extra)
        )

    __hash__ = None  # type: ignore[assignment]


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    try:
        eq = a == b
        return bool(np.all(eq)) if isinstance(eq, np.ndarray) else bool(eq)
    except (TypeError, ValueError):
        return a is b


def rng_state(rng: np.random.Generator | None) -> dict[str, Any] | None:
    """A deep copy of ``rng.bit_generator.state`` (None for None)."""
    return None if rng is None else dict(copy.deepcopy(rng.bit_generator.state))


def restore_rng(state: dict[str, Any] | None, rng: np.random.Generator | None = None) -> np.random.Generator | None:
    """A generator in ``state``: ``rng`` itself when its bit generator is of the same kind,
    else a new one."""
    if state is None:
        return rng
    name = state.get("bit_generator") if isinstance(state, dict) else None
    if not isinstance(name, str) or not hasattr(np.random, name):
        raise InputError(f"set_state: rng must be a bit_generator.state dict, got {state!r}")
    if rng is None or type(rng.bit_generator).__name__ != name:
        rng = np.random.Generator(getattr(np.random, name)())
    rng.bit_generator.state = copy.deepcopy(state)
    return rng
