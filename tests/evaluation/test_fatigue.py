"""Fatigue: the stress scaling, rainflow counts and Miner damage by hand, the S-N curve."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.evaluation.fatigue import (
    DEFAULT_SN,
    SNCurve,
    miner_damage,
    rainflow_cycles,
    stress_per_unit_w,
)

pytest.importorskip("rainflow")


def test_stress_scaling_is_first_mode_bending():
    # E/(1-nu^2) * pi^2/2 * (h/a)^2 = 70e9/0.91 * 4.9348 * 6.4e-5 = 24.29 MPa per unit w/h
    assert stress_per_unit_w() == pytest.approx(70e9 / 0.91 * 0.5 * math.pi**2 * 0.008**2)
    assert stress_per_unit_w() / 1e6 == pytest.approx(24.29, abs=0.01)


def test_rainflow_pure_sine_counts_and_damage_by_hand():
    # 10 periods of A sin(2 pi t) from 0 to 0: turning points 0, +A, -A, ..., -A, 0, i.e. 21
    # ranges: 19 half cycles of range 2A (= 9.5 cycles) and two half cycles of range A.
    a = 0.5
    t = np.linspace(0.0, 10.0, 10001)
    ranges, counts = rainflow_cycles(a * np.sin(2 * np.pi * t))
    full = np.isclose(ranges, 2 * a)
    assert counts[full].sum() == pytest.approx(9.5)
    assert counts[np.isclose(ranges, a)].sum() == pytest.approx(1.0)
    assert counts.sum() == pytest.approx(10.5)
    k = 24.0e6  # Pa per unit w/h (explicit, not the default)
    sn = SNCurve(sigma_f=900e6, b=-0.102)
    n_full = 0.5 * (k * a / 900e6) ** (1 / -0.102)  # amplitude k A
    n_half = 0.5 * (k * a / 2 / 900e6) ** (1 / -0.102)  # amplitude k A / 2
    expected = 9.5 / n_full + 1.0 / n_half
    assert miner_damage(a * np.sin(2 * np.pi * t), sn, k) == pytest.approx(expected, rel=1e-9)
    # Basquin: doubling the amplitude multiplies the damage by 2^(1/0.102) ~ 890
    d2 = miner_damage(2 * a * np.sin(2 * np.pi * t), sn, k)
    assert d2 / expected == pytest.approx(2 ** (1 / 0.102), rel=1e-9)


def test_sn_curve_reversals():
    # sigma_a = sigma_f (2N)^b  <=>  N = 0.5 (sigma_a/sigma_f)^(1/b); at sigma_f: half a cycle
    assert DEFAULT_SN.cycles_to_failure(DEFAULT_SN.sigma_f) == pytest.approx(0.5)
    assert miner_damage(np.zeros(100)) == 0.0
