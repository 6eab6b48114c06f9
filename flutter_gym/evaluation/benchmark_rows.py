"""The rows of a benchmark flown on a task's seeds, with their per-episode metrics.

A :class:`Task` is a registered env id with its registered keyword arguments (its version's
defaults) and its splits. :func:`fly_learned` flies a trained policy, :func:`baseline_rows`
the scripted rows (level flight on the randomized tasks, the best member of every scripted
family from a grid search on the train split) and the references (the phase-timed
demonstrator, the nominal-model MPC and the oracle MPC). Every row is a dict with
``name, kind, observes, algo, seed, returns`` and ``metrics`` (per-episode lists, in seed
order).
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np

from ..controllers.mpc import NominalMPC, OracleMPC
from ..controllers.phase_timed import PhaseTimedPullUp
from ..controllers.scripted import FAMILIES, ScriptedPolicy
from ..envs.panel_env import parse_config
from ..envs.randomized import parse_randomized
from ..envs.registration import ENV_ID, RANDOMIZED_ENV_ID, task_kwargs
from ..paths import scripted_randomized_file
from ..splits import Splits, split_of
from ..validation import InputError
from .episodes import LEVEL_TIME, SMALL_LCO_THRESHOLD, EpisodeBatch, chaotic_time_fraction, run_episodes
from .grid_search import load_best
from .labels import row_kind, task_observes
from .learned import LearnedPolicy, policy_env_kwargs
from .randomized import (
    CLASSES,
    ContextEpisodes,
    FnController,
    LearnedController,
    ScriptedController,
    grid_search_randomized,
    policy_task_kwargs,
    run_randomized,
    same_task,
)

__all__ = ["TASK_ALIASES", "Task", "baseline_rows", "fly_learned", "resolve_task", "scripted_members"]

logger = logging.getLogger(__name__)

#: Short names of ``--task``.
TASK_ALIASES = {"nominal": ENV_ID, "randomized": RANDOMIZED_ENV_ID}


@dataclass(frozen=True)
class Task:
    """A registered task: its id, registered kwargs, splits and whether its flight condition is drawn."""

    env_id: str
    kwargs: dict[str, Any]
    splits: Splits
    randomized: bool

    def cfg(self) -> Any:
        if self.randomized:
            return parse_randomized(dict(self.kwargs))[1]
        return parse_config(dict(self.kwargs))

    @property
    def observes(self) -> str:
        return task_observes(self.cfg())


def resolve_task(task: str) -> Task:
    """``nominal``, ``randomized`` or a registered env id of the nominal or randomized task
    (e.g. ``PanelFlutterPullUpRandomized-v0``); ValueError otherwise."""
    env_id = TASK_ALIASES.get(task, task)
    splits = split_of(env_id)  # names the tasks with splits
    kwargs = task_kwargs(env_id)
    randomized = str(gymnasium.spec(env_id).entry_point).startswith("flutter_gym.envs.randomized:")
    if not randomized and env_id != ENV_ID:
        raise InputError(
            f"benchmark: --task {task!r}: benchmark rows exist for {sorted(TASK_ALIASES)} and the "
            f"versions of {RANDOMIZED_ENV_ID.rsplit('-', 1)[0]}, not for {env_id}"
        )
    return Task(env_id, kwargs, splits, randomized)


def _clean(x: Any) -> Any:
    """JSON-ready per-episode values: floats rounded to 6 decimals, non-finite -> None."""
    out = []
    for v in np.asarray(x).tolist():
        if isinstance(v, float):
            out.append(round(v, 6) if math.isfinite(v) else None)
        else:
            out.append(v)
    return out


def _metrics_randomized(ep: ContextEpisodes) -> dict[str, list[Any]]:
    names = np.array(list(CLASSES) + ["diverged_or_terminated"])
    return {
        "turn_met": _clean(((ep.turn_progress >= 1.0) & ~ep.terminated).astype(int)),
        "final_class": names[np.where(ep.final_class >= 0, ep.final_class, len(CLASSES))].tolist(),
        "max_abs_w": _clean(np.nanmax(np.abs(ep.w), axis=1)),
        "chaotic_time": _clean(chaotic_time_fraction(ep.chaos, ep.t_step)),
        "fatigue_damage": _clean(ep.damage),
        "context": [_clean(c) for c in ep.contexts],
    }


def _metrics_nominal(b: EpisodeBatch) -> dict[str, list[Any]]:
    return {
        "turn_met": _clean(((b.turn_progress >= 1.0) & ~b.terminated).astype(int)),
        "small_lco": _clean((b.small_amplitude < SMALL_LCO_THRESHOLD).astype(int)),
        "max_abs_w": _clean(np.nanmax(np.abs(b.w), axis=1)),
        "chaotic_time": _clean(chaotic_time_fraction(b.chaos, b.t_step)),
        "fatigue_damage": _clean(b.damage),
    }


def _row(
    name: str,
    kind: str,
    observes: str,
    ep: Any,
    randomized: bool,
    algo: str | None = None,
    seed: int | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    metrics = _metrics_randomized(ep) if randomized else _metrics_nominal(ep)
    return {
        "name": name,
        "kind": kind,
        "observes": observes,
        "algo": algo,
        "seed": seed,
        "returns": _clean(ep.returns),
        "metrics": metrics,
        **(extra or {}),
    }


def fly_learned(
    pol: LearnedPolicy,
    task: Task,
    seeds: list[int],
    name: str | None = None,
    seed: int | None = None,
    classify: bool = True,
    level_time: float = LEVEL_TIME,
) -> dict[str, Any]:
    """A learned policy's row on ``seeds`` (``classify=False``: returns only, for model selection)."""
    if task.randomized:
        kw = policy_task_kwargs(dict(task.kwargs), pol)
        ep: Any = run_randomized(LearnedController(pol), seeds, kw, level_time, classify=classify)
    else:
        kw = policy_env_kwargs(dict(task.kwargs), pol.env_kwargs)
        ep = run_episodes(pol.action_fn(), seeds, kw, level_time)
    observes = pol.observes(kw, "sensors" if task.randomized else "full")
    algo = pol.entry.get("algo")
    row = _row(
        name or pol.name,
        row_kind("learned", observes, task.observes),
        observes,
        ep,
        task.randomized,
        algo=None if algo is None else str(algo),
        seed=pol.entry.get("seed") if seed is None else seed,
        extra={"trained_on": pol.entry.get("env_id")},
    )
    if not classify:
        row.pop("metrics")
    return row


def scripted_members(task: Task, n_seeds: int = 64) -> tuple[list[ScriptedPolicy], dict[str, Any]]:
    """The best member of every scripted family, grid-searched on the train split of ``task``:
    the shipped grid search when it flew this task, else a fresh one (run 0: the first
    ``n_seeds`` grid seeds)."""
    if not task.randomized:
        return load_best(), {"source": "flutter_gym/data/scripted/best.json"}
    path = scripted_randomized_file()
    data = json.loads(path.read_text()) if path.is_file() else {}
    shipped_kwargs = (data.get("task") or [{}])[0]
    if data and same_task(shipped_kwargs, dict(task.kwargs)):
        members = [ScriptedPolicy.from_dict(data[f][0]["best"]) for f in FAMILIES if data.get(f)]
        return members, {
            "source": "flutter_gym/data/scripted/randomized.json (run 0)",
            "grid_seeds": data[FAMILIES[0]][0]["seeds"],
        }
    members, searched = [], {}
    for family in FAMILIES:
        res = grid_search_randomized(family, n_seeds, task.splits.grid.start, env_kwargs=dict(task.kwargs))
        members.append(ScriptedPolicy.from_dict(res["best"]))
        searched[family] = res["best"]
        logger.info(f"benchmark: grid search {family}: best {res['best']['name']} on seeds {res['seeds']}")
    return members, {
        "source": "grid search on the train split",
        "grid_seeds": [task.splits.grid.start, task.splits.grid.start + n_seeds - 1],
        "best": searched,
    }


def baseline_rows(
    task: Task,
    seeds: list[int],
    members: list[ScriptedPolicy],
    references: bool = True,
    level_time: float = LEVEL_TIME,
    log: Any = None,
) -> list[dict[str, Any]]:
    """The scripted rows and (``references=True``) the reference rows on ``seeds``."""
    say = log or (lambda msg: None)
    cfg = task.cfg()
    tobs = task.observes
    kw = dict(task.kwargs)
    rows = []
    ep: Any
    if task.randomized:
        level = ScriptedPolicy("constant", {"n": 1.0})
        plan = [("level flight (n = 1)", level, "level_flight")] + [(p.name, p, p.family) for p in members]
        for name, p, family in plan:
            say(f"flying {name}")
            ctrl = ScriptedController([p], len(seeds), cfg, name=name)
            ep = run_randomized(ctrl, seeds, kw, level_time)
            rows.append(
                _row(
                    name,
                    row_kind(ctrl.kind, ctrl.observes, tobs),
                    ctrl.observes,
                    ep,
                    True,
                    extra={"family": family, "params": dict(p.params)},
                )
            )
    else:
        for p in members:
            say(f"flying {p.name}")
            ctrl = ScriptedController([p], len(seeds), cfg)
            ep = run_episodes(ctrl.act, seeds, kw, level_time)
            rows.append(
                _row(
                    p.name,
                    row_kind(ctrl.kind, ctrl.observes, tobs),
                    ctrl.observes,
                    ep,
                    False,
                    extra={"family": p.family, "params": dict(p.params)},
                )
            )
    if not references:
        return rows
    full = {**kw, "observation": "full"}
    demo = PhaseTimedPullUp(parse_config({}))
    name = "phase_timed (nominal model)" if task.randomized else "phase_timed"
    say(f"flying {name}")
    params = {"n_peak": demo.n_peak, "impulse_factor": demo.impulse_factor, "margin": demo.margin}
    if task.randomized:
        ctrl_fn = FnController(
            name, demo.kind, lambda: PhaseTimedPullUp(parse_config({})).action_fn(), observes=demo.observes
        )
        ep = run_randomized(ctrl_fn, seeds, full, level_time)
    else:
        ep = run_episodes(demo.action_fn(), seeds, full, level_time)
    rows.append(
        _row(
            name,
            row_kind(demo.kind, demo.observes, tobs),
            demo.observes,
            ep,
            task.randomized,
            extra={"family": "phase_timed", "params": params},
        )
    )
    if task.randomized:
        for planner_class in (NominalMPC, OracleMPC):
            planner = planner_class(cfg)
            say(f"flying {planner.name}")
            ep = run_randomized(planner, seeds, full, level_time)
            rows.append(
                _row(
                    planner.name,
                    row_kind(planner.kind, planner.observes, tobs),
                    planner.observes,
                    ep,
                    True,
                    extra={"family": "mpc" if planner.model == "nominal" else "mpc_oracle", **planner.describe()},
                )
            )
    return rows
