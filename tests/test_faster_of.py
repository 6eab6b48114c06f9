"""FasterOf: the run-time choice between the serial and the threaded env kernel."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.envs.faster_of import FasterOf


class FakeClock:
    """A clock that advances only when a fake kernel 'runs' for its stated cost."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _kernels(clock: FakeClock, costs: list[float], log: list[int]):
    def make(i: int):
        def fn(x):
            clock.now += costs[i]
            log.append(i)
            return x + i
        return fn
    return make(0), make(1)


def test_uses_the_faster_and_follows_a_change_of_load():
    clock, costs, log = FakeClock(), [2.0, 1.0], []
    chooser = FasterOf(*_kernels(clock, costs, log), probe_every=10, alpha=0.5, clock=clock)
    for _ in range(100):
        chooser(0)
    assert log[:4] == [0, 1, 0, 1]                    # warm-up, then one timed call each
    assert log[4:].count(1) >= 85 and log[4:].count(0) <= 10  # the faster, with probes
    assert chooser.choice == 1 and chooser.cost == [2.0, 1.0]
    costs[1] = 3.0                                     # the machine got loaded: threads lose
    log.clear()
    for _ in range(100):
        chooser(0)
    assert log[-50:].count(0) >= 45                    # back to the serial kernel
    assert chooser.choice == 0


def test_returns_the_kernels_result_and_checks_its_arguments():
    clock, log = FakeClock(), []
    chooser = FasterOf(*_kernels(clock, [1.0, 1.0], log), clock=clock)
    assert [chooser(10) for _ in range(4)] == [10, 11, 10, 11]
    with pytest.raises(ValueError, match="probe_every must be an int >= 2, got 1"):
        FasterOf(np.sin, np.cos, probe_every=1)
    with pytest.raises(ValueError, match="alpha must be in"):
        FasterOf(np.sin, np.cos, alpha=0.0)
