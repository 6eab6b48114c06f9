"""Snapshots (get_state / set_state) and pickling of the scalar env, the vector env and the
SB3 adapter: a restored snapshot continues bit for bit, mid-episode and across resets."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.envs import PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from flutter_gym.envs.snapshot import EnvSnapshot
from tests.helpers import RID, SHORT

ACTIONS = np.random.default_rng(7).uniform(-1.0, 1.0, size=(80, 1)).astype(np.float32)


def _scalar_run(env, actions):
    """Step on through episode ends (reset without a seed: the env's own generator)."""
    out = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info["panel_state"], info["chaos"], info["time"]))
        if term or trunc:
            obs, info = env.reset()
            out.append((obs, info["panel_state"]))
    return out


def _same(a, b) -> bool:
    if len(a) != len(b):
        return False
    for ra, rb in zip(a, b):
        if len(ra) != len(rb):
            return False
        for x, y in zip(ra, rb):
            if not np.array_equal(np.asarray(x), np.asarray(y)):
                return False
    return True


def test_scalar_snapshot_bit_identical_mid_episode_and_after_reset():
    env = gym.make("PanelFlutterPullUp-v0", **SHORT).unwrapped
    env.reset(seed=11)
    for a in ACTIONS[:12]:
        env.step(a)
    snap = env.get_state()
    assert isinstance(snap, EnvSnapshot) and snap.step == 12 and snap.started
    assert snap.nload > 1.0 and snap.turn_impulse > 0.0 and snap.context is None
    assert snap.time(env.cfg.control_interval) == pytest.approx(1.2)
    ref = _scalar_run(env, ACTIONS[12:])  # 68 steps: two episode ends and resets
    assert sum(len(r) == 2 for r in ref) == 2
    # restore into the same env after it moved on, and into a fresh env
    env.set_state(snap)
    again = _scalar_run(env, ACTIONS[12:])
    fresh = gym.make("PanelFlutterPullUp-v0", **SHORT).unwrapped
    fresh.reset(seed=999)
    fresh.set_state(pickle.loads(pickle.dumps(snap)))
    other = _scalar_run(fresh, ACTIONS[12:])
    assert _same(ref, again) and _same(ref, other)
    # the restored env's snapshot is the one restored
    fresh.set_state(snap)
    assert fresh.get_state() == snap


def test_snapshot_is_small_and_a_different_state_differs():
    env = gym.make("PanelFlutterPullUp-v0", **SHORT).unwrapped
    env.reset(seed=1)
    s0 = env.get_state()
    env.step(ACTIONS[0])
    s1 = env.get_state()
    assert len(pickle.dumps(s1)) < 2000
    assert s1 != s0 and s1.step == s0.step + 1
    assert not np.array_equal(s1.x, s0.x)


def test_snapshot_of_ended_episode_needs_reset():
    env = gym.make("PanelFlutterPullUp-v0", **SHORT).unwrapped
    env.reset(seed=2)
    trunc = False
    while not trunc:
        _, _, _, trunc, _ = env.step(ACTIONS[0])
    snap = env.get_state()
    assert not snap.started and snap.step == 30
    env.reset(seed=3)
    env.set_state(snap)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(ACTIONS[0])


def test_set_state_refuses_other_configuration_and_types():
    env = gym.make("PanelFlutterPullUp-v0", **SHORT).unwrapped
    env.reset(seed=0)
    other = gym.make("PanelFlutterPullUp-v0", params={"n_modes": 4}, start="paper", **SHORT).unwrapped
    other.reset(seed=0)
    with pytest.raises(ValueError, match="snapshot x has shape"):
        env.set_state(other.get_state())
    with pytest.raises(ValueError, match="EnvSnapshot"):
        env.set_state({"x": np.zeros(12)})


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_scalar_env_deepcopy_and_pickle(how):
    env = gym.make("PanelFlutterPullUp-v0", **SHORT)
    env.reset(seed=5)
    for a in ACTIONS[:7]:
        env.step(a)
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    ref = _scalar_run(env.unwrapped, ACTIONS[7:50])
    out = _scalar_run(twin.unwrapped, ACTIONS[7:50])
    assert _same(ref, out)
    # the copy is independent: stepping it did not move the original's state
    assert twin.unwrapped.get_state() == env.unwrapped.get_state()
    twin.unwrapped.step(ACTIONS[0])
    assert twin.unwrapped.get_state() != env.unwrapped.get_state()


def test_render_history_restored():
    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array", **SHORT).unwrapped
    env.reset(seed=4)
    for a in ACTIONS[:5]:
        env.step(a)
    snap = env.get_state()
    assert snap.history is not None and snap.history.shape == (50, 2)
    env.step(ACTIONS[5])
    frame = env.render()
    env.set_state(snap)
    env.step(ACTIONS[5])
    assert np.array_equal(env.render(), frame)
    twin = copy.deepcopy(env)  # the figure is not copied: the twin draws its own
    assert twin._renderer is None and np.array_equal(twin.render(), frame)


def _vec_run(venv, actions):
    out = []
    for a in actions:
        obs, r, term, trunc, info = venv.step(np.repeat(a[None], venv.num_envs, axis=0))
        out.append((obs.copy(), r.copy(), term.copy(), trunc.copy(), info["panel_state"].copy()))
    return out


def test_vector_lane_snapshot_across_autoreset():
    venv = PanelFlutterPullUpVectorEnv(3, **SHORT)
    venv.reset(seed=20)
    for a in ACTIONS[:10]:
        venv.step(np.repeat(a[None], 3, axis=0))
    snaps = venv.get_state()
    lane1 = venv.get_state(1)
    assert lane1 == snaps[1] and lane1.step == 10
    ref = _vec_run(venv, ACTIONS[10:75])  # two NEXT_STEP autoresets per lane
    assert sum(bool(r[3][1]) for r in ref) == 2
    # whole batch
    venv.set_state(None, snaps)
    assert _same(ref, _vec_run(venv, ACTIONS[10:75]))
    # one lane, into lane 0 of another vector env
    other = PanelFlutterPullUpVectorEnv(2, **SHORT)
    other.reset(seed=0)
    other.set_state(0, pickle.loads(pickle.dumps(lane1)))
    got = _vec_run(other, ACTIONS[10:75])
    for r, g in zip(ref, got):
        assert np.array_equal(r[0][1], g[0][0]) and r[1][1] == g[1][0] and r[3][1] == g[3][0]
    # a lane snapshot restores into the scalar env too
    env = gym.make("PanelFlutterPullUp-v0", **SHORT).unwrapped
    env.reset(seed=0)
    env.set_state(lane1)
    for r, a in zip(ref[:19], ACTIONS[10:29]):
        obs, rew, *_ = env.step(a)
        assert np.array_equal(obs, r[0][1]) and rew == r[1][1]


def test_vector_snapshot_pending_autoreset():
    venv = PanelFlutterPullUpVectorEnv(2, **SHORT)
    venv.reset(seed=3)
    for a in ACTIONS[:30]:
        venv.step(np.repeat(a[None], 2, axis=0))
    snap = venv.get_state(0)
    assert not snap.started  # the episode ended: the next step resets the lane
    ref = _vec_run(venv, ACTIONS[30:40])
    venv.set_state(0, snap)
    got = _vec_run(venv, ACTIONS[30:40])
    assert ref[0][1][0] == 0.0 and all(np.array_equal(r[0][0], g[0][0]) for r, g in zip(ref, got))
    with pytest.raises(ValueError, match="lane index"):
        venv.get_state(2)
    with pytest.raises(ValueError, match="need 2 snapshots"):
        venv.set_state(None, [snap])


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_vector_env_deepcopy_and_pickle(how):
    venv = PanelFlutterPullUpVectorEnv(20, parallel="auto", **SHORT)  # > 16 lanes: the parallel path
    venv.reset(seed=8)
    acts = np.repeat(ACTIONS[:, None], 20, axis=1)
    for a in acts[:5]:
        venv.step(a)
    twin = copy.deepcopy(venv) if how == "deepcopy" else pickle.loads(pickle.dumps(venv))
    for a in acts[5:45]:
        r1 = venv.step(a)
        r2 = twin.step(a)
        assert np.array_equal(r1[0], r2[0]) and np.array_equal(r1[1], r2[1])


def test_sb3_lane_snapshot_env_method_and_pickle():
    sb = make_sb3_vec_env(3, seed=6, parallel=False, **SHORT)
    sb.reset()
    acts = np.repeat(ACTIONS[:, None], 3, axis=1)
    for a in acts[:10]:
        sb.step(a)
    (snap,) = sb.env_method("get_state", indices=[2])
    assert snap == sb.get_state(2) and snap.step == 10
    twin = pickle.loads(pickle.dumps(sb))
    assert type(twin).__name__ == "PanelFlutterSB3VecEnv"
    ref = [sb.step(a) for a in acts[10:75]]  # two same-step autoresets
    assert sum(bool(r[2][2]) for r in ref) == 2
    got = [twin.step(a) for a in acts[10:75]]
    assert all(np.array_equal(r[0], g[0]) and np.array_equal(r[1], g[1]) for r, g in zip(ref, got))
    sb.env_method("set_state", snap, indices=[0])
    for r, a in zip(ref, acts[10:75]):
        obs, rew, done, infos = sb.step(a)
        assert np.array_equal(obs[0], r[0][2]) and rew[0] == r[1][2] and done[0] == r[2][2]


RSHORT = dict(SHORT, transient=1.0, context_in_obs=True)


def test_randomized_snapshot_holds_the_context_and_continues_bit_for_bit():
    env = gym.make(RID, **RSHORT).unwrapped
    env.reset(seed=12)
    for a in ACTIONS[:9]:
        env.step(a)
    snap = env.get_state()
    assert snap.context == env._context and set(snap.extra) == {"context", "noise", "context_obs"}
    ref = _scalar_run(env, ACTIONS[9:70])  # new contexts drawn at the resets
    fresh = gym.make(RID, **RSHORT).unwrapped
    fresh.reset(seed=0)  # another context
    fresh.set_state(pickle.loads(pickle.dumps(snap)))
    assert fresh._context == snap.context and fresh.params.lam == snap.context["lam"]
    assert _same(ref, _scalar_run(fresh, ACTIONS[9:70]))
    # a snapshot of the plain env has no context to restore
    plain = gym.make("PanelFlutterPullUp-v0", observation="sensors", **SHORT).unwrapped
    plain.reset(seed=0)
    with pytest.raises(ValueError, match="no context"):
        fresh.set_state(plain.get_state())


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_randomized_envs_copy(how):
    dup = copy.deepcopy if how == "deepcopy" else (lambda e: pickle.loads(pickle.dumps(e)))
    env = gym.make(RID, **RSHORT).unwrapped
    env.reset(seed=4)
    env.step(ACTIONS[0])
    twin = dup(env)
    assert _same(_scalar_run(env, ACTIONS[1:50]), _scalar_run(twin, ACTIONS[1:50]))
    venv = gym.make_vec(RID, num_envs=3, vectorization_mode="vector_entry_point", **RSHORT).unwrapped
    venv.reset(seed=4)
    vtwin = dup(venv)
    assert _same(_vec_run(venv, ACTIONS[:45]), _vec_run(vtwin, ACTIONS[:45]))


def test_randomized_vector_lane_into_scalar_env():
    venv = gym.make_vec(RID, num_envs=2, vectorization_mode="vector_entry_point", **RSHORT).unwrapped
    venv.reset(seed=30)
    for a in ACTIONS[:6]:
        venv.step(np.repeat(a[None], 2, axis=0))
    lane = venv.get_state(1)
    ref = _vec_run(venv, ACTIONS[6:20])
    env = gym.make(RID, **RSHORT).unwrapped
    env.reset(seed=0)
    env.set_state(lane)
    for r, a in zip(ref, ACTIONS[6:20]):
        obs, rew, *_ = env.step(a)
        assert np.array_equal(obs, r[0][1]) and rew == r[1][1]
