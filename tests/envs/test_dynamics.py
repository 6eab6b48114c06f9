"""The env's dynamics: seeding, the starting limit cycles, the reward terms and termination, the
agreement with fg.simulate, and the env kernel (flutter_gym/kernels/env.py): lane-position
independence, serial == parallel, the core RK4, its reward is reward_terms."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.envs import PRESETS, PanelFlutterPullUpEnv
from flutter_gym.envs.config import EnvConfig
from flutter_gym.envs.core import BatchCore, attractor_samples
from flutter_gym.kernels import layout
from tests.helpers import DECAY, SHORT


def _rollout(env, seed: int, actions: np.ndarray):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info["panel_state"], info["reward_terms"]))
        if term or trunc:
            break
    return out


def test_same_seed_bit_identical_episode():
    acts = np.random.default_rng(5).uniform(-1, 1, (40, 1)).astype(np.float32)
    a = _rollout(PanelFlutterPullUpEnv(**SHORT), 11, acts)
    b = _rollout(PanelFlutterPullUpEnv(**SHORT), 11, acts)
    c = _rollout(PanelFlutterPullUpEnv(**SHORT), 12, acts)
    assert np.array_equal(a[0], b[0]) and not np.array_equal(a[0], c[0])
    assert len(a) == len(b) == 31
    for x, y in zip(a[1:], b[1:]):
        assert np.array_equal(x[0], y[0]) and x[1] == y[1] and x[2:4] == y[2:4]
        assert np.array_equal(x[4], y[4]) and x[5] == y[5]


def test_terminated_on_structural_limit_with_reason():
    env = PanelFlutterPullUpEnv(structural_limit=0.3, **SHORT)
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(np.array([0.0], np.float32))
    assert term and not trunc and info["reason"] == "structural_limit"
    assert info["reward_terms"]["termination"] == -100.0
    assert info["reward_terms"]["turn"] < 0.0  # the turn was missed too
    assert sum(info["reward_terms"].values()) == r


def test_starting_states_on_the_two_limit_cycles():
    """The large cycle has |w/h| max 0.641, the small one 0.365 (lead's facts, this model)."""
    p = PanelParams_default()
    big = attractor_samples(p, 1e-3, "large_lco")
    small = attractor_samples(p, 1e-3, "small_lco")
    s = fg.coefficients(p).sensor
    assert np.max(np.abs(big[:, :6] @ s)) == pytest.approx(0.641, abs=2e-3)
    assert np.max(np.abs(small[:, :6] @ s)) == pytest.approx(0.365, abs=2e-3)
    # exactly one period: the first and last samples are one step apart on the orbit
    assert 600 < big.shape[0] < 800
    env = PanelFlutterPullUpEnv()
    starts = {tuple(env.reset(seed=s)[1]["panel_state"]) for s in range(5)}
    assert len(starts) == 5  # random phase
    assert env.reset(seed=0, options={"start": "paper"})[1]["panel_state"][6] == 1.0


def PanelParams_default() -> fg.PanelParams:
    return PanelFlutterPullUpEnv().params


def test_chaos_estimate_separates_periodic_from_chaotic():
    """Online FTLE (5 tau EMA) stays near 0 on the limit cycle, clearly > 0 in the chaotic
    preset (numbers of experiments/env_defaults/study_env_defaults.py)."""

    def run(kw, steps=300):
        env = PanelFlutterPullUpEnv(maneuver_window=100.0, coast_window=0.0, **kw)
        env.reset(seed=0)
        vals = []
        for _ in range(steps):
            _, _, _, _, info = env.step(np.array([-1.0], np.float32))
            vals.append(info["chaos"])
        return np.array(vals[150:])

    periodic = run({})
    chaotic = run(PRESETS["chaotic"])
    assert np.abs(periodic).max() < 0.5
    assert chaotic.mean() > 1.0


def test_turn_impulse_is_exact_for_a_rate_limited_ramp():
    env = PanelFlutterPullUpEnv(**SHORT)
    env.reset(seed=0)
    r = env.cfg.rate_per_tau
    total = 0.0
    n = 1.0
    for _ in range(10):
        _, _, _, _, info = env.step(np.array([1.0], np.float32))
    # n ramps from 1 at rate r for 1 tau (never reaching 6): J = r t^2 / 2
    assert info["load_factor"] == pytest.approx(1.0 + r * 1.0, rel=1e-12)
    assert info["turn_impulse"] == pytest.approx(0.5 * r * 1.0**2, rel=1e-12)
    del total, n


def test_env_matches_simulate_with_the_same_load_history():
    """The env's trajectory equals fg.simulate with the piecewise-linear n(tau) it flew."""
    env = PanelFlutterPullUpEnv(**SHORT)
    _, info = env.reset(seed=2)
    x0 = info["panel_state"]
    times, loads, n = [0.0], [1.0], 1.0
    r = env.cfg.rate_per_tau
    for k, a in enumerate([1.0, 1.0, -1.0, 0.2, 0.2]):
        _, _, _, _, info = env.step(np.array([a], np.float32))
        target = 1.0 + (a + 1.0) * 2.5
        tr = abs(target - n) / r
        if tr < 0.1:
            times += [k * 0.1 + tr, (k + 1) * 0.1]
            loads += [target, target]
        else:
            times.append((k + 1) * 0.1)
            loads.append(info["load_factor"])
        n = info["load_factor"]
    t_arr = np.array(times)
    keep = np.concatenate(([True], np.diff(t_arr) > 1e-12))
    man = fg.ScheduledPullUp(tuple(t_arr[keep]), tuple(np.array(loads)[keep]))
    traj = fg.simulate(env.params, man, 0.5, dt=1e-3, x0=x0)
    np.testing.assert_allclose(np.concatenate((traj.a[-1], traj.adot[-1])), info["panel_state"], rtol=0, atol=1e-8)


def test_attractor_samples_own_their_memory():
    params = fg.PanelParams(lam=150.0, rx=-3 * math.pi**2, mach=1.31)  # not in the cache yet
    orbit = attractor_samples(params, 1e-3, "large_lco")
    assert orbit.base is None and orbit.flags.owndata  # not a view of the 110-tau transient
    assert orbit.nbytes < 1_000_000


def test_env_state_below_tiny_is_stored_as_zero():
    from flutter_gym.envs import PanelFlutterPullUpEnv

    env = PanelFlutterPullUpEnv(params=DECAY, maneuver_window=1.0, coast_window=1.0)
    x0 = np.zeros(12)
    x0[6] = 1e-103  # stays below 1e-100 over the first control interval
    env.reset(seed=0, options={"x0": x0})
    obs, reward, *_, info = env.step(np.array([-1.0], dtype=np.float32))
    assert np.all(info["panel_state"] == 0.0) and np.all(obs[:12] == 0.0) and np.isfinite(reward)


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
            terms = reward_terms.py_func(
                core.cfgv,
                core.book[b, layout.BOOK_K],
                False,
                False,
                st[b, layout.ST_W2_MEAN],
                st[b, layout.ST_LYAPUNOV_STEP],
                chaos_prev[b],
                st[b, layout.ST_NCMD],
                ncmd_prev[b],
                st[b, layout.ST_PROGRESS],
            )
            assert terms[:5] == tuple(st[b, layout.ST_TERMS])
            assert terms[5] == core.book[b, layout.BOOK_CHAOS]
            assert st[b, layout.ST_REWARD] == sum(terms[:5])
    assert np.any(st[:, layout.ST_R_EFFORT] < 0.0) and np.all(st[:, layout.ST_R_DEFLECTION] < 0.0)
