"""The compiled inner loops of flutter_boundary against their numpy/scipy definitions, and
flutter_boundary's values pinned against the previous (uncompiled) implementation."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

import flutter_gym as fg
from flutter_gym.analysis import equilibria, flutter_boundary
from flutter_gym.analysis.equilibria import _starts, _Static
from flutter_gym.analysis.flutter import _LamModel, _random_starts
from flutter_gym.kernels import flutter as nb

PI = math.pi
BASE = fg.PanelParams(rx=-3 * PI**2)

#: (n_modes, rx, pressure, load factor, lam_c) from the implementation before the tracking
#: was compiled (numpy eigenvalues, scipy brentq, equilibria's starts in Python).
PREVIOUS = [
    (6, 0.0, 0.0, 1.0, 343.5902211231685),
    (6, 0.0, 0.0, 3.0, 348.9472368528316),
    (6, 0.0, 60.0, 2.0, 351.24627408588145),
    (6, -1.5 * PI**2, 0.0, 2.0, 230.03764872812417),
    (6, -3 * PI**2, 0.0, 1.0, 121.85089786945585),
    (6, -3 * PI**2, 0.0, 1.28, 125.20491949214745),
    (6, -3 * PI**2, 0.0, 3.0, 158.14102865906085),
    (6, 0.0, -60.0, 1.0, 358.33014420746593),
    (2, 0.0, 0.0, 1.0, 274.2334756817962),
    (8, 0.0, 0.0, 1.0, 343.824160149893),
    (6, -6 * PI**2, 0.0, 1.0, 114.19849035505054),
    (6, -5 * PI**2, 20.0, 2.0, 125.20849954050755),
    (6, 2 * PI**2, 0.0, 0.5, 513.0813232853187),
    (6, -15.823448177184483, -75.59054188110906, 2.690716566096391, 306.7233021308619),
    (6, -48.63411820589531, -15.501922168459316, 1.0, 126.87779163816482),
]


@pytest.mark.parametrize("n_modes, rx, pressure, n, lam_c", PREVIOUS)
def test_same_values_as_before(n_modes, rx, pressure, n, lam_c):
    params = fg.PanelParams(n_modes=n_modes, rx=rx, pressure=pressure)
    assert flutter_boundary(params, n) == pytest.approx(lam_c, rel=1e-9)


@pytest.mark.parametrize("n", [1.0, 1.28])
def test_buckled_base_case_is_the_first_loss_of_stability(n):
    """lam = 150, Rx = -3 pi^2: a stable equilibrium just below lam_c, none just above,
    and none on a grid up to 1.25 lam_c (the paper's n = 1 cycle and n = 1.28 chaos)."""
    lam_c = flutter_boundary(BASE, n)
    assert lam_c == pytest.approx({1.0: 121.85090, 1.28: 125.20492}[n], abs=1e-5)
    assert any(e.stable for e in equilibria(replace(BASE, lam=lam_c - 1e-3), n))
    for lam in np.linspace(lam_c + 1e-3, 1.25 * lam_c, 6):
        assert not any(e.stable for e in equilibria(replace(BASE, lam=float(lam)), n))


@pytest.mark.parametrize(
    "params, n, lam",
    [
        (BASE, 1.0, 114.2),
        (BASE, 1.28, 131.3),
        (fg.PanelParams(pressure=60.0), 2.0, 340.0),
        (fg.PanelParams(n_modes=3, rx=-5 * PI**2), 1.0, 80.0),
    ],
)
def test_starts_as_equilibria(params, n, lam):
    """The compiled starts are equilibria's starts (same order, to rounding)."""
    model = _LamModel.build(params, n)
    prob = _Static(k=model.k(lam), b=model.b(lam), cubic=model.cubic, s2=model.s2)
    ref = np.array(_starts(prob, 12, 0))
    rz, ru, rzmax = _random_starts(model.p.size, 12, 0)
    out = np.empty((6 + 4 * model.p.size + 12, model.p.size))
    cnt = nb._starts(model.k(lam), model.b(lam), model.arrays[6], model.arrays[7], rz, ru, rzmax, out)
    assert cnt == len(ref)
    np.testing.assert_allclose(out[:cnt], ref, rtol=1e-12, atol=1e-12)


def test_eigenvalues_as_lapack():
    rng = np.random.default_rng(3)
    for n in (1, 2, 6, 9):
        a = rng.standard_normal((n, n))
        wr, wi = np.empty(n), np.empty(n)
        assert nb._eigvals(a, wr, wi)
        np.testing.assert_allclose(
            np.sort_complex(wr + 1j * wi), np.sort_complex(np.linalg.eigvals(a)), rtol=1e-12, atol=1e-12
        )
        delta = 0.7
        m_ref = ((-delta + np.sqrt(delta**2 - 4 * np.linalg.eigvals(a).astype(complex)).real) / 2).max()
        assert nb._max_real(a, delta) == pytest.approx(m_ref, rel=1e-12, abs=1e-12)
        b = np.diag(rng.uniform(0.5, 2.0, n))
        sr, si, v = np.empty(n), np.empty(n), np.empty((n, n), complex)
        assert nb._geneig(a, b, sr, si, v)
        w_ref, v_ref = scipy.linalg.eig(a, b)
        np.testing.assert_allclose(sr + 1j * si, w_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(v, v_ref, rtol=1e-10, atol=1e-12)


def test_compiled_caches_are_guarded():
    """A damaged numba cache entry of the compiled loops is recompiled, not fatal
    (kernels' guard, as for the generated kernels)."""
    from flutter_gym.kernels import cache, numba_internals

    for fn in (nb.stable_equilibria, nb.track_branch, nb.flat_plate_lam):
        assert isinstance(cache.disk_cache(fn), numba_internals.GuardedCache)
