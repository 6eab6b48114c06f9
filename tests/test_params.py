"""PanelParams validation and the coefficients of Eq. 20-21, entry by entry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.params import NegativeDampingWarning

PI = math.pi


def test_defaults_are_the_papers_values():
    p = fg.PanelParams()
    assert (p.n_modes, p.mu_over_mach, p.alpha, p.nu, p.h_over_a, p.mach) == (6, 0.023, 1.0, 0.3, 0.008, 1.3)
    assert (p.ag_over_v0sq, p.sensor_z, p.pressure, p.rx, p.damping) == (1.45e-5, 0.75, 0.0, 0.0, "paper")
    assert p.beta == pytest.approx(math.sqrt(1.3**2 - 1))
    assert p.mu == pytest.approx(0.023 * 1.3)


@pytest.mark.parametrize(
    "field, value, allowed",
    [
        ("n_modes", 0, "1..32"),
        ("n_modes", 33, "1..32"),
        ("lam", -1.0, ">= 0"),
        ("lam", math.nan, "finite"),
        ("rx", math.inf, "finite"),
        ("pressure", -math.inf, "finite"),
        ("mach", 1.0, "> 1"),
        ("mach", 0.8, "> 1"),
        ("h_over_a", 0.0, "> 0"),
        ("nu", 0.5, "[0, 0.5)"),
        ("nu", -0.1, "[0, 0.5)"),
        ("alpha", 0.0, "(0, 1]"),
        ("alpha", 1.5, "(0, 1]"),
        ("sensor_z", 1.0, "(0, 1)"),
        ("sensor_z", 0.0, "(0, 1)"),
        ("mu_over_mach", 0.0, "> 0"),
        ("ag_over_v0sq", -1e-5, ">= 0"),
        ("damping", "dowell", "paper"),
    ],
)
def test_bad_values_name_field_value_and_allowed(field, value, allowed):
    with pytest.raises(ValueError) as err:
        fg.PanelParams(**{field: value})
    msg = str(err.value)
    assert field in msg and repr(value) in msg and allowed in msg


@pytest.mark.parametrize("field, value", [("n_modes", 6.0), ("n_modes", True), ("lam", "150"), ("mach", None)])
def test_wrong_types_raise_type_error(field, value):
    with pytest.raises(TypeError, match=field):
        fg.PanelParams(**{field: value})


def test_frozen_and_replace():
    p = fg.PanelParams(lam=150.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.lam = 1.0  # type: ignore[misc]
    q = dataclasses.replace(p, lam=200.0)
    assert q.lam == 200.0 and p.lam == 150.0
    with pytest.raises(ValueError, match="lam"):
        dataclasses.replace(p, lam=-5.0)


def test_stiffness_matrix_entries():
    lam, rx = 200.0, -1.5 * PI**2
    G = fg.coefficients(fg.PanelParams(lam=lam, rx=rx)).G
    assert G[0, 1] == pytest.approx(-8 * lam / 3)  # g_12 = 2 lam 2/(1-4) * 2
    assert G[1, 0] == pytest.approx(+8 * lam / 3)
    assert G[0, 3] == pytest.approx(-16 * lam / 15)  # g_14 = 2 lam 4/(1-16) * 2
    assert G[2, 1] == pytest.approx(2 * lam * 6 / 5 * 2)  # g_32 = 2 lam 6/(9-4) * 2
    assert G[0, 2] == 0.0 and G[1, 3] == 0.0  # r + s even: no aerodynamic coupling
    for r in range(1, 7):
        assert G[r - 1, r - 1] == pytest.approx((r * PI) ** 2 * rx + (r * PI) ** 4)
    assert np.allclose(G + G.T, 2 * np.diag(np.diag(G)))  # aerodynamic part antisymmetric


def test_load_vectors_and_scalars():
    p = fg.PanelParams(lam=150.0, pressure=30.0)
    c = fg.coefficients(p)
    beta, mu, a_h = math.sqrt(1.3**2 - 1), 0.023 * 1.3, 1 / 0.008
    assert c.p[0] == pytest.approx(4 * 30.0 / PI) and c.p[1] == 0.0 and c.p[2] == pytest.approx(4 * 30.0 / (3 * PI))
    assert c.v[0] == pytest.approx(-4 * beta * 150 / mu * a_h / PI) and c.v[1] == 0.0
    assert c.d[0] == pytest.approx(+2 / PI * math.sqrt(beta * 150 / mu) * a_h)
    assert c.d[1] == pytest.approx(-2 / (2 * PI) * math.sqrt(beta * 150 / mu) * a_h)
    assert c.gamma == pytest.approx(-beta * 150 / mu)
    printed = (1.3**2 - 2) / (1.3**2 - 1)
    assert printed < 0
    assert c.delta == pytest.approx(abs(printed) * math.sqrt(150 * 0.023))
    assert c.sensor == pytest.approx(np.sin(0.75 * PI * np.arange(1, 7)))


def test_damping_conventions():
    base = math.sqrt(150 * 0.023)
    printed = (1.3**2 - 2) / (1.3**2 - 1)
    assert fg.coefficients(fg.PanelParams(damping="high_mach")).delta == pytest.approx(base)
    with pytest.warns(NegativeDampingWarning, match="negative"):
        c = fg.coefficients(fg.PanelParams(damping="signed"))
    assert c.delta == pytest.approx(printed * base) and c.delta < 0
    c2 = fg.coefficients(fg.PanelParams(damping="signed", mach=2.0))  # M > sqrt 2: positive, no warning
    assert c2.delta > 0


def test_cubic_term_for_two_mode_state():
    """f_r = 3 r^2 pi^4 alpha (1 - nu^2) a_r (a_1^2 + 4 a_2^2), via the compiled rhs."""
    p = fg.PanelParams(n_modes=2, lam=0.0, alpha=0.7, nu=0.25, ag_over_v0sq=0.0)
    c = fg.coefficients(p)
    a1, a2 = 0.3, -0.2
    x = np.array([a1, a2, 0.0, 0.0])
    out = np.empty(4)
    kernels.kernels_for(2).rhs(kernels.pack(c), 0.0, 0.0, x, out)
    k = 3 * PI**4 * 0.7 * (1 - 0.25**2)
    s = a1**2 + 4 * a2**2
    f1, f2 = k * a1 * s, 4 * k * a2 * s
    assert out[2] == pytest.approx(-(PI**4 * a1) - f1, rel=1e-13)
    assert out[3] == pytest.approx(-(16 * PI**4 * a2) - f2, rel=1e-13)


def test_rhs_all_terms_against_numpy():
    """Every term of Eq. 20 at a random state with maneuver terms on."""
    p = fg.PanelParams(lam=250.0, rx=-2.0, pressure=12.0)
    c = fg.coefficients(p)
    x = np.random.default_rng(3).normal(size=12)
    om, omd = 3e-4, -2e-3
    a, v = x[:6], x[6:]
    expect = (
        c.p + omd * c.d + om * c.v - c.delta * v - c.G @ a - c.cubic * a * np.sum(c.s2 * a * a) - c.gamma * om**2 * a
    )
    out = np.empty(12)
    kernels.kernels_for(6).rhs(kernels.pack(c), om, omd, x, out)
    assert np.allclose(out[:6], v, rtol=0, atol=0)
    assert np.allclose(out[6:], expect, rtol=1e-13, atol=1e-10)


def test_coefficient_arrays_are_read_only():
    c = fg.coefficients(fg.PanelParams())
    with pytest.raises(ValueError):
        c.G[0, 0] = 1.0


def test_linear_matrix():
    c = fg.coefficients(fg.PanelParams(lam=100.0))
    A = c.linear_matrix(omega=0.0)
    assert A.shape == (12, 12)
    assert np.trace(A) == pytest.approx(-6 * c.delta)


def test_stiffness_is_lam_times_constant_pattern_plus_diagonal():
    from flutter_gym.params import aero_pattern

    A2 = aero_pattern(2)
    assert A2 == pytest.approx(np.array([[0.0, -8 / 3], [8 / 3, 0.0]]))
    p = fg.PanelParams(lam=321.0, rx=-2.5)
    c = fg.coefficients(p)
    r = np.arange(1, 7)
    assert np.allclose(c.G, 321.0 * aero_pattern(6) + np.diag((r * PI) ** 2 * -2.5 + (r * PI) ** 4), rtol=1e-15)
    assert c.lam == 321.0 and c.kappa == pytest.approx(3 * PI**4 * (1 - 0.09))
    assert np.allclose(c.cubic, c.kappa * r**2)


def test_pack_checks_the_structure_the_kernels_are_generated_for():
    """The generated step keeps only lam, diag(G) and the odd-mode pressure / Omega terms:
    pack refuses coefficients without that structure (a changed assembly fails loudly)."""
    c = fg.coefficients(fg.PanelParams(pressure=5.0, n_modes=5))
    assert np.all(c.p[1::2] == 0.0) and np.all(c.v[1::2] == 0.0) and np.all(c.p[0::2] > 0.0)
    assert kernels.pack(c).shape == (kernels.coef_size(5),)
    G = c.G.copy()
    G[0, 2] = 1.0
    for bad in (
        dataclasses.replace(c, G=G),
        dataclasses.replace(c, p=np.ones(5)),
        dataclasses.replace(c, v=np.ones(5)),
    ):
        with pytest.raises(ValueError, match="G = lam A \\+ diag and p_r = v_r = 0 for even r"):
            kernels.pack(bad)


def test_mach_beyond_range_is_a_value_error():
    with pytest.raises(ValueError, match=r"PanelParams.mach must be > 1 and <= 1e100"):
        fg.PanelParams(mach=1e300)
    p = fg.PanelParams(mach=1e100)
    assert math.isfinite(p.beta) and math.isfinite(p.damping_factor)
