"""Poincare sections, peak maps and power spectra of stored trajectories."""

from __future__ import annotations

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.analysis import count_distinct, peak_map, poincare_section, power_spectrum
from flutter_gym.analysis._common import pack_inputs, run_stats
from flutter_gym.simulate import Trajectory
from tests.helpers import BASE


def _harmonic(freq: float, t_end: float = 200.0, dt: float = 0.01) -> Trajectory:
    t = np.arange(0.0, t_end, dt)
    om = 2 * np.pi * freq
    a = np.stack([np.sin(om * t), 0.1 * np.sin(2 * om * t)], axis=1)
    adot = np.stack([om * np.cos(om * t), 0.2 * om * np.cos(2 * om * t)], axis=1)
    return Trajectory(t, a, adot, a[:, 0], np.ones_like(t), False, np.nan)


def test_section_of_a_harmonic_is_interpolated():
    traj = _harmonic(0.5)
    sec = poincare_section(traj)  # a_1' upward through 0: a_1 minimum, t = 1.5 + 2 k
    assert np.allclose(sec.t, 1.5 + 2.0 * np.arange(len(sec)), atol=1e-9)
    assert np.allclose(sec.a[:, 0], -1.0, atol=1e-3)
    down = poincare_section(traj, "a1", level=0.5, direction="down")
    assert np.allclose(np.sin(np.pi * down.t), 0.5, atol=1e-4)
    with pytest.raises(ValueError, match="coordinate"):
        poincare_section(traj, "adot3")


def test_power_spectrum_dominant_frequency():
    spec = power_spectrum(_harmonic(2.5, t_end=400.0))
    df = spec.freq[1] - spec.freq[0]
    assert spec.dominant[0] == pytest.approx(2.5, abs=df)


def test_kernel_section_equals_stored_trajectory_section():
    man = fg.ConstantPullUp(1.0)
    traj = fg.simulate(BASE, man, 320.0)
    sec = poincare_section(traj, t_min=300.0)
    inp = pack_inputs("t", [BASE], [man], None, 1e-3, 0.0, 320.0)
    st = run_stats(inp, 0.0, 1e-3, 300000, 20000, section=6, max_points=400)
    k = st.n_cross[0]
    assert k == len(sec)
    assert np.allclose(st.cross[0, :k, 0], sec.t, atol=1e-9)
    assert np.allclose(st.cross[0, :k, 1], sec.w, atol=1e-9)
    assert np.allclose(st.cross[0, :k, 2:], sec.x, atol=1e-9)
    assert st.w_max[0] == pytest.approx(traj.w[traj.t > 300.0].max(), abs=1e-12)
    # with fewer slots the kernel keeps the LAST crossings (ring buffer), oldest first
    few = run_stats(inp, 0.0, 1e-3, 300000, 20000, section=6, max_points=16)
    assert few.n_cross[0] == k
    assert np.allclose(few.cross[0, :, 0], sec.t[-16:], atol=1e-9)


def test_three_orbit_cycle_peaks_and_spectrum():
    traj = fg.simulate(BASE, fg.ConstantPullUp(1.0), 400.0, record_dt=0.005)
    sec = poincare_section(traj, t_min=300.0)
    assert count_distinct(sec.x[:, :6], tol=0.01) == 3
    pm = peak_map(traj, t_min=300.0)
    assert count_distinct(pm.w, tol=0.005) == 3
    assert pm.w.max() == pytest.approx(0.641, abs=0.002)
    x, y = pm.return_map
    assert x.size == y.size == pm.w.size - 1
    # every spectral line is a harmonic of the cycle's frequency 1/period
    spec = power_spectrum(traj, t_min=300.0, nperseg=8192)
    f0 = 1.0 / (sec.t[3] - sec.t[0])
    df = spec.freq[1] - spec.freq[0]
    ratio = spec.dominant / f0
    assert np.allclose(ratio, np.round(ratio), atol=2 * df / f0)
