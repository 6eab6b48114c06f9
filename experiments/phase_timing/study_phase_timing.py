"""Study behind the phase-timed demonstrator and the shipped ppo_phase_timed (docs/training.md).

    python experiments/phase_timing/study_phase_timing.py                      # sections 1-3, about 2 min
    python experiments/phase_timing/study_phase_timing.py --regression-clone   # + section 4, about 2 more min

1. The demonstrator (flutter_gym.controllers.phase_timed.PhaseTimedPullUp): its landing arc on the
   large cycle, and its results on 30 and 100 held-out seeds.
2. Sensitivity of the landing to the flown profile: the held load factor, the stop step, the
   trigger window.
3. Releasing the panel from the buckled fixed point instead: pull up at the g-onset limit to
   n_hold, hold to t_hold, ramp down at the limit, fly level 30 tau (48 start phases).
4. A Gaussian (regression) behaviour clone of the demonstrator -- what fails without the
   categorical head.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flutter_gym as fg
from flutter_gym.controllers.phase_timed import PhaseTimedPullUp
from flutter_gym.envs.config import EnvConfig
from flutter_gym.envs.core import start_state
from flutter_gym.evaluation.harness import run_episodes, summarize

HELDOUT = list(range(1_000_000, 1_000_030))


def _row(ctrl_fn, seeds=HELDOUT) -> dict:
    return summarize("x", "scripted", run_episodes(ctrl_fn, seeds))


def demonstrator(ex: PhaseTimedPullUp) -> None:
    print("== 1. the phase-timed demonstrator ==")
    print(
        f"landing arc {ex.arc_samples} samples of {len(ex.samples)} ({ex.arc_samples * ex.cfg.dt:.3f} tau), "
        f"centre {ex.centre}, trigger half-width {ex.half_width}; stop at turn progress {ex.stop_progress:.4f}; "
        f"latest start step {ex.latest_start}"
    )
    for seeds in (HELDOUT, list(range(2_000_000, 2_000_100))):
        r = _row(ex.action_fn(), seeds)
        print(
            f"  seeds {seeds[0]}.. ({len(seeds)}): return {r['mean_return']:.2f} +- {r['return_ci95']:.2f}, "
            f"turn met {r['turn_met_fraction']:.2f}, small cycle {r['small_lco_fraction']:.2f}"
        )


def sensitivity(ex: PhaseTimedPullUp) -> None:
    print("== 2. sensitivity of the landing (30 held-out seeds; fraction on the small cycle) ==")
    a0, s0, c0 = ex.a_peak, ex.stop_progress, ex.centre
    span = ex.cfg.n_max - ex.cfg.n_min
    for dn in (0.0, 0.005, 0.01, 0.025, -0.01):
        ex.a_peak = a0 + 2.0 * dn / span
        print(f"  held n = {ex.n_peak + dn:.3f}: {_row(ex.action_fn())['small_lco_fraction']:.2f}")
    ex.a_peak = a0
    step = ex.n_peak - 1.0  # turn progress per control step while holding, x J_req / ci
    for k, label in ((-1, "one control step early"), (1, "one control step late")):
        ex.stop_progress = s0 + k * step * ex.cfg.control_interval / ex.cfg.required_turn
        print(f"  stop {label}: {_row(ex.action_fn())['small_lco_fraction']:.2f}")
    ex.stop_progress = s0
    for d in (-3, 3):
        ex.centre = c0 + d
        print(f"  trigger window shifted by {d:+d} samples: {_row(ex.action_fn())['small_lco_fraction']:.2f}")
    ex.centre = c0


def release_from_fixed_point(cfg: EnvConfig) -> None:
    print("== 3. pull up to n_hold, hold to t_hold, ramp down at 15 g/s, 30 tau level (48 phases) ==")
    rate = cfg.rate_per_tau
    x0s = np.array([start_state(cfg, np.random.default_rng(1_000_000 + i)) for i in range(48)])
    nhs = np.round(np.arange(3.8, 4.3001, 0.025), 3)
    for th in (12.0, 16.0, 20.0):
        mans = []
        for nh in nhs:
            tu = (nh - 1.0) / rate
            td = th + tu
            mans += [fg.ScheduledPullUp(times=(0.0, tu, th, td), load_factors=(1.0, nh, nh, 1.0))] * 48
        tr = fg.simulate(
            cfg.params,
            mans,
            t_end=th + (nhs.max() - 1.0) / rate + 30.0,
            dt=cfg.dt,
            x0=np.tile(x0s, (len(nhs), 1)),
            record_dt=0.01,
        )
        frac = (np.abs(tr.w[:, -500:]).max(axis=1) < 0.5).reshape(len(nhs), 48).mean(axis=1)
        print(f"  t_hold {th:g}: " + " ".join(f"{n:.3f}:{f:.2f}" for n, f in zip(nhs, frac)))
        print(f"    range {frac.min():.2f} .. {frac.max():.2f}")


def regression_clone(ex: PhaseTimedPullUp, epochs: int = 30) -> None:
    """A Gaussian-head PPO policy fitted by MSE to the demonstrator's continuous actions."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from flutter_gym.envs import make_sb3_vec_env
    from flutter_gym.evaluation.harness import LearnedPolicy
    from flutter_gym.training.imitation import rollout_observations, waiting_states

    print(f"== 4. regression (Gaussian head) clone, MSE, {epochs} epochs ==")
    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg, values = ex.cfg, np.array([ex.a_level, ex.a_peak])
    label = lambda o: (ex.act(o) > ex.a_level + 1e-9).astype(np.int64)  # noqa: E731
    obs = np.concatenate(
        [
            rollout_observations(cfg, list(range(0, 512)), label, values),
            rollout_observations(cfg, list(range(512, 768)), label, values, 0.02, np.random.default_rng(0)),
            waiting_states(ex, cfg, 16),
        ]
    )
    target = np.where(ex.act(obs) <= ex.a_level + 1e-9, -1.5, ex.act(obs)).astype(np.float32)  # level: beyond the bound
    mean, var = obs.mean(0), obs.var(0)
    venv = VecNormalize(make_sb3_vec_env(4, seed=0))
    model = PPO(
        "MlpPolicy",
        venv,
        seed=0,
        device="cpu",
        policy_kwargs=dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-3.0),
    )
    pol = model.policy
    x = torch.as_tensor(np.clip((obs - mean) / np.sqrt(var + 1e-8), -10, 10).astype(np.float32))
    y = torch.as_tensor(target)[:, None]
    opt = torch.optim.Adam([p for n, p in pol.named_parameters() if "value_net" not in n and n != "log_std"], lr=1e-3)
    for ep in range(epochs):
        perm = torch.randperm(len(x))
        for i in range(0, len(x), 512):
            idx = perm[i : i + 512]
            loss = ((pol.get_distribution(x[idx]).distribution.mean - y[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        if ep == int(epochs * 0.7):
            for g in opt.param_groups:
                g["lr"] = 2e-4
    with torch.no_grad():
        mse = float(((pol.get_distribution(x).distribution.mean - y) ** 2).mean())
    lp = LearnedPolicy("regression_clone", model, {}, obs_mean=mean.astype(np.float32), obs_var=var.astype(np.float32))
    r = _row(lp.action_fn())
    print(
        f"  {len(x)} samples, train MSE {mse:.2e}; 30 held-out seeds: return {r['mean_return']:.2f}, "
        f"turn met {r['turn_met_fraction']:.2f}, small cycle {r['small_lco_fraction']:.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--regression-clone", action="store_true", help="also section 4 (about 2 min)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    cfg = EnvConfig()
    ex = PhaseTimedPullUp(cfg)
    demonstrator(ex)
    sensitivity(ex)
    release_from_fixed_point(cfg)
    if args.regression_clone:
        regression_clone(ex)
    print(f"(study took {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
