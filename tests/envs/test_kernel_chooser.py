"""FastestKernelChooser: the run-time choice between the serial and the threaded env kernel."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.envs.kernel_chooser import FastestKernelChooser


class FakeClock:
    """A clock that advances only when a fake kernel 'runs' for its stated cost."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _kernels(clock: FakeClock, costs: list[float], log: list[int], wake: float = 0.0):
    """Two fake kernels; kernel 1 (the threaded one) costs ``wake`` more on a call that
    follows a call of kernel 0 (its threads had gone to sleep)."""

    def make(i: int):
        def fn(x):
            clock.now += costs[i] + (wake if i == 1 and log and log[-1] == 0 else 0.0)
            log.append(i)
            return x + i

        return fn

    return make(0), make(1)


def test_uses_the_faster_and_follows_a_change_of_load():
    clock, costs, log = FakeClock(), [2.0, 1.0], []
    chooser = FastestKernelChooser(*_kernels(clock, costs, log), probe_every=20, alpha=0.5, clock=clock)
    for _ in range(100):
        chooser(0)
    assert log[:6] == [0, 0, 0, 1, 1, 1]  # a start-up burst of each
    assert log[6:].count(1) >= 80 and log[6:].count(0) == 12  # the faster, with 4 probe bursts
    assert chooser.choice == 1 and chooser.cost == [2.0, 1.0]
    costs[1] = 3.0  # the machine got loaded: threads lose
    log.clear()
    for _ in range(100):
        chooser(0)
    assert log[-50:].count(0) >= 41  # back to the serial kernel (probes: 3 per 20)
    assert chooser.choice == 0


def test_a_probe_is_not_judged_by_its_wake_up_call():
    """Kernel 1 is faster (1 against 2) but its first call after kernel 0 costs 5: a burst
    whose first call is untimed still finds it faster, at the start and after each probe."""
    clock, log = FakeClock(), []
    chooser = FastestKernelChooser(*_kernels(clock, [2.0, 1.0], log, wake=4.0), probe_every=16, clock=clock)
    for _ in range(200):
        chooser(0)
    assert chooser.choice == 1 and chooser.cost[1] == 1.0
    assert log[6:].count(0) == 36  # only the 12 probe bursts (n = 16, 32, ...)


def test_returns_the_kernels_result_and_checks_its_arguments():
    clock, log = FakeClock(), []
    chooser = FastestKernelChooser(*_kernels(clock, [1.0, 1.0], log), clock=clock)
    assert [chooser(10) for _ in range(6)] == [10, 10, 10, 11, 11, 11]
    with pytest.raises(ValueError, match="probe_every must be an int >= 2, got 1"):
        FastestKernelChooser(np.sin, np.cos, probe_every=1)
    with pytest.raises(ValueError, match="alpha must be in"):
        FastestKernelChooser(np.sin, np.cos, alpha=0.0)
    with pytest.raises(ValueError, match=r"burst must be an int in \[2, probe_every\), got 1"):
        FastestKernelChooser(np.sin, np.cos, burst=1)
    with pytest.raises(ValueError, match="backoff must be a ratio > 1, got 1.0"):
        FastestKernelChooser(np.sin, np.cos, backoff=1.0)
    with pytest.raises(ValueError, match="max_probe_every must be an int >= probe_every, got 8"):
        FastestKernelChooser(np.sin, np.cos, max_probe_every=8)


def test_probes_of_a_kernel_that_loses_by_far_back_off_and_reset_when_it_wins():
    """Kernel 1 ten times slower: the interval between probes doubles up to max_probe_every,
    so 2000 calls hold 3 + 3 * 6 calls of it instead of 3 + 3 * 124; once it is faster
    it is picked up within one interval and the interval is back to probe_every."""
    clock, costs, log = FakeClock(), [1.0, 10.0], []
    chooser = FastestKernelChooser(*_kernels(clock, costs, log), probe_every=16, clock=clock, max_probe_every=512)
    for _ in range(2000):
        chooser(0)
    assert chooser.choice == 0 and chooser.interval == 512
    assert log.count(1) == 3 + 3 * 6  # start-up, then probes at 32, 96, 224, 480, 992, 1504
    costs[1] = 0.5
    log.clear()
    for _ in range(600):
        chooser(0)
    assert chooser.choice == 1 and chooser.interval == 16
    assert log[-50:].count(1) >= 40  # kernel 0 probed 3 calls in 16 again


def test_a_close_loser_keeps_the_probe_interval():
    clock, log = FakeClock(), []
    chooser = FastestKernelChooser(*_kernels(clock, [1.0, 3.0], log), probe_every=16, clock=clock)
    for _ in range(500):
        chooser(0)
    assert chooser.interval == 16 and log.count(1) == 3 + 3 * 31
