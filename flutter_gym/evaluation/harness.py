"""The whole evaluation behind ``flutter-gym evaluate``: every policy on the same held-out episodes.

Scripted family best members (:mod:`~flutter_gym.controllers.scripted`), optionally the
hand-designed closed-loop demonstrator (:mod:`~flutter_gym.controllers.phase_timed`), and the shipped
or named learned policies (:mod:`~flutter_gym.evaluation.learned`) fly the same episodes with
:func:`~flutter_gym.evaluation.episodes.run_episodes`; one row of metrics per policy.
"""

from __future__ import annotations

import logging
from typing import Any

from ..controllers.phase_timed import PhaseTimedPullUp
from ..controllers.scripted import ScriptedPolicy
from ..envs.panel_env import parse_config
from ..envs.registration import ENV_ID, LANDING_ENV_ID
from ..paths import HELDOUT_SEED_BASE
from ..splits import split_of
from ..validation import integer
from .episodes import (
    CHAOS_THRESHOLD,
    LEVEL_TIME,
    SMALL_LCO_THRESHOLD,
    EpisodeBatch,
    run_episodes,
    small_lco_amplitude,
    summarize,
)
from .grid_search import evaluate_scripted_batch, load_best
from .labels import row_kind, task_observes
from .learned import LearnedPolicy, load_learned, load_manifest, policy_env_kwargs
from .statistics import row_statistics

__all__ = [
    "CHAOS_THRESHOLD",
    "LEVEL_TIME",
    "SMALL_LCO_THRESHOLD",
    "EpisodeBatch",
    "LearnedPolicy",
    "evaluate",
    "evaluate_scripted_batch",
    "format_table",
    "load_learned",
    "load_manifest",
    "overlapping_seed_ranges",
    "pair_with_best_scripted",
    "run_episodes",
    "small_lco_amplitude",
    "summarize",
]

logger = logging.getLogger(__name__)


def evaluate(
    episodes: int = 30,
    seed: int = HELDOUT_SEED_BASE,
    env_kwargs: dict[str, Any] | None = None,
    scripted: list[ScriptedPolicy] | None = None,
    learned: list[LearnedPolicy] | None = None,
    level_time: float = LEVEL_TIME,
    expert: bool = False,
) -> tuple[list[dict[str, Any]], dict[str, EpisodeBatch]]:
    """Rows of the table and the per-policy episode batches (scripted first, with
    ``expert=True`` the hand-designed closed-loop demonstrator of
    :mod:`~flutter_gym.controllers.phase_timed`, then learned)."""
    episodes = integer("evaluate: episodes", episodes, minimum=1)
    seed = integer("evaluate: seed", seed, minimum=0)
    task = dict(env_kwargs or {})
    seeds = [seed + i for i in range(episodes)]
    scripted = load_best() if scripted is None else scripted
    if learned is None:  # the shipped policies of this task's family (not the landing task's)
        learned = [p for p in load_manifest() if p.entry.get("env_id") != LANDING_ENV_ID]
    rows: list[dict[str, Any]] = []
    batches: dict[str, EpisodeBatch] = {}
    tobs = task_observes(parse_config(dict(task)))
    if scripted:
        srows, sb = evaluate_scripted_batch(scripted, seeds, task, level_time)
        for r, b in zip(srows, sb):
            r["observes"] = "sensors"  # an open-loop profile: the clock only
            rows.append(r)
            batches[r["name"]] = b
    if expert:
        try:
            demo = PhaseTimedPullUp(parse_config(dict(task)))
        except ValueError as exc:  # e.g. a sensor-only task, or no landing phase in it
            logger.warning("evaluate: no phase-timed demonstrator for this task (%s)", exc)
        else:
            b = run_episodes(demo.action_fn(), seeds, task, level_time)
            r = summarize(
                f"phase_timed(n={demo.n_peak:g}, J={demo.impulse_factor:g} J_req, closed-loop)",
                "scripted",
                b,
                {
                    "family": "phase_timed",
                    "params": {"n_peak": demo.n_peak, "impulse_factor": demo.impulse_factor, "margin": demo.margin},
                    "kind": row_kind(demo.kind, demo.observes, tobs),
                    "observes": demo.observes,
                },
            )
            rows.append(r)
            batches[r["name"]] = b
    for pol in learned:
        kw = policy_env_kwargs(task, pol.env_kwargs)
        b = run_episodes(pol.action_fn(), seeds, kw, level_time)
        obs = pol.observes(kw, "full")
        r = summarize(
            pol.name,
            "learned",
            b,
            {
                "algo": pol.entry.get("algo"),
                "file": pol.entry.get("file"),
                "kind": row_kind("learned", obs, tobs),
                "observes": obs,
            },
        )
        rows.append(r)
        batches[pol.name] = b
    pair_with_best_scripted(rows, batches)
    return rows, batches


def pair_with_best_scripted(rows: list[dict[str, Any]], batches: dict[str, EpisodeBatch]) -> str | None:
    """Pair every row with the best open-loop scripted row (highest mean return; the
    ``phase_timed`` demonstrator is not one) on the same episodes: ``row["paired_with_best_scripted"]``
    holds the baseline's name and, for the return and for ending on the small cycle, the
    paired bootstrap interval of the difference of the means (percentile, over episodes), the
    fraction of episodes won and the verdict. Returns the baseline's name (None: no scripted row)."""
    open_loop = [r for r in rows if r["kind"] == "scripted" and r.get("family") != "phase_timed"]
    if not open_loop:
        return None
    base = max(open_loop, key=lambda r: r["mean_return"])
    bb = batches[base["name"]]
    for r in rows:
        if r is base:
            continue
        b = batches[r["name"]]
        paired = {}
        for key, a, z in (
            ("return", b.returns, bb.returns),
            ("small_lco", b.small_amplitude < SMALL_LCO_THRESHOLD, bb.small_amplitude < SMALL_LCO_THRESHOLD),
        ):
            st = row_statistics(a.astype(float), z.astype(float))["paired"]
            paired[key] = {"mean": st["mean"], "win_fraction": st["win_fraction"], "verdict": st["verdict"]}
        r["paired_with_best_scripted"] = {"baseline": base["name"], **paired}
    return str(base["name"])


def overlapping_seed_ranges(seed: int, episodes: int, env_id: str = ENV_ID) -> list[str]:
    """Names of the splits other than the test split of ``env_id`` (:mod:`flutter_gym.splits`:
    training lanes, grid search, EvalCallback) that [seed, seed + episodes) touches."""
    sp = split_of(env_id)
    ranges = {
        f"the train split ({sp.train}: training lanes, grid search)": sp.train,
        f"the validation split ({sp.validation}: EvalCallback, model selection)": sp.validation,
    }
    return [k for k, r in ranges.items() if r.overlaps(seed, episodes)]


def format_table(rows: list[dict[str, Any]]) -> str:
    head: tuple[str, ...] = (
        "policy",
        "kind",
        "observes",
        "return (mean ± 95% CI)",
        "turn met",
        "small LCO",
        "chaotic time",
        "max |w/h|",
        "damage/episode",
    )
    base = next((r["paired_with_best_scripted"]["baseline"] for r in rows if "paired_with_best_scripted" in r), None)
    if base is not None:
        head += (f"return minus {base} [95 % CI]", "small LCO minus it [95 % CI]")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(
            "| "
            + " | ".join(
                (
                    r["name"],
                    r["kind"],
                    r.get("observes", "-"),
                    f"{r['mean_return']:.1f} ± {r['return_ci95']:.1f}",
                    f"{r['turn_met_fraction']:.2f}",
                    f"{r['small_lco_fraction']:.2f}",
                    f"{r['chaotic_time_fraction']:.3f}",
                    f"{r['max_abs_w']:.3f}",
                    f"{r['fatigue_damage']:.2e}",
                    *(_paired_cells(r) if base is not None else ()),
                )
            )
            + " |"
        )
    return "\n".join(lines)


def _paired_cells(row: dict[str, Any]) -> tuple[str, str]:
    """The two paired cells of a row: ``+d [lo, hi] verdict`` for the return and the small LCO."""
    p = row.get("paired_with_best_scripted")
    if p is None:
        return ("(baseline)", "(baseline)")
    ret, lco = p["return"], p["small_lco"]
    return (
        f"{ret['mean']['point']:+.1f} [{ret['mean']['low']:+.1f}, {ret['mean']['high']:+.1f}] {ret['verdict']}",
        f"{lco['mean']['point']:+.2f} [{lco['mean']['low']:+.2f}, {lco['mean']['high']:+.2f}] {lco['verdict']}",
    )
