"""Static equilibria of Eq. 20 in a steady pull-up: residuals, completeness, stability, physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import flutter_gym as fg
from flutter_gym.analysis import Equilibrium, equilibria
from flutter_gym.analysis.equilibria import static_jacobian, static_residual

PI = math.pi


def residual_from_coefficients(params: fg.PanelParams, a: np.ndarray, n: float) -> np.ndarray:
    """Eq. 20 at rest, written out again from coefficients() (independent of the module)."""
    c = fg.coefficients(params)
    om = (n - 1.0) * params.ag_over_v0sq
    return c.G @ a + c.cubic * a * np.sum(c.s2 * a**2) + c.gamma * om**2 * a - c.p - om * c.v


def full_state_eigenvalues(params: fg.PanelParams, a: np.ndarray, n: float) -> np.ndarray:
    """Eigenvalues of the 2N x 2N linearisation, built from the flat-plate state matrix."""
    c = fg.coefficients(params)
    om = (n - 1.0) * params.ag_over_v0sq
    m = c.linear_matrix(om)
    nm = c.n_modes
    m[nm:, :nm] -= np.diag(c.cubic * np.sum(c.s2 * a**2)) + 2.0 * np.outer(c.cubic * a, c.s2 * a)
    return scipy.linalg.eigvals(m)


def secular_count(params: fg.PanelParams, n: float, s_max: float = 100.0) -> int:
    """Number of equilibria by an independent reduction to one scalar unknown.

    With S = sum s2 a^2 the static equation is linear in a: (K + S C) a = b, C = diag(cubic).
    b = 0: a = 0, plus +-a for each real generalized eigenvalue -S < 0 of (K, C).
    b != 0: roots S >= 0 of phi(S) = a(S)^T diag(s2) a(S) - S, a(S) = (K + S C)^-1 b.
    """
    c = fg.coefficients(params)
    om = (n - 1.0) * params.ag_over_v0sq
    k = c.G + c.gamma * om**2 * np.eye(c.n_modes)
    b = c.p + om * c.v
    if not np.any(b):
        sig = scipy.linalg.eigvals(-k, np.diag(c.cubic))
        return 1 + 2 * int(np.sum((np.abs(sig.imag) < 1e-9 * np.abs(sig)) & (sig.real > 0)))

    def a_of(s: float) -> np.ndarray:
        return np.linalg.solve(k + s * np.diag(c.cubic), b)

    def phi(s: float) -> float:
        a = a_of(s)
        return float(c.s2 @ a**2 - s)

    grid = [np.linspace(0.0, 1.0, 2001), np.geomspace(1.0, s_max, 2001)[1:]]
    # refine around the poles (real S > 0 with K + S C singular), where roots crowd
    sig = scipy.linalg.eigvals(-k, np.diag(c.cubic))
    for pole in sig.real[(np.abs(sig.imag) < 1e-9 * np.abs(sig)) & (sig.real > 0)]:
        off = pole * np.geomspace(1e-12, 0.5, 400)
        grid += [pole - off, pole + off]
    grid = np.unique(np.clip(np.concatenate(grid), 0.0, s_max))
    vals = np.array([phi(s) for s in grid])
    count = 0
    for i in np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]:
        s = scipy.optimize.brentq(phi, grid[i], grid[i + 1], xtol=1e-14)
        a = a_of(s)
        if np.abs(residual_from_coefficients(params, a, n)).max() < 1e-6:  # not a pole
            count += 1
    return count


CASES = [
    (fg.PanelParams(lam=150.0), 1.0),  # flat plate
    (fg.PanelParams(lam=150.0, rx=-3 * PI**2), 3.0),  # paper Fig. 3c: fixed point
    (fg.PanelParams(lam=20.0, rx=-3 * PI**2), 1.0),  # buckled up/down + flat
    (fg.PanelParams(lam=50.0, rx=-1.5 * PI**2), 1.0),
    (fg.PanelParams(lam=100.0, rx=-4 * PI**2), 1.0),  # two buckled pairs
    (fg.PanelParams(lam=5.0, rx=-10 * PI**2), 1.0),  # three buckled pairs
    (fg.PanelParams(lam=30.0, rx=-3 * PI**2, pressure=20.0), 1.0),  # imperfect pitchfork
    (fg.PanelParams(lam=60.0, rx=-3 * PI**2), 2.0),  # maneuver-deflected
    (fg.PanelParams(lam=350.0, pressure=30.0), 3.0),
]


@pytest.fixture(scope="module")
def found() -> list[tuple[fg.PanelParams, float, list[Equilibrium]]]:
    return [(p, n, equilibria(p, n)) for p, n in CASES]


def test_residual_below_1e_10(found):
    for p, n, eqs in found:
        assert eqs, (p, n)
        for e in eqs:
            assert np.abs(residual_from_coefficients(p, e.a, n)).max() < 1e-10
            np.testing.assert_allclose(static_residual(p, e.a, n), residual_from_coefficients(p, e.a, n), atol=1e-10)


def test_all_equilibria_found_and_distinct(found):
    """Newton + deflation finds exactly the equilibria of the independent scalar reduction."""
    for p, n, eqs in found:
        assert len(eqs) == secular_count(p, n), (p, n, [e.w for e in eqs])
        for i, e in enumerate(eqs):
            for f in eqs[i + 1 :]:
                assert np.abs(e.a - f.a).max() > 1e-6


def test_complete_on_random_cases():
    """Seeded random (lam, Rx, P, n), buckled to -10 pi^2 and loaded: same count as the reduction."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        p = fg.PanelParams(
            lam=float(rng.uniform(0, 500)),
            rx=float(rng.uniform(-10, 1) * PI**2),
            pressure=float(rng.choice([0.0, rng.uniform(-80, 80)])),
        )
        n = float(rng.choice([1.0, rng.uniform(0, 4)]))
        assert len(equilibria(p, n)) == secular_count(p, n), (p, n)


def test_eigenvalues_match_full_linearisation(found):
    for p, n, eqs in found:
        for e in eqs:
            ref = full_state_eigenvalues(p, e.a, n)
            # match each reference eigenvalue to ours (scipy's linear_sum_assignment on distance)
            rows, cols = scipy.optimize.linear_sum_assignment(np.abs(ref[:, None] - e.eigenvalues[None, :]))
            np.testing.assert_allclose(e.eigenvalues[cols], ref[rows], rtol=1e-8, atol=1e-8)
            assert e.max_real == pytest.approx(ref.real.max(), abs=1e-8)
            assert e.stable == (ref.real.max() < 0)
            assert e.eigenvalues[0].real == e.max_real
            assert e.w == pytest.approx(float(fg.coefficients(p).sensor @ e.a))


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    for p, n in [(fg.PanelParams(lam=300.0, rx=-2.0, pressure=10.0), 2.5), (fg.PanelParams(n_modes=3), 1.0)]:
        a = 0.3 * rng.standard_normal(p.n_modes)
        jac = static_jacobian(p, a, n)
        h = 1e-6
        fd = np.column_stack(
            [(static_residual(p, a + h * e, n) - static_residual(p, a - h * e, n)) / (2 * h) for e in np.eye(p.n_modes)]
        )
        np.testing.assert_allclose(jac, fd, rtol=1e-7, atol=1e-6 * np.abs(jac).max())


def test_single_mode_buckling_closed_form():
    """N = 1: g11 = pi^4 + pi^2 Rx < 0 buckles to a^2 = -g11/cubic_1, where k = -2 g11."""
    p = fg.PanelParams(n_modes=1, lam=10.0, rx=-3 * PI**2)
    c = fg.coefficients(p)
    g11 = PI**4 + PI**2 * p.rx
    eqs = equilibria(p)
    amp = math.sqrt(-g11 / c.cubic[0])
    np.testing.assert_allclose([e.a[0] for e in eqs], [-amp, 0.0, amp], atol=1e-12)
    flat, up = eqs[1], eqs[2]
    assert not flat.stable and flat.max_real == pytest.approx((-c.delta + math.sqrt(c.delta**2 - 4 * g11)) / 2)
    k = -2.0 * g11
    s = (-c.delta + 1j * math.sqrt(4 * k - c.delta**2)) / 2
    assert up.stable
    np.testing.assert_allclose(sorted(up.eigenvalues, key=lambda z: z.imag), [s.conjugate(), s], rtol=1e-12)


def test_buckled_states_come_in_pairs_without_load():
    """P = 0, n = 1, Rx = -3 pi^2 (paper Sec. III.B): flat (unstable) + buckled up/down."""
    for lam in (5.0, 20.0, 60.0, 100.0):
        eqs = equilibria(fg.PanelParams(lam=lam, rx=-3 * PI**2))
        assert len(eqs) == 3
        down, flat, up = eqs
        np.testing.assert_allclose(down.a, -up.a, atol=1e-12)
        np.testing.assert_allclose(down.eigenvalues, up.eigenvalues, atol=1e-8)
        assert np.all(flat.a == 0) and not flat.stable
        assert up.stable and down.stable and up.w > 0.5


def test_maneuver_deflects_plate_down_pressure_up():
    """Paper Secs. III.C-D: the pull-up deflects the panel to negative w; the static pressure
    acts the other way and makes the deflection less negative."""
    w = {}
    for pressure in (0.0, 30.0, 60.0):
        (e,) = equilibria(fg.PanelParams(lam=300.0, pressure=pressure), 3.0)
        w[pressure] = e.w
    assert w[0.0] < w[30.0] < w[60.0]
    assert w[0.0] < 0.0
    (e1,) = equilibria(fg.PanelParams(lam=300.0, pressure=60.0), 1.0)
    assert e1.w > 0.0
    # the maneuver adds an equivalent pressure -(beta lam/mu)(a/h) Omega: n = 3 at P = 0
    # equals n = 1 at that pressure (up to the tiny gamma Omega^2 stiffness)
    p = fg.PanelParams(lam=300.0)
    p_eq = -(p.beta * p.lam / p.mu) / p.h_over_a * float(p.omega(3.0))
    (e_eq,) = equilibria(fg.PanelParams(lam=300.0, pressure=p_eq), 1.0)
    (e3,) = equilibria(p, 3.0)
    np.testing.assert_allclose(e3.a, e_eq.a, rtol=1e-4)


def test_deterministic():
    p = fg.PanelParams(lam=100.0, rx=-4 * PI**2)
    a1 = [e.a for e in equilibria(p, seed=3)]
    a2 = [e.a for e in equilibria(p, seed=3)]
    assert all(np.array_equal(x, y) for x, y in zip(a1, a2, strict=True))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_bad_load_factor_value(bad):
    with pytest.raises(ValueError, match=r"load_factor.*(nan|inf)"):
        equilibria(fg.PanelParams(), bad)


@pytest.mark.parametrize("bad", ["3", None, True])
def test_bad_load_factor_type(bad):
    with pytest.raises(TypeError, match="load_factor"):
        equilibria(fg.PanelParams(), bad)


def test_bad_params():
    with pytest.raises(TypeError, match="PanelParams.*dict"):
        equilibria({"lam": 100.0})
    with pytest.raises(ValueError, match="n_random"):
        equilibria(fg.PanelParams(), n_random=-1)
