"""Response-class map of a box of flight conditions (the randomized task's context space).

For contexts drawn uniformly from a box of ``(lam, rx_over_pi2, pressure)``, each flown at
a constant load factor from a random initial state (the randomized env's start
distribution), :func:`response_class_map` runs a transient, then measures the response with
the rules of :func:`flutter_gym.classify` (Lyapunov exponent, deflection range, Poincare
points) and splits bounded oscillations into the small and the large limit cycle by
``max |w/h|`` against 0.5 (the threshold of the task's "small LCO"). Classes:
``fixed_point``, ``small_lco``, ``large_lco`` (periodic or quasi-periodic), ``chaotic``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_gym.analysis._common import pack_inputs, run_stats
from flutter_gym.analysis.classify import classify_arrays
from flutter_gym.analysis.lyapunov import run_tangent
from flutter_gym.maneuvers import ConstantPullUp
from flutter_gym.params import PanelParams
from flutter_gym.validation import integer

__all__ = ["MAP_CLASSES", "ClassMapResult", "response_class_map"]

MAP_CLASSES = ("fixed_point", "small_lco", "large_lco", "chaotic")
SMALL_LCO_AMPLITUDE = 0.5


@dataclass
class ClassMapResult:
    """Contexts (B, 3), class codes (B,) into :data:`MAP_CLASSES` (-1 diverged), amplitudes
    ``max |w/h|`` and largest Lyapunov exponents of the measured window."""

    contexts: np.ndarray
    codes: np.ndarray
    amplitude: np.ndarray
    lle: np.ndarray

    def fractions(self) -> dict[str, float]:
        return {name: float(np.mean(self.codes == c)) for c, name in enumerate(MAP_CLASSES)} | {
            "diverged": float(np.mean(self.codes < 0))
        }


def response_class_map(
    low: np.ndarray,
    high: np.ndarray,
    draws: int = 512,
    seed: int = 0,
    load_factor: float = 1.0,
    base: PanelParams | None = None,
    t_transient: float = 200.0,
    t_measure: float = 100.0,
    dt: float = 1e-3,
) -> ClassMapResult:
    """Classes of ``draws`` contexts drawn uniformly from [low, high] (module docstring)."""
    draws = integer("response_class_map: draws", draws, minimum=1)
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if low.shape != (3,) or high.shape != (3,) or np.any(low > high) or not np.all(np.isfinite(low + high)):
        raise ValueError(
            f"response_class_map: low/high must be finite (lam, rx_over_pi2, pressure) with "
            f"low <= high, got {low!r}, {high!r}"
        )
    base = base or PanelParams()
    rng = np.random.default_rng(seed)
    ctx = rng.uniform(low, high, size=(draws, 3))
    n = base.n_modes
    r2 = np.arange(1, n + 1.0) ** 2
    u = rng.uniform(-1.0, 1.0, size=(draws, 2 * n))
    x0 = np.concatenate((u[:, :n] * 0.5 / r2, u[:, n:] * 10.0 / r2), axis=1)  # the env's "random" start
    params = [
        PanelParams(**{**base.__dict__, "lam": float(a), "rx": float(b) * math.pi**2, "pressure": float(c)})
        for a, b, c in ctx
    ]
    man = ConstantPullUp(float(load_factor))
    inp = pack_inputs("response_class_map", params, [man] * draws, x0, dt, 0.0, t_transient + t_measure)
    every = int(round(0.1 / dt))
    n_tr = int(round(t_transient / dt)) // every * every
    n_me = int(round(t_measure / dt)) // every * every
    st = run_stats(inp, 0.0, dt, n_tr, n_me, section=n, max_points=64)
    lle, _, _ = run_tangent(inp, 1, 0.0, dt, n_tr, n_me, every)
    codes, _, _ = classify_arrays(st, lle[:, 0], n)
    amp = np.maximum(np.abs(st.w_min), np.abs(st.w_max))
    cls = np.where(codes == 0, 0, np.where(codes == 3, 3, np.where(amp < SMALL_LCO_AMPLITUDE, 1, 2)))
    cls[codes < 0] = -1
    return ClassMapResult(ctx, cls, amp, lle[:, 0])
