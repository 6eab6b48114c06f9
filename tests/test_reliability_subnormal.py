"""No subnormal slowdown: the kernels zero a state whose components are all below FLUSH_TINY every 64 steps,
identically in every driver, and change nothing before that."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.analysis import lyapunov_exponent
from flutter_gym.maneuvers import encode_maneuvers
from flutter_gym.params import coefficients
from flutter_gym.simulate import default_initial_state

#: below the flutter boundary with strong damping: the response decays to 1e-100 in about 200 tau
DECAY = fg.PanelParams(lam=300.0, damping="high_mach")
DT = 1e-3


def _run(mod, x0: np.ndarray, nsteps: int, rec_every: int, batch: bool) -> np.ndarray:
    coef = kernels.pack(coefficients(DECAY))
    kinds, tabs = encode_maneuvers([fg.ConstantPullUp(1.0)], [DECAY.ag_over_v0sq])
    n_rec = nsteps // rec_every + 1
    if batch:
        out = np.empty((3, n_rec, x0.size))
        done = np.empty(3, dtype=np.int64)
        mod.integrate_batch_serial(np.tile(coef, (3, 1)), np.repeat(kinds, 3), np.repeat(tabs, 3, axis=0),
                                   np.tile(x0, (3, 1)), 0.0, DT, nsteps, rec_every, out, done)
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


def test_lyapunov_of_a_decaying_state_is_unchanged():
    # the state is zeroed after about 200 tau of the 700; -1.3139 without the flush
    assert lyapunov_exponent(DECAY) == pytest.approx(-1.3139, abs=1e-4)


def test_env_state_below_tiny_is_stored_as_zero():
    from flutter_gym.envs import PanelFlutterPullUpEnv

    env = PanelFlutterPullUpEnv(params=DECAY, maneuver_window=1.0, coast_window=1.0)
    x0 = np.zeros(12)
    x0[6] = 1e-103  # stays below 1e-100 over the first control interval
    env.reset(seed=0, options={"x0": x0})
    obs, reward, *_, info = env.step(np.array([-1.0], dtype=np.float32))
    assert np.all(info["panel_state"] == 0.0) and np.all(obs[:12] == 0.0) and np.isfinite(reward)
