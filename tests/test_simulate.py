"""simulate(): RK4 order, agreement with scipy, the linear limit, batches, bad input, and no
subnormal slowdown: the integrators zero a state whose components are all below FLUSH_TINY
every 64 steps, identically in every driver, and change nothing before that."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.maneuvers import encode_maneuvers
from flutter_gym.params import coefficients
from flutter_gym.simulate import DivergenceWarning, SimulationDiverged, default_initial_state, max_stable_dt
from tests.helpers import BASE, DECAY


def numpy_rhs(p: fg.PanelParams, man: fg.Maneuver):
    c = fg.coefficients(p)
    n = p.n_modes

    def f(t, x):
        a, v = x[:n], x[n:]
        om, omd = float(man.omega(t, p.ag_over_v0sq)), float(man.omega_rate(t, p.ag_over_v0sq))
        acc = (
            c.p
            + omd * c.d
            + om * c.v
            - c.delta * v
            - c.G @ a
            - c.cubic * a * np.sum(c.s2 * a * a)
            - c.gamma * om**2 * a
        )
        return np.concatenate((v, acc))

    return f


def test_default_initial_state_is_the_papers():
    x0 = default_initial_state(6)
    assert x0[6] == 1.0 and np.count_nonzero(x0) == 1
    tr = fg.simulate(BASE, fg.ConstantPullUp(1.0), 0.01)
    assert np.array_equal(tr.x[0], x0)
    assert tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(0.01)


def test_fourth_order_convergence():
    """Halving dt cuts the error ~16x (sinusoidal pull-up, breakpoints on the step grid)."""
    man = fg.SinusoidalPullUp(2.0, t_start=0.5, t_end=1.5)
    final = lambda dt: fg.simulate(BASE, man, 2.0, dt=dt, record_dt=2.0).x[-1]  # noqa: E731
    ref = final(1e-3 / 32)
    e1 = np.max(np.abs(final(1e-3) - ref))
    e2 = np.max(np.abs(final(5e-4) - ref))
    e3 = np.max(np.abs(final(2.5e-4) - ref))
    assert 14 < e1 / e2 < 18.5 and 14 < e2 / e3 < 18.5, (e1, e2, e3)


def test_agrees_with_dop853():
    """Non-chaotic 5-tau case with a sinusoidal pull-up, against solve_ivp(DOP853, rtol=1e-11)."""
    p = fg.PanelParams(lam=200.0, rx=-1.0 * math.pi**2)
    man = fg.SinusoidalPullUp(3.0, t_start=1.0, t_end=4.0)
    sol = solve_ivp(
        numpy_rhs(p, man),
        (0.0, 5.0),
        default_initial_state(6),
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        t_eval=np.linspace(0, 5, 51),
    )
    tr = fg.simulate(p, man, 5.0, dt=1.25e-4, record_dt=0.1)
    assert np.max(np.abs(tr.x - sol.y.T)) < 1e-7
    assert np.max(np.abs(tr.w - sol.y[:6].T @ fg.coefficients(p).sensor)) < 1e-8


def test_linear_limit_decay_rate_equals_least_damped_eigenvalue():
    """Tiny amplitude, P = 0, n = 1, below flutter: each eigen-coordinate decays at Re(s)."""
    p = fg.PanelParams(lam=150.0)
    A = fg.coefficients(p).linear_matrix()
    s, V = np.linalg.eig(A)
    x0 = 1e-7 * default_initial_state(6)
    T = 20.0
    tr = fg.simulate(p, None, T, dt=5e-4, x0=x0, record_dt=T)
    y0, yT = np.linalg.solve(V, tr.x[0]), np.linalg.solve(V, tr.x[-1])
    big = np.abs(y0) > 1e-3 * np.abs(y0).max()
    rates = np.log(np.abs(yT[big]) / np.abs(y0[big])) / T
    least_damped = s.real.max()
    assert np.allclose(rates, s.real[big], rtol=1e-5)
    assert rates.max() == pytest.approx(least_damped, rel=1e-5)
    assert least_damped == pytest.approx(-fg.coefficients(p).delta / 2, rel=1e-9)


def test_base_case_reaches_the_large_limit_cycle():
    """lam = 150, Rx = -3 pi^2, n = 1 from a_1' = 1: the three-orbit cycle, |w/h| ~ 0.641."""
    tr = fg.simulate(BASE, None, 40.0, dt=1e-3, record_dt=0.002)
    tail = tr.w[tr.t > 30.0]
    assert tail.max() == pytest.approx(0.641, abs=0.003)
    assert tail.min() == pytest.approx(-0.641, abs=0.003)


def test_batch_equals_singles():
    params = [
        BASE,
        fg.PanelParams(lam=300.0),
        fg.PanelParams(lam=120.0, rx=-4 * math.pi**2, pressure=5.0),
        BASE,
        fg.PanelParams(lam=355.0, pressure=60.0),
    ]
    mans = [
        fg.ConstantPullUp(1.0),
        fg.ConstantPullUp(3.0),
        fg.SinusoidalPullUp(2.0, 0.3, 1.3),
        fg.ScheduledPullUp([0.0, 0.5, 1.0], [1.0, 4.0, 2.0]),
        fg.ConstantPullUp(2.0),
    ]
    x0 = np.random.default_rng(1).normal(scale=0.3, size=(5, 12))
    batch = fg.simulate(params, mans, 2.0, dt=1e-3, x0=x0, record_dt=0.01)
    assert batch.batched and batch.w.shape == (5, 201) and not batch.diverged.any()
    for i in range(5):
        single = fg.simulate(params[i], mans[i], 2.0, dt=1e-3, x0=x0[i], record_dt=0.01)
        assert np.max(np.abs(single.x - batch.x[i])) <= 1e-12
        assert np.array_equal(single.load_factor, batch.load_factor[i])


@pytest.mark.parametrize("n_modes", [6, 5])
def test_single_kernel_matches_the_batch_bit_for_bit(n_modes):
    """The single kernel runs even N on mode pairs (2-lane vectors) and odd N in scalars; both
    give the batched kernel's bits, for constant, pulsed (the hoisted sin/cos of the half-step)
    and scheduled maneuvers, across the pulse's ends."""
    p = fg.PanelParams(n_modes=n_modes)
    mans = [
        fg.ConstantPullUp(1.0),
        fg.ConstantPullUp(3.0),
        fg.SinusoidalPullUp(2.0, 0.3, 1.3),
        fg.SinusoidalPullUp(3.0, 1.0, 2.5),
        fg.ScheduledPullUp([0.0, 0.5, 1.0], [1.0, 4.0, 2.0]),
    ]
    batch = fg.simulate(p, mans, 3.0, dt=1e-3, record_dt=0.01)
    for i, man in enumerate(mans):
        assert np.array_equal(fg.simulate(p, man, 3.0, dt=1e-3, record_dt=0.01).x, batch.x[i])


def test_batch_of_many_lanes_and_shared_inputs():
    """B = 19 (not a multiple of the SIMD block) from one params and a batch of x0."""
    x0 = np.tile(default_initial_state(6), (19, 1))
    x0[:, 0] = np.linspace(-0.5, 0.5, 19)
    batch = fg.simulate(BASE, fg.ConstantPullUp(1.3), 1.0, x0=x0, record_dt=0.5)
    for i in (0, 7, 18):
        single = fg.simulate(BASE, fg.ConstantPullUp(1.3), 1.0, x0=x0[i], record_dt=0.5)
        assert np.array_equal(single.x, batch.x[i])


def test_record_dt_decimates():
    full = fg.simulate(BASE, None, 0.5, dt=1e-3)
    dec = fg.simulate(BASE, None, 0.5, dt=1e-3, record_dt=0.05)
    assert np.array_equal(dec.x, full.x[::50])
    assert np.allclose(dec.t, full.t[::50])
    with pytest.raises(ValueError, match="whole multiple"):
        fg.simulate(BASE, None, 0.5, dt=1e-3, record_dt=0.0015)


def test_dt_beyond_rk4_stability_is_refused_with_a_stable_dt():
    limit = max_stable_dt(BASE)
    assert 0.005 < limit < 0.01  # stiffest mode (6 pi)^4 ~ 1.3e5: |s| ~ 355
    with pytest.raises(ValueError, match=r"dt=0.02 exceeds RK4's stability limit .* use dt <= "):
        fg.simulate(BASE, None, 1.0, dt=0.02)
    tr = fg.simulate(BASE, None, 1.0, dt=0.9 * limit)
    assert np.isfinite(tr.w).all()


def test_divergence_is_reported_not_silent():
    x0 = default_initial_state(6)
    x0[0] = 40.0  # the cubic stiffening takes the stiffest mode far beyond RK4's limit
    with pytest.raises(SimulationDiverged) as err:
        fg.simulate(BASE, None, 1.0, dt=1e-3, x0=x0)
    part = err.value.trajectory
    assert part.diverged and 0.0 < err.value.t_diverged < 1.0
    ok = part.t < err.value.t_diverged
    assert np.isfinite(part.x[ok]).all() and np.isnan(part.x[~ok]).all()
    both = np.stack([default_initial_state(6), x0])
    with pytest.warns(DivergenceWarning, match="1 of 2"):
        tr = fg.simulate(BASE, None, 1.0, dt=1e-3, x0=both, record_dt=0.01)
    assert tr.diverged.tolist() == [False, True]
    assert np.isfinite(tr.w[0]).all() and np.isnan(tr.w[1, -1])
    assert np.isnan(tr.t_diverged[0]) and 0 < tr.t_diverged[1] < 1.0


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(t_end=0.0), ValueError, "t_end"),
        (dict(t_end=math.nan), ValueError, "t_end"),
        (dict(dt=0.0), ValueError, "dt"),
        (dict(dt=-1e-3), ValueError, "dt"),
        (dict(dt=math.inf), ValueError, "dt"),
        (dict(record_dt=-0.1), ValueError, "record_dt"),
        (dict(x0=np.zeros(5)), ValueError, r"x0 must have shape \(12,\)"),
        (dict(x0=np.full(12, np.nan)), ValueError, "x0 must be finite"),
        (dict(params="lam=150"), TypeError, "PanelParams"),
        (dict(maneuver=2.0), TypeError, "Maneuver"),
        (dict(params=[BASE, fg.PanelParams(n_modes=4)]), ValueError, "same n_modes"),
        (dict(params=[BASE, BASE], maneuver=[fg.ConstantPullUp()] * 3), ValueError, "disagree"),
        (dict(t_start=math.nan), ValueError, "t_start"),
    ],
)
def test_bad_input(kwargs, exc, match):
    args = dict(params=BASE, maneuver=None, t_end=1.0)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        fg.simulate(**args)


def test_t_start_shifts_time_dependent_maneuvers():
    man = fg.SinusoidalPullUp(2.0, t_start=1.0, t_end=2.0)
    tr = fg.simulate(BASE, man, 2.0, t_start=1.0, record_dt=0.5)
    assert tr.t.tolist() == [1.0, 1.5, 2.0]
    assert tr.load_factor[1] == pytest.approx(2.0)


def test_inline_pulse_sincos_matches_libm_to_rounding():
    """The half-sine pulse's inline polynomials agree with math.sin/cos over the pulse's
    whole phase range (plus the breakpoint tolerance) to a few ulps."""
    from numba import njit

    from flutter_gym import kernels

    sincos = njit(kernels.kernels_for(2).sincos_pulse.py_func)
    ph = np.linspace(-0.1, math.pi + 0.1, 20001)
    got = np.array([sincos(x) for x in ph])
    assert np.max(np.abs(got[:, 0] - np.sin(ph))) < 5e-16
    assert np.max(np.abs(got[:, 1] - np.cos(ph))) < 5e-16


DT = 1e-3


def _run(mod, x0: np.ndarray, nsteps: int, rec_every: int, batch: bool) -> np.ndarray:
    coef = kernels.pack(coefficients(DECAY))
    kinds, tabs = encode_maneuvers([fg.ConstantPullUp(1.0)], [DECAY.ag_over_v0sq])
    n_rec = nsteps // rec_every + 1
    if batch:
        out = np.empty((3, n_rec, x0.size))
        done = np.empty(3, dtype=np.int64)
        mod.integrate_batch_serial(
            np.tile(coef, (3, 1)),
            np.repeat(kinds, 3),
            np.repeat(tabs, 3, axis=0),
            np.tile(x0, (3, 1)),
            0.0,
            DT,
            nsteps,
            rec_every,
            out,
            done,
        )
        assert np.all(done == nsteps)
        return out[1]
    out = np.empty((n_rec, x0.size))
    assert mod.integrate_single(coef, kinds[0], tabs[0], x0, 0.0, DT, nsteps, rec_every, out) == nsteps
    return out


def test_every_driver_flushes_at_the_same_threshold():
    from flutter_gym.kernels import analysis, env, integrators

    assert analysis.TINY == env.TINY == kernels.FLUSH_TINY
    assert inspect.signature(integrators.make_integrators).parameters["tiny"].default == kernels.FLUSH_TINY
    assert kernels.FLUSH_TINY > 1e-150  # squares of kept components stay normal numbers


def test_decaying_run_has_no_subnormals_and_single_equals_batch():
    mod = kernels.kernels_for(6)
    x0 = default_initial_state(6)
    nsteps, rec = 400_000, 1000  # 400 tau: without the flush the state ends near 1e-200
    single = _run(mod, x0, nsteps, rec, batch=False)
    batch = _run(mod, x0, nsteps, rec, batch=True)
    assert np.array_equal(single, batch)
    a = np.abs(single)
    assert np.all((a == 0.0) | (a >= 1e-110)), "a subnormal-range state survived"
    assert np.all(single[-1] == 0.0)
    assert np.max(a[100]) > 1e-60  # still decaying normally at 100 tau


def _unflushed_module():
    """The same integrators with the flush threshold 0 (no flush), compiled in memory."""
    from flutter_gym.kernels import cache, integrators

    name = "flutter_gym_kernels_n6_noflush_test"
    g = cache.exec_module(name, kernels._source(6), f"<{name}>")
    return integrators.make_integrators(g, cache.make_jit(None, name), tiny=0.0)


@pytest.mark.slow
def test_flush_changes_nothing_before_the_flush_point():
    ref_mod = _unflushed_module()
    mod = kernels.kernels_for(6)
    x0 = default_initial_state(6)
    nsteps, rec = 64 * 4000, 64  # 256 tau, records at the flush steps
    for batch in (False, True):
        new = _run(mod, x0, nsteps, rec, batch)
        old = _run(ref_mod, x0, nsteps, rec, batch)
        tiny = np.all(np.abs(old) < kernels.FLUSH_TINY, axis=1)
        first = int(np.argmax(tiny))
        assert 0 < first < len(old) - 1  # the run crosses the threshold
        np.testing.assert_array_equal(new[:first], old[:first])  # bit for bit before
        assert np.max(np.abs(new - old)) < 10 * kernels.FLUSH_TINY  # and of the order of TINY after
