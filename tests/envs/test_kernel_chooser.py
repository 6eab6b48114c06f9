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
