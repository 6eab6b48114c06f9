"""Pick at run time the faster of two interchangeable kernels (the serial and the threaded
env kernel, which give the same numbers bit for bit).

Threads pay on idle cores and lose on a loaded machine (a thread that waits for a
descheduled partner), and which case holds changes while a program runs (a training loop's
own threads, other jobs). :class:`FasterOf` times its calls, uses whichever kernel has been
faster, and re-times the other one every ``probe_every`` calls, so it follows the load at
a cost of about ``1 / probe_every`` of the time difference.
"""

from __future__ import annotations

import time
from typing import Any, Callable

__all__ = ["FasterOf"]


class FasterOf:
    """Call ``fns[0]`` or ``fns[1]`` (same results), whichever has been faster.

    The first call of each is not timed (compilation, thread start-up), the next one of
    each is; from then on the current choice's cost is an exponential average of its calls
    (weight ``alpha``) and the other one's cost is its last probe.
    """

    def __init__(self, first: Callable[..., Any], second: Callable[..., Any], probe_every: int = 64,
                 alpha: float = 0.1, clock: Callable[[], float] = time.perf_counter) -> None:
        if isinstance(probe_every, bool) or not isinstance(probe_every, int) or probe_every < 2:
            raise ValueError(f"FasterOf: probe_every must be an int >= 2, got {probe_every!r}")
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"FasterOf: alpha must be in (0, 1], got {alpha!r}")
        self.fns = (first, second)
        self.probe_every = probe_every
        self.alpha = alpha
        self.clock = clock
        self.cost = [float("nan"), float("nan")]  # seconds per call, nan until timed
        self.choice = 0
        self.calls = [0, 0]
        self._n = 0

    def _pick(self) -> int:
        n = self._n
        self._n += 1
        if n < 4:  # warm-up: 0, 1 untimed, then 0, 1 timed
            return n % 2
        if n == 4:
            self.choice = 0 if self.cost[0] <= self.cost[1] else 1
        if n % self.probe_every == 0:
            return 1 - self.choice
        return self.choice

    def __call__(self, *args: Any) -> Any:
        i = self._pick()
        t0 = self.clock()
        out = self.fns[i](*args)
        el = self.clock() - t0
        self.calls[i] += 1
        if self.calls[i] == 1:
            return out  # untimed first call
        c = self.cost[i]
        self.cost[i] = el if (c != c or i != self.choice) else c + self.alpha * (el - c)
        if self._n > 4:
            self.choice = 0 if self.cost[0] <= self.cost[1] else 1
        return out
