"""Behaviour cloning with DAgger: a memoryless demonstrator into an SB3 policy.

The demonstrator (:class:`flutter_gym.controllers.phase_timed.PhaseTimedPullUp`) maps an
observation to one of a few exact actions, so the learner has a categorical head over those
actions (:func:`flutter_gym.training.wrappers.DiscreteActionsVecEnv`) and is fitted by
cross-entropy on the demonstrator's labels:

1. episodes of the demonstrator on training seeds, more with 2 % of its actions flipped (the
   states just off its path, labelled with what it would do there), and the states of the
   large limit cycle at every phase while the airplane waits in level flight (the phase
   decision, densely);
2. DAgger rounds (Ross, Gordon & Bagnell 2011): episodes flown by the learner itself,
   labelled by the demonstrator, added to the data, and the fit repeated.

The observation statistics of the model's ``VecNormalize`` are set from the data (and
frozen by the caller), so the clone sees what PPO will see when it trains on from here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from ..envs.core import BatchCore, start_state
from ..validation import InputError

__all__ = ["behaviour_clone", "expert_labels", "rollout_observations", "waiting_states"]


def expert_labels(expert: Any, obs: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Index into ``values`` of the demonstrator's action for each observation."""
    a = expert.act(obs)
    idx = np.abs(a[:, None] - values[None, :]).argmin(1)
    if not np.allclose(values[idx], a, atol=1e-9):
        raise InputError(
            f"behaviour_clone: the demonstrator's actions {np.unique(a)} are not among action_values {values}"
        )
    return idx


def rollout_observations(
    cfg: Any,
    seeds: list[int],
    choose: Callable[[np.ndarray], np.ndarray],
    values: np.ndarray,
    flip: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Observations (episodes x steps, d) of episodes flown with ``choose(obs) -> indices``
    through the env's batch kernel; with ``flip`` > 0 that fraction of the flown actions is
    replaced by another index at random."""
    core = BatchCore(cfg, len(seeds))
    for i, s in enumerate(seeds):
        core.reset_lane(i, start_state(cfg, seeding.np_random(int(s))[0]))
    out = []
    for _ in range(cfg.episode_steps):
        obs = core.obs.copy()
        out.append(obs)
        idx = np.asarray(choose(obs), dtype=np.int64)
        if flip > 0.0:
            assert rng is not None
            m = rng.random(len(idx)) < flip
            idx[m] = (idx[m] + rng.integers(1, len(values), m.sum())) % len(values)
        core.step(values[idx])
    return np.concatenate(out)


def waiting_states(expert: Any, cfg: Any, dim: int) -> np.ndarray:
    """Observations of the large cycle at every sampled phase, in level flight before the
    maneuver, at every other control step up to the demonstrator's latest start."""
    k = expert.k_state
    rows = []
    for step in range(0, expert.latest_start + 1, 2):
        o = np.zeros((len(expert.samples), dim), np.float32)
        o[:, :k] = expert.sample_obs
        o[:, k] = cfg.action_of(1.0)
        o[:, k + 2] = (cfg.maneuver_steps - step) / cfg.maneuver_steps
        o[:, k + 3] = (cfg.episode_steps - step) / cfg.episode_steps
        rows.append(o)
    return np.concatenate(rows)


def behaviour_clone(
    model: Any,
    expert: Any,
    cfg: Any,
    values: np.ndarray,
    seeds: list[int],
    *,
    episodes: int = 256,
    dagger_rounds: int = 2,
    epochs: int = 20,
    batch_size: int = 256,
    lr: float = 1e-3,
    seed: int = 0,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Fit ``model``'s policy (SB3, categorical head over ``values``) to ``expert``.

    ``seeds`` supplies the episodes: ``episodes`` demonstrations, as many with flipped
    actions, then ``episodes`` per DAgger round (so it needs ``(2 + dagger_rounds) *
    episodes`` seeds). Returns the data size and training accuracy of every round.
    """
    import torch

    need = (2 + dagger_rounds) * episodes
    if len(seeds) < need:
        raise InputError(f"behaviour_clone: needs {need} seeds, got {len(seeds)}")
    values = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    policy = model.policy
    venv = model.get_vec_normalize_env()

    def label(o: np.ndarray) -> np.ndarray:
        return expert_labels(expert, o, values)

    demo = rollout_observations(cfg, list(seeds[:episodes]), label, values)
    dim = demo.shape[1]
    data = [
        demo,
        rollout_observations(cfg, list(seeds[episodes : 2 * episodes]), label, values, 0.02, rng),
        waiting_states(expert, cfg, dim),
    ]
    obs = np.concatenate(data)
    # after the maneuver every state says "level": keep a tenth of those
    k = expert.k_state
    obs = obs[(obs[:, k + 1] < 0.95) | (rng.random(len(obs)) < 0.1)]
    if venv is not None:
        venv.obs_rms.mean = obs.mean(0).astype(np.float64)
        venv.obs_rms.var = obs.var(0).astype(np.float64)
        venv.obs_rms.count = float(len(obs))

    def normalise(o: np.ndarray) -> torch.Tensor:
        x = venv.normalize_obs(o) if venv is not None else o
        return torch.as_tensor(np.asarray(x, dtype=np.float32))

    def learner(o: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return policy.get_distribution(normalise(o)).distribution.logits.argmax(1).numpy()

    params = [p for name, p in policy.named_parameters() if "value_net" not in name]  # the actor only
    rounds = []

    def fit(o: np.ndarray, n_epochs: int, rate: float) -> None:
        x, y = normalise(o), torch.as_tensor(label(o))
        opt = torch.optim.Adam(params, lr=rate)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, n_epochs)
        loss_fn = torch.nn.CrossEntropyLoss()
        n = len(x)
        for _ in range(n_epochs):
            perm = torch.randperm(n)
            for i in range(0, n, batch_size):
                idx = perm[i : i + batch_size]
                loss = loss_fn(policy.get_distribution(x[idx]).distribution.logits, y[idx])
                opt.zero_grad()
                loss.backward()
                opt.step()
            sched.step()
        with torch.no_grad():
            acc = float((policy.get_distribution(x).distribution.logits.argmax(1) == y).float().mean())
        rounds.append({"samples": int(n), "epochs": n_epochs, "train_accuracy": acc})
        log(f"behaviour cloning: round {len(rounds) - 1}, {n} samples, {n_epochs} epochs, train accuracy {acc:.5f}")

    fit(obs, epochs, lr)
    for r in range(dagger_rounds):
        lo = (2 + r) * episodes
        new = rollout_observations(cfg, list(seeds[lo : lo + episodes]), learner, values)
        obs = np.concatenate([obs, new])
        fit(obs, max(epochs // 2, 1), lr * 0.3)
    return {"rounds": rounds, "episodes": episodes, "dagger_rounds": dagger_rounds}
