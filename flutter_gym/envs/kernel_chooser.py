"""Pick at run time the faster of two interchangeable kernels (the serial and the threaded
env kernel, which give the same numbers bit for bit).

Threads pay on idle cores and lose on a loaded machine (a thread that waits for a
descheduled partner), and which case holds changes while a program runs (a training loop's
own threads, other jobs). :class:`FastestKernelChooser` times its calls, uses whichever kernel has been
faster, and re-times the other one every ``probe_every`` calls, so it follows the load at
a cost of about ``burst / probe_every`` of the time difference. A probe that finds the other
kernel more than ``backoff`` times slower doubles the interval to the next one (up to
``max_probe_every`` calls), so a kernel that loses by far (threads on a loaded machine) costs
little to keep watching; any other outcome resets the interval.

A probe is a burst of ``burst`` consecutive calls whose first one is not timed: after a run
of serial calls the worker threads have gone to sleep and the idle core has clocked down,
so the first threaded call pays for waking them, which a one-call probe would take for the
threaded kernel's cost.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from ..validation import InputError, integer

__all__ = ["FastestKernelChooser"]


class FastestKernelChooser:
    """Call ``fns[0]`` or ``fns[1]`` (same results), whichever has been faster.

    Start-up: a burst of each (its first call untimed: compilation, thread start-up); then
    the faster one is used and its cost is an exponential average of its calls (weight
    ``alpha``; the first call after a probe is not timed), and every ``probe_every`` calls
    (more after probes lost by more than ``backoff`` times, module docstring) a burst of the
    other one re-times it (cost: the fastest timed call of the burst).
    """

    def __init__(
        self,
        first: Callable[..., Any],
        second: Callable[..., Any],
        probe_every: int = 64,
        alpha: float = 0.1,
        burst: int = 3,
        clock: Callable[[], float] = time.perf_counter,
        backoff: float = 4.0,
        max_probe_every: int = 1024,
    ) -> None:
        probe_every = integer("FastestKernelChooser: probe_every", probe_every, minimum=2)
        self.max_probe_every = integer(
            "FastestKernelChooser: max_probe_every",
            max_probe_every,
            minimum=probe_every,
            allowed="an int >= probe_every",
        )
        if not backoff > 1.0:
            raise InputError(f"FastestKernelChooser: backoff must be a ratio > 1, got {backoff!r}")
        self.backoff = float(backoff)
        if not 0.0 < alpha <= 1.0:
            raise InputError(f"FastestKernelChooser: alpha must be in (0, 1], got {alpha!r}")
        burst = integer(
            "FastestKernelChooser: burst",
            burst,
            minimum=2,
            maximum=probe_every - 1,
            allowed="an int in [2, probe_every)",
        )
        self.fns = (first, second)
        self.probe_every = probe_every
        self.alpha = alpha
        self.burst = burst
        self.clock = clock
        self.cost = [float("nan"), float("nan")]  # seconds per call, nan until timed
        self.choice = 0
        self.calls = [0, 0]
        self._n = 0  # calls so far
        self._left = burst  # calls left in the current burst (0: not in a burst)
        self._which = 0  # kernel of the current burst
        self._best = float("inf")
        self._fresh = True  # the next call of the chosen kernel is not timed
        self.interval = probe_every  # calls from one probe to the next
        self._next_probe = probe_every
        self._probe_start = 0

    def _pick(self) -> tuple[int, bool]:
        """(kernel, timed) of the next call."""
        if self._left == 0 and self._n >= 2 * self.burst and self._n >= self._next_probe:
            self._which, self._left, self._best = 1 - self.choice, self.burst, float("inf")
            self._probe_start = self._n  # the next probe is set when this one ends
        if self._left > 0:
            return self._which, self._left < self.burst
        timed = not self._fresh
        self._fresh = False
        return self.choice, timed

    def __call__(self, *args: Any) -> Any:
        i, timed = self._pick()
        t0 = self.clock()
        out = self.fns[i](*args)
        el = self.clock() - t0
        self._n += 1
        self.calls[i] += 1
        if self._left > 0:  # in a burst
            if timed:
                self._best = min(self._best, el)
            self._left -= 1
            if self._left == 0:
                self.cost[i] = self._best
                if self._n == self.burst:  # start-up: now a burst of the second kernel
                    self._which, self._left, self._best = 1, self.burst, float("inf")
                else:
                    self.choice = 0 if self.cost[0] <= self.cost[1] else 1
                    self._fresh = True
                    far = i != self.choice and self.cost[i] > self.backoff * self.cost[self.choice]
                    self.interval = min(2 * self.interval, self.max_probe_every) if far else self.probe_every
                    self._next_probe = self._probe_start + self.interval
        elif timed:
            c = self.cost[i]
            self.cost[i] = c + self.alpha * (el - c)
            choice = 0 if self.cost[0] <= self.cost[1] else 1
            self._fresh = choice != self.choice
            self.choice = choice
        return out
