"""The grid search of the scripted pull-up families (:mod:`flutter_gym.controllers.scripted`):
every member of a family flown on the training seeds in one kernel batch, the best by mean
return kept; and the shipped result (``best.json``) loaded back."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers.scripted import FAMILIES, ScriptedPolicy, family_grid
from ..envs.panel_env import parse_config
from ..envs.registration import ENV_ID
from ..paths import scripted_best_file
from ..splits import grid_seeds
from ..validation import InputError
from .episodes import LEVEL_TIME, ActionFn, EpisodeBatch, run_episodes, start_states, summarize

__all__ = ["evaluate_scripted_batch", "grid_search", "load_best", "scripted_action_fn"]


def scripted_action_fn(policies: list[ScriptedPolicy], per_policy: int, cfg: Any) -> ActionFn:
    """Actions for lanes ``j * per_policy + s`` (policy j, seed s)."""

    def fn(obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        a = np.array([p.action(tau, cfg.n_min, cfg.n_max) for p in policies])
        return np.repeat(a, per_policy)

    return fn


def evaluate_scripted_batch(
    policies: list[ScriptedPolicy], seeds: list[int], env_kwargs: dict[str, Any], level_time: float = LEVEL_TIME
) -> tuple[list[dict[str, Any]], list[EpisodeBatch]]:
    """Summary rows and episode batches of several scripted policies on the same seeds, all in
    one kernel batch."""
    cfg = parse_config(dict(env_kwargs))
    s = len(seeds)
    starts = start_states(cfg, seeds)
    big = run_episodes(
        scripted_action_fn(policies, s, cfg),
        list(seeds) * len(policies),
        env_kwargs,
        level_time,
        x0=np.tile(starts, (len(policies), 1)),
    )
    rows, batches = [], []
    for j, p in enumerate(policies):
        sl = slice(j * s, (j + 1) * s)
        sub = EpisodeBatch(
            seeds=list(seeds),
            returns=big.returns[sl],
            turn_progress=big.turn_progress[sl],
            terminated=big.terminated[sl],
            final_state=big.final_state[sl],
            final_load=big.final_load[sl],
            load_factor=big.load_factor[sl],
            w=big.w[sl],
            chaos=big.chaos[sl],
            t_w=big.t_w,
            t_step=big.t_step,
            small_amplitude=big.small_amplitude[sl],
            damage=big.damage[sl],
        )
        rows.append(summarize(p.name, "scripted", sub, {"family": p.family, "params": dict(p.params)}))
        batches.append(sub)
    return rows, batches


def grid_search(
    family: str,
    env_kwargs: dict[str, Any] | None = None,
    n_seeds: int = 32,
    seed: int | None = None,
    grid: list[ScriptedPolicy] | None = None,
) -> dict[str, Any]:
    """Run every grid member of ``family`` on ``n_seeds`` training seeds; the best member is
    the one with the highest mean return. Returns ``{"family", "best", "grid": [...]}``."""
    cfg = parse_config(dict(env_kwargs or {}))
    members = grid if grid is not None else family_grid(family, cfg)
    if not members:
        raise InputError(f"grid_search: the {family} grid is empty")
    seeds = grid_seeds(ENV_ID, n_seeds, seed, "grid_search")  # the train split only
    rows, _ = evaluate_scripted_batch(members, seeds, env_kwargs or {})
    best = max(range(len(rows)), key=lambda i: rows[i]["mean_return"])
    return {
        "family": family,
        "seeds": [seeds[0], seeds[-1]],
        "n_seeds": n_seeds,
        "env_kwargs": _jsonable(env_kwargs or {}),
        "criterion": "max mean_return (all members meet the turn)",
        "best": {
            **members[best].to_dict(),
            **{k: rows[best][k] for k in ("mean_return", "small_lco_fraction", "turn_met_fraction")},
        },
        "grid": [{**m.to_dict(), **r} for m, r in zip(members, rows)],
    }


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        out[k] = asdict(v) if hasattr(v, "__dataclass_fields__") else v
    return out


def default_best_path() -> Path:
    """The shipped ``best.json`` of the grid search."""
    return scripted_best_file()


def load_best(path: str | Path | None = None) -> list[ScriptedPolicy]:
    """The best member of every family from ``best.json`` (grid-search output; default the shipped one)."""
    path = Path(path) if path is not None else default_best_path()
    if not path.is_file():
        raise InputError(
            f"scripted: {str(path)!r} does not exist; run `python experiments/scripted_grid/grid_search.py` first"
        )
    data = json.loads(path.read_text())
    return [ScriptedPolicy.from_dict(data[f]) for f in FAMILIES if f in data]
