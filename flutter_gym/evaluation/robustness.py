"""Robustness of shipped policies: success measures against a relative perturbation of
``lam`` and against sensor noise (``flutter-gym evaluate --robustness``).

* Nominal-task policies (``PanelFlutterPullUp-v0``) fly the nominal task with ``lam`` scaled
  by ``scale`` (0.98 ... 1.02, including 0.999 and 1.001); for the noise sweep, Gaussian noise
  of standard deviation ``scale`` (observation units) is added to the state part of their
  observation (seeded per episode).
* Randomized-task policies fly held-out randomized episodes with the drawn ``lam`` times
  ``scale`` (``lam_scale``), and the env's ``sensor_noise = scale`` for the noise sweep.

Every point flies the same held-out episodes. Rows: ``{"policy", "task", "param", "scale",
"mean_return", "small_lco_fraction", "turn_met_fraction"}``, ``param`` "lam" or "noise".
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.core import observation_map
from ..envs.panel_env import parse_config
from ..envs.registration import LANDING_ENV_ID, RANDOMIZED_ENV_ID
from ..params import PanelParams
from ..paths import HELDOUT_SEED_BASE
from ..validation import InputError, integer
from .episodes import SMALL_LCO_THRESHOLD, run_episodes
from .learned import LearnedPolicy
from .randomized import LearnedController, policy_task_kwargs, run_randomized

__all__ = ["LAM_SCALES", "NOISE_LEVELS", "robustness_rows", "save_robustness_plot"]

LAM_SCALES = (0.98, 0.99, 0.995, 0.999, 1.0, 1.001, 1.005, 1.01, 1.02)
NOISE_LEVELS = (0.0, 0.01, 0.02, 0.05, 0.1)


def _noisy(fn: Any, k_state: int, level: float, seeds: list[int]) -> Any:
    rng = np.random.default_rng([int(s) for s in seeds])

    def act(obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        o = obs.copy()
        if level > 0.0:
            o[:, :k_state] += (level * np.clip(rng.standard_normal((o.shape[0], k_state)), -5, 5)).astype(o.dtype)
        return fn(o, k, tau)

    return act


def _nominal_row(pol: LearnedPolicy, param: str, scale: float, seeds: list[int]) -> dict[str, Any]:
    kw = dict(pol.env_kwargs)
    base = kw.pop("params", PanelParams(lam=150.0, rx=-3.0 * math.pi**2))
    if param == "lam":
        kw["params"] = dataclasses.replace(base, lam=base.lam * scale)
        fn = pol.action_fn()
    else:
        kw["params"] = base
        k_state = observation_map(parse_config(dict(kw))).shape[0]
        fn = _noisy(pol.action_fn(), k_state, scale, seeds)
    b = run_episodes(fn, seeds, kw)
    return {
        "mean_return": float(np.mean(b.returns)),
        "small_lco_fraction": float(np.mean(b.small_amplitude < SMALL_LCO_THRESHOLD)),
        "turn_met_fraction": float(np.mean((b.turn_progress >= 1.0) & ~b.terminated)),
    }


def _randomized_row(pol: LearnedPolicy, param: str, scale: float, seeds: list[int]) -> dict[str, Any]:
    task = {"lam_scale": scale} if param == "lam" else {"sensor_noise": scale}
    ep = run_randomized(LearnedController(pol), seeds, policy_task_kwargs(task, pol))
    return {
        "mean_return": float(np.mean(ep.returns)),
        "small_lco_fraction": float(np.mean(ep.final_class == 1)),
        "turn_met_fraction": float(np.mean((ep.turn_progress >= 1.0) & ~ep.terminated)),
    }


def robustness_rows(
    policies: list[LearnedPolicy],
    episodes: int = 20,
    seed: int | None = None,
    lam_scales: tuple[float, ...] = LAM_SCALES,
    noise_levels: tuple[float, ...] = NOISE_LEVELS,
    log: Any = None,
) -> list[dict[str, Any]]:
    """Every policy at every ``lam`` scale and noise level on the same held-out episodes."""
    episodes = integer("robustness: episodes", episodes, minimum=1)
    seeds = [(HELDOUT_SEED_BASE if seed is None else seed) + i for i in range(episodes)]
    for pol in policies:
        if pol.entry.get("env_id") == LANDING_ENV_ID:
            raise InputError(
                f"robustness: policy {pol.name!r} is a {LANDING_ENV_ID} policy; this sweep flies the "
                "nominal and randomized tasks' policies (the landing task's: evaluate --robustness --task landing)"
            )
    rows = []
    for pol in policies:
        randomized = pol.entry.get("env_id") == RANDOMIZED_ENV_ID
        one = _randomized_row if randomized else _nominal_row
        for param, scales in (("lam", lam_scales), ("noise", noise_levels)):
            for s in scales:
                r = one(pol, param, float(s), seeds)
                rows.append(
                    {
                        "policy": pol.name,
                        "task": "randomized" if randomized else "nominal",
                        "param": param,
                        "scale": float(s),
                        **r,
                        "episodes": episodes,
                    }
                )
                if log:
                    log(
                        f"robustness: {pol.name} {param} {s:g}: return {r['mean_return']:.1f}, "
                        f"small {r['small_lco_fraction']:.2f}, turn {r['turn_met_fraction']:.2f}"
                    )
    return rows


def save_robustness_plot(rows: list[dict[str, Any]], path: str) -> str:
    """Small-cycle fraction, return and turn met against the lam scale and the noise level."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["policy"] for r in rows))
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex="col")
    for name in names:
        for col, param in enumerate(("lam", "noise")):
            rs = sorted((r for r in rows if r["policy"] == name and r["param"] == param), key=lambda r: r["scale"])
            if not rs:
                continue
            x = [(r["scale"] - 1.0) * 100 if param == "lam" else r["scale"] for r in rs]
            for row, key in enumerate(("small_lco_fraction", "mean_return", "turn_met_fraction")):
                axes[row, col].plot(x, [r[key] for r in rs], "o-", ms=3, label=name)
    for row, key in enumerate(("small-cycle fraction", "mean task return", "turn met")):
        axes[row, 0].set_ylabel(key)
    axes[2, 0].set_xlabel("lam perturbation (%)")
    axes[2, 1].set_xlabel("sensor noise (std, observation units)")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
