"""The env kernel (flutter_gym/kernels/env.py): lane-position independence, serial ==
parallel, agreement with the core RK4, and its reward is reward_terms."""

from __future__ import annotations

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.envs.config import EnvConfig
from flutter_gym.envs.core import BatchCore
from flutter_gym.kernels import layout


def _core(b: int, **kw) -> BatchCore:
    core = BatchCore(EnvConfig(maneuver_window=100.0, **kw), b)
    x0 = np.zeros(12)
    x0[6] = 1.0
    for i in range(b):
        core.reset_lane(i, x0)
    return core


def test_lane_results_do_not_depend_on_the_lane_position():
    """Identical panels give identical bits in every lane and block (B = 1 vs B = 37)."""
    one, many = _core(1), _core(37)
    for k in range(5):
        act = np.full(37, np.sin(k))
        one.step(act[:1])
        many.step(act)
    assert np.array_equal(np.broadcast_to(one.x, many.x.shape), many.x)
    assert np.array_equal(np.broadcast_to(one.stats, many.stats.shape), many.stats)
    assert np.array_equal(np.broadcast_to(one.obs, many.obs.shape), many.obs)


def test_parallel_kernel_equals_serial():
    a, b = _core(40), _core(40)
    rng = np.random.default_rng(1)
    x = a.x + rng.normal(0.0, 0.05, a.x.shape)
    a.x[:] = x
    b.x[:] = x
    for _ in range(3):
        act = rng.uniform(-1, 1, 40)
        np.copyto(a.act, act)
        np.copyto(b.act, act)
        a.mod.env_step(*a.args)
        b.mod.env_step_parallel(*b.args)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.stats, b.stats)


def test_parallel_choice_gives_the_same_episode_and_checks_its_value():
    """parallel=False / True / "auto" (the FastestKernelChooser choice, which switches kernels while it
    times them) step the vector env to the same bits."""
    import gymnasium as gym

    runs = []
    for par in (False, True, "auto"):
        venv = gym.make_vec("PanelFlutterPullUp-v0", num_envs=40, parallel=par)
        obs, _ = venv.reset(seed=5)
        rng = np.random.default_rng(2)
        out = [obs]
        for _ in range(12):
            obs, rew, *_ = venv.step(rng.uniform(-1, 1, (40, 1)).astype(np.float32))
            out += [obs, rew]
        runs.append(np.concatenate([o.ravel() for o in out]))
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    with pytest.raises(ValueError, match="parallel must be True, False or 'auto', got 'yes'"):
        gym.make_vec("PanelFlutterPullUp-v0", num_envs=4, parallel="yes")


def test_constant_load_matches_core_integrator():
    """With n held (no ramp), the env kernel's panel is the core RK4 trajectory."""
    core = _core(1)
    core.nload[0] = 1.0
    core.step(np.array([-1.0]))  # command n = 1: nothing moves the load
    p = core.cfg.params
    x0 = np.zeros(12)
    x0[6] = 1.0
    traj = fg.simulate(p, fg.ConstantPullUp(1.0), 0.1, dt=1e-3, x0=x0)
    np.testing.assert_allclose(core.x[0], np.concatenate((traj.a[-1], traj.adot[-1])), rtol=0, atol=1e-12)
    w = traj.w[1:]
    assert core.stats[0, layout.ST_W2_MEAN] == pytest.approx(np.mean(w**2), rel=1e-9)
    assert core.stats[0, layout.ST_W_MIN] == pytest.approx(w.min(), rel=1e-9)
    assert core.stats[0, layout.ST_W_MAX] == pytest.approx(w.max(), rel=1e-9)


def test_reward_terms_are_the_kernels_reward():
    """The kernel's reward columns are reward_terms of its own inputs (one function)."""
    from flutter_gym.kernels.reward import reward_terms

    core = _core(3, w_effort=0.5)
    rng = np.random.default_rng(4)
    for _ in range(4):
        chaos_prev, ncmd_prev = core.book[:, layout.BOOK_CHAOS].copy(), core.book[:, layout.BOOK_NCMD_PREV].copy()
        core.step(rng.uniform(-1, 1, 3))
        st = core.stats
        for b in range(3):
            terms = reward_terms.py_func(core.cfgv, core.book[b, layout.BOOK_K], False, False,
                                         st[b, layout.ST_W2_MEAN], st[b, layout.ST_LYAPUNOV_STEP], chaos_prev[b],
                                         st[b, layout.ST_NCMD], ncmd_prev[b], st[b, layout.ST_PROGRESS])
            assert terms[:5] == tuple(st[b, layout.ST_TERMS])
            assert terms[5] == core.book[b, layout.BOOK_CHAOS]
            assert st[b, layout.ST_REWARD] == sum(terms[:5])
    assert np.any(st[:, layout.ST_R_EFFORT] < 0.0) and np.all(st[:, layout.ST_R_DEFLECTION] < 0.0)
