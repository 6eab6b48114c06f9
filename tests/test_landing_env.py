"""PanelFlutterPullUpLanding-v0: start on the large cycle, the limit-cycle character term,
lanes equal to scalar envs, context, validation."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.stats import kstest

import flutter_gym as fg
from flutter_gym.envs import landing
from flutter_gym.envs.config import EnvConfig
from flutter_gym.envs.core import BatchCore
from flutter_gym.envs.landing import LandingJudge, UnknownKeywordError
from flutter_gym.evaluation import episodes
from flutter_gym.evaluation.episodes import LEVEL_TIME, SMALL_LCO_THRESHOLD, small_lco_amplitude

LID = "PanelFlutterPullUpLanding-v0"
#: Short episodes for the bit-identity tests (the judge still flies its 30 tau).
SHORT = dict(window=1.0, coast_window=0.5, transient=2.0)


def _fly(venv, action: float) -> tuple[np.ndarray, dict]:
    """Whole episodes of every lane at a constant action: returns and the last info."""
    k = venv.num_envs
    ret = np.zeros(k)
    done = np.zeros(k, dtype=bool)
    act = np.full((k, 1), action, dtype=np.float32)
    last: dict = {}
    while not done.all():
        _, r, te, tr, info = venv.step(act)
        ret += np.where(done, 0.0, r)
        if (te | tr).any():
            last = info
        done |= te | tr
    return ret, last


def test_registered_with_defaults_and_checkers_pass():
    env = gym.make(LID)
    assert gym.make("flutter_gym:" + LID).spec.id == LID
    u = env.unwrapped
    assert u.cfg.maneuver_window == 40.0 and u.cfg.coast_window == 10.0 and u.cfg.episode_steps == 500
    assert u.cfg.observation == "sensors" and u.task.sensor_noise == 0.01
    assert u.task.box.lam == (147.0, 153.0) and u.task.box.rx_over_pi2 == (-3.0, -3.0)
    assert u.cfg.required_turn == 10.0 and (u.cfg.n_min, u.cfg.n_max) == (1.0, 6.0)
    assert env.observation_space.shape == (10,)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(LID).unwrapped, skip_render_check=True)
        check_env(gym.make(LID, context_in_obs=True, observation="full").unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("window", [20.0, 40.0, 80.0])
def test_windows(window):
    env = gym.make(LID, window=window, coast_window=0.5)
    env.reset(seed=0)
    steps, info = 0, {}
    while True:
        _, _, te, tr, info = env.step(np.array([0.0], np.float32))
        steps += 1
        if te or tr:
            break
    assert steps == round((window + 0.5) / 0.1) and info["reason"] == "time_limit"
    assert gym.make(LID, maneuver_window=window).unwrapped.cfg.maneuver_window == window  # v0's name
    assert info["turn_progress"] >= 1.0 and isinstance(info["landed"], bool)


def test_start_is_on_the_large_cycle_of_the_drawn_condition():
    k = 128
    venv = gym.make_vec(LID, num_envs=k, sensor_noise=0.0, window=5.0, coast_window=0.0)
    _, info0 = venv.reset(seed=11)
    lam = info0["context"]["lam"]
    assert lam.min() < 147.5 and lam.max() > 152.5
    w_hi = np.full(k, -np.inf)
    w_lo = np.full(k, np.inf)
    for _ in range(50):  # 5 tau of level flight
        _, _, te, _, info = venv.step(np.full((k, 1), -1.0, np.float32))
        w_hi = np.maximum(w_hi, info["w_max"])
        w_lo = np.minimum(w_lo, info["w_min"])
    amp = np.maximum(w_hi, -w_lo)
    assert not te.any()
    # the large cycle's band (0.612 at lam 147 .. 0.668 at 153), far from the small one's 0.365
    assert np.all((amp > 0.60) & (amp < 0.68)), (amp.min(), amp.max())
    # ... of the drawn condition: the amplitude grows with lam along one curve
    fit = np.polyval(np.polyfit(lam, amp, 1), lam)
    assert np.corrcoef(lam, amp)[0, 1] > 0.98 and np.max(np.abs(amp - fit)) < 0.01
    # at a uniformly random phase: the time from the start to the first period's largest w,
    # over the period (the first return of the state, 0.677-0.708 tau), is uniform on [0, 1)
    x0 = info0["panel_state"]
    tr = fg.simulate([fg.PanelParams(lam=v, rx=-3 * np.pi**2) for v in lam], None, 0.8, dt=1e-3, x0=x0)
    x = np.concatenate((tr.a, tr.adot), axis=-1)
    scale = np.max(np.abs(x), axis=(0, 1))
    back = np.max(np.abs(x[:, 600:760] - x0[:, None]) / scale, axis=2)
    assert back.min(axis=1).max() < 0.03  # on a closed orbit (to the 1e-3 tau sampling)
    period = tr.t[600 + back.argmin(axis=1)]
    phase = np.array([tr.t[np.argmax(tr.w[i, tr.t < period[i]])] / period[i] for i in range(k)])
    assert kstest(phase, "uniform").pvalue > 0.05


def test_judge_is_the_harness_small_lco_test():
    assert (landing.LEVEL_TIME, landing.SMALL_LCO_THRESHOLD) == (episodes.LEVEL_TIME, episodes.SMALL_LCO_THRESHOLD)
    cfg = EnvConfig(params=fg.PanelParams(lam=150.0, rx=-3 * np.pi**2))
    core = BatchCore(cfg, 4, parallel=False)
    big, small = np.zeros(12), np.zeros(12)
    big[6], small[6] = 1.0, 0.05
    x = np.stack([big, small, big, small])
    core.x[:] = x
    core.nload[:] = [1.0, 1.0, 4.5, 2.0]  # level, and ramps back from a pull-up
    amp = LandingJudge(cfg).amplitude(core, np.arange(4))
    want = small_lco_amplitude(cfg, x, core.nload.copy(), LEVEL_TIME)
    assert np.allclose(amp, want, rtol=0, atol=1e-12)
    assert amp[0] > 0.6 and amp[1] < 0.4  # the paper's start: large; a_1' = 0.05: small
    one = LandingJudge(cfg).amplitude(core, np.array([2]))  # the single-trajectory kernel, same bits
    assert one[0] == amp[2]


def test_a_landing_scores_clearly_better_than_the_same_maneuver_on_the_large_cycle():
    k = 32
    venv = gym.make_vec(LID, num_envs=k, lam_range=[150, 150], sensor_noise=0.0)
    venv.reset(seed=100)
    ret, info = _fly(venv, -0.2)  # constant n = 3: lands from some phases, not from others
    landed = info["landed"]
    assert info["_landed"].all() and 0 < landed.sum() < k
    lc = info["reward_terms"]["limit_cycle"]
    assert np.array_equal(lc, np.where(landed, 50.0, 0.0))
    assert np.array_equal(landed, info["landing_amplitude"] < SMALL_LCO_THRESHOLD)
    assert ret[landed].min() > ret[~landed].max() + 30.0
    ret0, info0 = _fly(venv, -1.0)  # level flight: stays on the large cycle, misses the turn
    assert not info0["landed"].any() and ret0.max() < ret[~landed].min()


@pytest.mark.slow
def test_phase_timed_expert_lands_and_outscores_level_flight():
    from flutter_gym.controllers.phase_timed import PhaseTimedPullUp

    # the rule is built by flying every phase of the large cycle: a 20 tau window keeps that short
    cfg = EnvConfig(params=fg.PanelParams(lam=150.0, rx=-3 * np.pi**2), maneuver_window=20.0, observation="full")
    expert = PhaseTimedPullUp(cfg)
    k = 16
    venv = gym.make_vec(LID, num_envs=k, lam_range=[150, 150], sensor_noise=0.0, observation="full", window=20.0)
    obs, _ = venv.reset(seed=0)
    ret, done = np.zeros(k), np.zeros(k, dtype=bool)
    while not done.all():
        obs, r, te, tr, info = venv.step(expert.act(obs)[:, None].astype(np.float32))
        ret += np.where(done, 0.0, r)
        done |= te | tr
    assert info["landed"].all()
    venv.reset(seed=0)
    ret0, info0 = _fly(venv, -1.0)
    assert not info0["landed"].any() and ret.min() > ret0.max() + 100.0


def test_vector_lane_equals_scalar_env_bit_for_bit_with_autoreset():
    k = 4
    venv = gym.make_vec(LID, num_envs=k, **SHORT)
    vo, vi = venv.reset(seed=40)
    scal = [gym.make(LID, **SHORT) for _ in range(k)]
    so = [scal[i].reset(seed=40 + i) for i in range(k)]
    for i in range(k):
        assert np.array_equal(so[i][0], vo[i]) and so[i][1]["context"]["lam"] == vi["context"]["lam"][i]
        assert np.array_equal(so[i][1]["panel_state"], vi["panel_state"][i])
    rng = np.random.default_rng(1)
    ended = np.zeros(k, dtype=bool)
    ends = 0
    for _ in range(33):  # two episodes of 15 steps and a bit: autoresets and judges included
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
            assert info["reward_terms"]["limit_cycle"] == vi["reward_terms"]["limit_cycle"][i]
            assert info["context"]["lam"] == vi["context"]["lam"][i]
            if done:
                ends += 1
                assert vi["_landed"][i] and info["landed"] == vi["landed"][i]
                assert info["landing_amplitude"] == vi["landing_amplitude"][i]
            ended[i] = done
    assert ends == 2 * k


def test_a_time_limit_ends_the_episode_with_its_judge():
    from flutter_gym.envs.landing import PanelFlutterPullUpLandingEnv

    env = PanelFlutterPullUpLandingEnv(window=5.0, coast_window=0.5, max_episode_steps=20)
    env.reset(seed=2)
    for k in range(20):
        _, r, te, tr, info = env.step(np.array([1.0], np.float32))
        assert ("landed" in info) == (k == 19)
    assert tr and not te and info["landing_amplitude"] > 0.0 and info["reason"] == "time_limit"
    with pytest.raises(ValueError, match="max_episode_steps"):
        PanelFlutterPullUpLandingEnv(window=5.0, coast_window=0.5, max_episode_steps=56)


def test_sb3_adapter_flies_the_landing_lanes():
    pytest.importorskip("stable_baselines3")
    from flutter_gym.envs import make_sb3_vec_env

    sb = make_sb3_vec_env(3, seed=40, env_id=LID, **SHORT)
    venv = gym.make_vec(LID, num_envs=3, **SHORT)
    assert np.array_equal(sb.reset(), venv.reset(seed=40)[0])
    a = np.full((3, 1), 0.3, dtype=np.float32)
    for _ in range(15):
        sb.step_async(a)
        o_sb, r_sb, d_sb, infos = sb.step_wait()
        o_v, r_v, _, _, vinfo = venv.step(a)
        assert np.array_equal(r_sb, r_v.astype(np.float32))
    assert d_sb.all() and "terminal_observation" in infos[0]
    assert [i["landed"] for i in infos] == list(vinfo["landed"])
    assert [i["reward_terms"]["limit_cycle"] for i in infos] == list(vinfo["reward_terms"]["limit_cycle"])
    with pytest.raises(ValueError, match="env_id"):
        make_sb3_vec_env(2, env_id="CartPole-v1")
    with pytest.raises(ValueError, match="randomized=True"):
        make_sb3_vec_env(2, randomized=True, env_id="PanelFlutterPullUp-v0")
    by_id = make_sb3_vec_env(2, seed=1, env_id="PanelFlutterPullUp-v0").reset()  # the default task, by its id
    assert np.array_equal(by_id, make_sb3_vec_env(2, seed=1).reset())
    gym.register(
        "FlutterGymShortLanding-v0",
        entry_point="flutter_gym.envs.landing:PanelFlutterPullUpLandingEnv",
        vector_entry_point="flutter_gym.envs.landing:PanelFlutterPullUpLandingVectorEnv",
        kwargs={"window": 5.0, "coast_window": 1.0},
    )
    try:  # the registered kwargs of a version, under the caller's
        sb = make_sb3_vec_env(2, env_id="FlutterGymShortLanding-v0", coast_window=2.0)
        assert (sb.cfg.maneuver_window, sb.cfg.coast_window) == (5.0, 2.0)
    finally:
        del gym.registry["FlutterGymShortLanding-v0"]


def test_context_in_info_and_obs_and_fixed_features():
    env = gym.make(LID, lam_range=[148, 152], pressure_range=[2, 2], context_in_obs=True)
    obs, info = env.reset(seed=5)
    ctx = info["context"]
    assert 148 <= ctx["lam"] <= 152 and ctx["pressure"] == 2.0 and ctx["rx_over_pi2"] == -3.0
    assert obs.shape == (13,) and obs[-3] == pytest.approx((ctx["lam"] - 150) / 2, abs=1e-6)
    assert obs[-2] == 0.0 and obs[-1] == 0.0  # fixed features
    assert env.unwrapped.params.lam == ctx["lam"] and env.unwrapped.params.pressure == 2.0
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert info["context"] == ctx and info["panel_state"].shape == (12,)
    lams = {gym.make(LID).reset(seed=s)[1]["context"]["lam"] for s in range(8)}
    assert len(lams) == 8 and all(147 <= v <= 153 for v in lams)


def test_snapshot_and_pickle_continue_bit_for_bit():
    env = gym.make(LID, **SHORT).unwrapped
    env.reset(seed=3)
    snap = env.get_state()
    twin = pickle.loads(pickle.dumps(env))
    a = np.array([0.4], np.float32)

    def episode(e):
        out = [e.step(a) for _ in range(15)]
        return np.concatenate([o for o, *_ in out]), [r for _, r, *_ in out], out[-1][4]["landing_amplitude"]

    obs, rew, amp = episode(env)
    env.set_state(snap)
    for o, r, m in (episode(env), episode(twin)):
        assert np.array_equal(o, obs) and r == rew and m == amp


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"window": 0.0}, "window"),
        ({"window": "long"}, "window"),
        ({"window": 40.05}, "window"),
        ({"w_limit_cycle": -1.0}, "w_limit_cycle"),
        ({"lam_range": [153, 147]}, "lam_range"),
        ({"rx_over_pi2_range": [-3]}, "rx_over_pi2_range"),
        ({"pressure_range": [0, float("inf")]}, "pressure_range"),
        ({"sensor_noise": -0.01}, "sensor_noise"),
        ({"context_in_obs": "yes"}, "context_in_obs"),
        ({"transient": -1.0}, "transient"),
        ({"required_turn": 0.0}, "required_turn"),
        ({"dt": 3e-4}, "dt"),
        ({"start": "small_lco"}, "start"),
        ({"window": 20.0, "maneuver_window": 40.0}, "maneuver_window"),
        ({"windw": 40.0}, "windw"),
    ],
)
def test_bad_kwargs_raise_value_error_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(LID, **kwargs)
    with pytest.raises(ValueError, match=match):
        gym.make_vec(LID, num_envs=2, **kwargs)


def test_unknown_keyword_is_also_a_type_error():
    with pytest.raises(UnknownKeywordError, match="windw") as err:
        gym.make(LID, windw=40.0)
    assert isinstance(err.value, TypeError)
