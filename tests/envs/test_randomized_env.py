"""PanelFlutterPullUpRandomized-v1: contexts, noise, bit identity of lanes, validation."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.envs.core import BatchCore
from flutter_gym.envs.panel_env import parse_config
from flutter_gym.params import coefficients
from tests.helpers import RID


def test_context_drawn_from_np_random_within_bounds_and_reproducible():
    env = gym.make(RID, lam_range=[150, 200], rx_over_pi2_range=[-3.5, -2], pressure_range=[1, 5])
    ctxs = [env.reset(seed=s)[1]["context"] for s in range(20)]
    lam = np.array([c["lam"] for c in ctxs])
    rxp = np.array([c["rx_over_pi2"] for c in ctxs])
    pr = np.array([c["pressure"] for c in ctxs])
    assert np.all((150 <= lam) & (lam <= 200)) and np.all((-3.5 <= rxp) & (rxp <= -2)) and np.all((1 <= pr) & (pr <= 5))
    assert np.std(lam) > 5 and np.std(pr) > 0.5  # really drawn, not a constant
    again = env.reset(seed=7)[1]["context"]
    assert again == ctxs[7]
    # the flown params are the context's
    assert env.unwrapped.params.lam == again["lam"]
    assert env.unwrapped.params.rx == pytest.approx(again["rx_over_pi2"] * np.pi**2)


def test_noise_is_seeded_and_has_the_documented_level():
    quiet = gym.make(RID, sensor_noise=0.0)
    noisy = gym.make(RID, sensor_noise=0.05)
    o0, _ = quiet.reset(seed=3)
    o1, _ = noisy.reset(seed=3)
    diffs = [o1[:6] - o0[:6]]
    a = np.zeros(1, np.float32)
    for _ in range(200):
        diffs.append(noisy.step(a)[0][:6] - quiet.step(a)[0][:6])
    d = np.concatenate(diffs)
    assert abs(np.std(d) - 0.05) < 0.005 and abs(np.mean(d)) < 0.01
    assert np.max(np.abs(d)) <= 5 * 0.05 + 1e-6  # truncated at 5 sigma
    # the non-sensor part (n, turn, times) carries no noise
    assert np.array_equal(noisy.step(a)[0][6:], quiet.step(a)[0][6:])


def test_context_hidden_by_default_and_appended_on_request():
    plain = gym.make(RID)
    seen = gym.make(RID, context_in_obs=True)
    o, info = seen.reset(seed=5)
    assert plain.observation_space.shape[0] + 3 == seen.observation_space.shape[0] == o.shape[0]
    box = fg.envs.ContextBox()
    c = info["context"]
    want = box.normalized(np.array([c["lam"], c["rx_over_pi2"], c["pressure"]]))
    assert np.allclose(o[-3:], want, atol=1e-6)
    assert seen.observation_space.contains(o)


def test_vector_lane_equals_scalar_env_bit_for_bit_with_autoreset():
    k = 5
    kw = dict(maneuver_window=1.0, coast_window=0.5, transient=2.0)
    venv = gym.make_vec(RID, num_envs=k, **kw)
    vo, vi = venv.reset(seed=40)
    scal = [gym.make(RID, **kw) for _ in range(k)]
    so = [scal[i].reset(seed=40 + i) for i in range(k)]
    for i in range(k):
        assert np.array_equal(so[i][0], vo[i])
        assert so[i][1]["context"]["lam"] == vi["context"]["lam"][i]
    rng = np.random.default_rng(1)
    ended = np.zeros(k, dtype=bool)
    for _ in range(40):  # > two episodes of 15 steps: autoresets included
        a = rng.uniform(-1, 1, (k, 1)).astype(np.float32)
        vo, vr, vterm, vtrunc, vi = venv.step(a)
        for i in range(k):
            if ended[i]:
                o, info = scal[i].reset()
                r, done = 0.0, False
            else:
                o, r, te, tr, info = scal[i].step(a[i])
                done = te or tr
            assert np.array_equal(o, vo[i]) and r == vr[i]
            assert info["context"]["pressure"] == vi["context"]["pressure"][i]
            ended[i] = done


def test_lanes_kernel_equals_shared_kernel_for_each_context():
    cfg = parse_config({})
    b = 3
    shared = BatchCore(cfg, 1, parallel=False)
    lanes = BatchCore(cfg, b, parallel=False, per_lane=True)
    ps = [fg.PanelParams(lam=140 + 30 * i, rx=-(2 + 0.5 * i) * np.pi**2, pressure=3.0 * i) for i in range(b)]
    x0 = np.zeros(12)
    x0[6] = 1.0
    for i, p in enumerate(ps):
        lanes.set_lane_coefficients(i, kernels.pack(coefficients(p)))
        lanes.reset_lane(i, x0)
    acts = np.linspace(-1, 1, 10)
    for a in acts:
        lanes.step(np.full(b, a))
    for i, p in enumerate(ps):
        shared.coef[:] = kernels.pack(coefficients(p))
        shared.reset_lane(0, x0)
        for a in acts:
            shared.step(np.array([a]))
        assert np.array_equal(shared.x[0], lanes.x[i]) and np.array_equal(shared.stats[0], lanes.stats[i])
    with pytest.raises(ValueError, match="kappa, sensor"):
        lanes.set_lane_coefficients(0, kernels.pack(coefficients(fg.PanelParams(lam=150, sensor_z=0.5))))


def test_forced_context_and_lam_scale():
    env = gym.make(RID, lam_scale=1.01)
    _, info = env.reset(seed=0, options={"context": [180.0, -2.5, 4.0]})
    assert info["context"] == {
        "lam": pytest.approx(181.8),
        "rx": pytest.approx(-2.5 * np.pi**2),
        "rx_over_pi2": -2.5,
        "pressure": 4.0,
    }


def test_checkers_pass():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(RID).unwrapped, skip_render_check=True)  # raises on a broken contract
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lam_range": [200, 100]}, "lam_range"),
        ({"lam_range": "wide"}, "lam_range"),
        ({"rx_over_pi2_range": [0, float("nan")]}, "rx_over_pi2_range"),
        ({"pressure_range": [1]}, "pressure_range"),
        ({"sensor_noise": -0.1}, "sensor_noise"),
        ({"sensor_noise": "high"}, "sensor_noise"),
        ({"context_in_obs": 1}, "context_in_obs"),
        ({"transient": -1.0}, "transient"),
        ({"transient": 0.0005}, "transient"),
        ({"lam_scale": 0.0}, "lam_scale"),
        ({"start": "paper"}, "start"),
        ({"params": {"lam": 150}}, "params"),
        ({"dt": 0.01}, "dt"),
    ],
)
def test_bad_kwargs_name_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(RID, **kwargs)


def test_bad_forced_context():
    env = gym.make(RID)
    with pytest.raises(ValueError, match="context"):
        env.reset(seed=0, options={"context": [1.0, 2.0]})
    with pytest.raises(ValueError, match="unknown option"):
        env.reset(seed=0, options={"x0": np.zeros(12)})


def test_sb3_adapter_runs_the_randomized_lanes():
    pytest.importorskip("stable_baselines3")
    from flutter_gym.envs import make_sb3_vec_env

    kw = dict(maneuver_window=1.0, coast_window=0.5, transient=2.0)
    sb = make_sb3_vec_env(3, seed=40, randomized=True, **kw)
    venv = gym.make_vec(RID, num_envs=3, **kw)
    o_sb = sb.reset()
    o_v, _ = venv.reset(seed=40)
    assert np.array_equal(o_sb, o_v)
    a = np.full((3, 1), 0.3, dtype=np.float32)
    for _ in range(14):  # up to the last step of the first episode
        sb.step_async(a)
        o_sb, r_sb, d_sb, infos = sb.step_wait()
        o_v, r_v, *_, vinfo = venv.step(a)
        assert np.array_equal(o_sb, o_v) and np.array_equal(r_sb, r_v.astype(np.float32))
    assert infos[1]["context"]["lam"] == vinfo["context"]["lam"][1]
    sb.step_async(a)
    _, _, d_sb, infos = sb.step_wait()
    assert d_sb.all() and "terminal_observation" in infos[0]


def test_sb3_reseed_flies_the_same_episodes_at_every_reset():
    pytest.importorskip("stable_baselines3")
    from flutter_gym.envs import make_sb3_vec_env

    env = make_sb3_vec_env(2, seed=7, randomized=True, reseed=True, transient=1.0)
    first = env.reset()
    env.step_async(np.zeros((2, 1), np.float32))
    env.step_wait()
    assert np.array_equal(env.reset(), first)
    plain = make_sb3_vec_env(2, seed=7, randomized=True, transient=1.0)
    assert np.array_equal(plain.reset(), first) and not np.array_equal(plain.reset(), first)
    with pytest.raises(ValueError, match="reseed"):
        make_sb3_vec_env(2, reseed=True)
