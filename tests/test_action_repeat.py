"""``action_repeat``: a decision every k control steps, the task's reward summed over them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

from flutter_gym.envs import make_sb3_vec_env  # noqa: E402
from flutter_gym.training.wrappers import ActionRepeatVecEnv, check_action_repeat  # noqa: E402

KW = dict(maneuver_window=1.0, coast_window=1.0, transient=1.0, required_turn=0.5)


def _actions(num: int, j: int) -> np.ndarray:
    return np.full((num, 1), -0.8 + 0.3 * np.sin(j), dtype=np.float32)


def test_repeat_sums_the_task_reward_and_holds_the_action():
    k, n = 5, 3
    plain = make_sb3_vec_env(n, seed=7, randomized=True, **KW)
    rep = ActionRepeatVecEnv(VecMonitor(make_sb3_vec_env(n, seed=7, randomized=True, **KW)), k)
    plain.reset()
    rep.reset()
    steps = 20  # episode = 2 tau = 20 control steps = 4 decisions
    want = np.zeros(n)
    for j in range(steps):
        _, r, done, _ = plain.step(_actions(n, j // k))
        want += r
    got = np.zeros(n)
    for j in range(steps // k):
        obs, r, done, info = rep.step(_actions(n, j))
        got += r
    np.testing.assert_allclose(got, want, rtol=1e-5)
    assert done.all()
    # the Monitor below records the task return of the finished episode
    np.testing.assert_allclose([i["episode"]["r"] for i in info], want, rtol=1e-5)
    assert [i["episode"]["l"] for i in info] == [steps] * n
    assert all("terminal_observation" in i for i in info)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "3"])
def test_action_repeat_rejects_bad_values(bad):
    with pytest.raises(ValueError, match="action_repeat must be an int >= 1"):
        check_action_repeat(bad)


def test_learned_controller_decides_every_k_steps():
    from flutter_gym.evaluation.harness import LearnedPolicy
    from flutter_gym.evaluation.randomized import LearnedController

    class Model:
        policy = object()
        calls = 0

        def predict(self, obs, deterministic=True):
            Model.calls += 1
            return np.full((obs.shape[0], 1), 0.01 * Model.calls, dtype=np.float32), None

    pol = LearnedPolicy("m", Model(), {}, entry={"action_repeat": 4})
    ctrl = LearnedController(pol)

    class Venv:
        num_envs = 2

    ctrl.reset(Venv())
    acts = [ctrl.act(np.zeros((2, 3)), k, 0.1 * k)[0] for k in range(10)]
    assert Model.calls == 3  # decisions at k = 0, 4, 8
    np.testing.assert_allclose(acts, [0.01] * 4 + [0.02] * 4 + [0.03] * 2, rtol=1e-6)


@pytest.mark.slow
def test_train_records_the_decision_rate(tmp_path):
    """A short PPO run with action_repeat: run.json carries it, and the evaluation reads the
    Monitor below the repeat: whole task episodes of 20 control steps (4 decisions)."""
    import json

    import yaml

    from flutter_gym.training.train import train

    block = {"env_kwargs": dict(KW), "n_envs": 2, "n_timesteps": 16, "action_repeat": 5, "policy": "MlpPolicy",
             "normalize": False, "n_steps": 8, "batch_size": 8, "n_epochs": 1}
    yml = tmp_path / "rep.yml"
    yml.write_text(yaml.safe_dump({"PanelFlutterPullUpRandomized-v1": block}))
    train("ppo", hyperparams=yml, out=tmp_path / "run", eval_freq=8, eval_episodes=2, progress_bar=False)
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["action_repeat"] == 5 and run["timesteps"] == 16
    ev = np.load(tmp_path / "run" / "eval" / "evaluations.npz")
    assert ev["ep_lengths"].min() == ev["ep_lengths"].max() == 20
    assert np.all(ev["results"] < 0.0)


def test_action_fn_restarts_its_stack_and_decisions_at_each_episode():
    """The nominal harness's ``action_fn`` is the same decider: a frame stack of zeros and a
    fresh decision at k = 0 of every episode."""
    from flutter_gym.evaluation.learned import LearnedPolicy

    seen = []

    class Model:
        policy = object()

        def predict(self, obs, deterministic=True):
            seen.append(obs.copy())
            return np.zeros((obs.shape[0], 1), dtype=np.float32), None

    fn = LearnedPolicy("m", Model(), {}, entry={"action_repeat": 2, "frame_stack": 2}).action_fn()
    for episode in range(2):
        for k in range(4):
            fn(np.full((1, 1), 10.0 * episode + k, dtype=np.float32), k, 0.1 * k)
    # decisions at k = 0, 2 of each episode; the stack holds the decision-time observations
    np.testing.assert_array_equal(np.concatenate(seen), [[0, 0], [0, 2], [0, 10], [10, 12]])
