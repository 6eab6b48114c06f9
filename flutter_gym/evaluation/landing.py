"""``flutter-gym evaluate --task landing``: every row of ``PanelFlutterPullUpLanding-v0`` on
the same test episodes, with the landing fraction per 0.5 % bin of ``delta = lam/150 - 1``
and each row's paired landing difference to the best scripted row.

The rows: the constant pull-up and the time-delayed feedback descent from the sensors
(:class:`~flutter_gym.controllers.delayed_feedback.DelayedFeedbackDescent`), each the best
member of its grid (:data:`CONSTANTS`, :data:`DELAYED_FEEDBACK_GRID`) on training episodes by
landing fraction, then mean return; the open-loop phase-timed rule;
with ``mpc=True`` the MPC references of
:func:`~flutter_gym.evaluation.landing_references.reference_controllers`, and every learned
policy of the landing task. Every row carries ``kind`` and ``observes`` from its controller.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..controllers.delayed_feedback import DelayedFeedbackDescent
from ..controllers.landing_mpc import adaptive_mpc, oracle_mpc, robust_mpc, sensor_mpc
from ..envs.landing import PanelFlutterPullUpLandingVectorEnv
from ..envs.registration import LANDING_ENV_ID
from ..splits import grid_seeds
from .landing_learned import LearnedLandingController, bin_fractions, landing_robustness, paired_difference
from .landing_references import (
    ConstantController,
    LandingEpisodes,
    PhaseTimedController,
    fly_controllers,
    fly_landing,
    reference_controllers,
    summary_row,
)
from .learned import LearnedPolicy, observation_kwargs

__all__ = [
    "CONSTANTS",
    "DELAYED_FEEDBACK_GRID",
    "best_constant",
    "best_delayed_feedback",
    "format_landing_table",
    "landing_robustness_rows",
    "landing_rows",
]

#: The constant pull-ups of the grid search (load factors over the window).
CONSTANTS = (1.3, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
#: The delayed feedback's grid: (gain, descent rate per tau) pairs.
DELAYED_FEEDBACK_GRID = tuple((g, r) for g in (-5.0, -3.0, -1.0, 0.0) for r in (0.1, 0.2, 0.3))


def _log(log: Callable[[str], None] | None, msg: str) -> None:
    if log is not None:
        log(msg)


def _grid_search(members: list[Any], params: list[dict[str, float]], seeds: list[int], venv: Any) -> tuple[Any, dict]:
    eps = [fly_landing(c, seeds, venv=venv) for c in members]
    scores = [(float(np.mean(e.landed)), float(np.mean(e.returns))) for e in eps]
    best = max(range(len(members)), key=lambda i: scores[i])
    record = {
        "seeds": [seeds[0], seeds[-1]],
        "criterion": "max landing fraction, then mean return",
        "grid": [p | {"landing_fraction": s[0], "mean_return": s[1]} for p, s in zip(params, scores)],
    }
    return members[best], record


def _grid_lanes(n_seeds: int, env_kwargs: dict[str, Any] | None) -> tuple[list[int], Any]:
    """The grid search's training episodes and a vector env with a lane for each."""
    seeds = grid_seeds(LANDING_ENV_ID, n_seeds, owner="landing grid search")
    return seeds, PanelFlutterPullUpLandingVectorEnv(len(seeds), **dict(env_kwargs or {}))


def best_constant(n_seeds: int = 64, env_kwargs: dict[str, Any] | None = None) -> tuple[ConstantController, dict]:
    """The constant of :data:`CONSTANTS` that lands most often on ``n_seeds`` training
    episodes (ties: the higher mean return), and the search's record."""
    seeds, venv = _grid_lanes(n_seeds, env_kwargs)
    members = [ConstantController(venv.cfg, n) for n in CONSTANTS]
    return _grid_search(members, [{"n": n} for n in CONSTANTS], seeds, venv)


def best_delayed_feedback(
    n_seeds: int = 64, env_kwargs: dict[str, Any] | None = None
) -> tuple[DelayedFeedbackDescent, dict]:
    """The member of :data:`DELAYED_FEEDBACK_GRID` that lands most often on ``n_seeds``
    training episodes (the constant's episodes; ties: the higher mean return), and the record."""
    seeds, venv = _grid_lanes(n_seeds, env_kwargs)
    members = [DelayedFeedbackDescent(venv.cfg, g, r) for g, r in DELAYED_FEEDBACK_GRID]
    params = [{"gain": g, "rate": r} for g, r in DELAYED_FEEDBACK_GRID]
    return _grid_search(members, params, seeds, venv)


def _row(ep: LandingEpisodes) -> dict[str, Any]:
    row = summary_row(ep)
    row["task"] = "landing"
    if row["observes"] != "sensors":  # the task observes the sensors: the true state is privileged
        row["kind"] = "reference"
    row["landed"] = ep.landed.astype(bool).tolist()
    row["delta_bins"] = bin_fractions(ep.lam, ep.landed)
    return row


def landing_rows(
    episodes: int,
    seed: int,
    learned: list[LearnedPolicy],
    mpc: bool = False,
    grid_episodes: int = 64,
    env_kwargs: dict[str, Any] | None = None,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Every row on the episodes ``seed .. seed + episodes - 1`` (module docstring)."""
    seeds = list(range(int(seed), int(seed) + int(episodes)))
    constant, record = best_constant(grid_episodes, env_kwargs)
    _log(log, f"landing: grid search on training episodes: {constant.name}")
    cfg = constant.cfg
    controllers: list[Any] = [constant, PhaseTimedController(cfg)]
    feedback_record = None
    if cfg.observation == "sensors":  # the rule reads the sensors: no row on a full-state task
        feedback, feedback_record = best_delayed_feedback(grid_episodes, env_kwargs)
        _log(log, f"landing: grid search on training episodes: {feedback.name}")
        controllers.insert(1, feedback)
    if mpc:
        controllers += reference_controllers(cfg)
    flown = fly_controllers(controllers, seeds, env_kwargs)
    for p in learned:  # each in lanes of its own observation layout, on the same episodes
        if p.entry.get("env_id") == LANDING_ENV_ID:
            controllers.append(LearnedLandingController(p))
            kw = {**dict(env_kwargs or {}), **observation_kwargs(p.env_kwargs)}
            flown.append(fly_landing(controllers[-1], seeds, kw))
    rows = []
    for c, ep in zip(controllers, flown):
        _log(log, f"landing: {c.name}: landed {np.mean(ep.landed):.2f} in {ep.seconds:.0f} s")
        rows.append(_row(ep))
    rows[0]["grid_search"] = record
    if feedback_record is not None:
        rows[1]["grid_search"] = feedback_record
    scripted = [r for r in rows if r["kind"] == "scripted"]
    base = max(scripted, key=lambda r: (r["landing_fraction"], r["mean_return"]))
    for r in rows:
        r["best_scripted"] = base["name"]
        if r is not base:
            r["landing_vs_best_scripted"] = paired_difference(
                np.asarray(r["landed"], dtype=float), np.asarray(base["landed"], dtype=float)
            )
    return rows


def format_landing_table(rows: list[dict[str, Any]]) -> str:
    """A Markdown table of :func:`landing_rows`."""
    out = [
        "| policy | kind | observes | landed | worst 0.5 % bin | minus best scripted [95 % CI] | turn met | return |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        worst = min(b["landing_fraction"] for b in r["delta_bins"] if b["episodes"])
        d = r.get("landing_vs_best_scripted")
        diff = "(baseline)" if d is None else f"{d['mean']:+.2f} [{d['low']:+.2f}, {d['high']:+.2f}]"
        out.append(
            f"| {r['name']} | {r['kind']} | {r['observes']} | {r['landing_fraction']:.2f} | {worst:.2f} | {diff} | "
            f"{r['turn_met_fraction']:.2f} | {r['mean_return']:.1f} ± {r['return_ci95']:.1f} |"
        )
    return "\n".join(out)


def _learned_maker(p: LearnedPolicy) -> Callable[[Any], Any]:
    def make(cfg: Any) -> Any:
        return LearnedLandingController(p)

    return make


def landing_robustness_rows(
    learned: list[LearnedPolicy],
    episodes: int,
    seed: int,
    mpc: bool = False,
    log: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Rows ``{policy, param, scale, landing_fraction, turn_met_fraction, mean_return}`` of the
    landing task's learned policies, the delayed feedback's grid-searched member (the
    scripted row that reads the sensors) and, with ``mpc``, the MPC references, against
    delta and sensor noise, on the same episodes at every point."""
    seeds = list(range(int(seed), int(seed) + int(episodes)))
    makers: list[tuple[str, Callable[[Any], Any], dict[str, Any]]] = [
        (p.name, _learned_maker(p), observation_kwargs(p.env_kwargs))
        for p in learned
        if p.entry.get("env_id") == LANDING_ENV_ID
    ]
    feedback, _ = best_delayed_feedback()
    _log(log, f"robustness: grid search on training episodes: {feedback.name}")
    makers.append((feedback.name, lambda cfg: DelayedFeedbackDescent(cfg, feedback.gain, feedback.rate), {}))
    if mpc:
        makers += [(f.__name__, f, {}) for f in (robust_mpc, sensor_mpc, adaptive_mpc, oracle_mpc)]
    rows: list[dict[str, Any]] = []
    for name, make, kw in makers:
        rows += landing_robustness(make, name, seeds, kw, done=lambda r: _log(log, f"robustness: {r}"))
    for r in rows:
        r["task"] = "landing"
    return rows
