"""Evaluation on ``PanelFlutterPullUpRandomized-v1``: every policy flies the same held-out
episodes (episode i = the env reset with seed ``seed + i``: same context, start and sensor
noise) in one native vector env, so the returns are the task's, unshaped.

Per episode, besides the task return: turn met, chaotic time (the env's Lyapunov EMA above
``CHAOS_THRESHOLD`` after its warm-up), max ``|w/h|``, the fatigue damage of the episode's
sensor history relative to level flight in the same episode (same context, start and noise:
1.0 = no better than flying level), and the *final class* of the panel after the episode:
the load factor ramped back to 1 at the g-onset limit, then level flight for ``level_time``
tau; ``chaotic`` when the largest Lyapunov exponent over its last 20 tau exceeds
``FINAL_CHAOS_LLE``, ``fixed_point`` when ``w/h`` varies by less than ``FIXED_RANGE`` over
its last 10 tau, else ``small_lco`` / ``large_lco`` by ``max |w/h|`` there against
``SMALL_LCO_THRESHOLD``. The *context class* of an episode is the final class of level
flight in it: the attractor that flight condition keeps the panel on (the per-class
breakdown of the tables).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from scipy.stats import trim_mean

from ..analysis._common import pack_inputs, run_stats
from ..analysis.lyapunov import run_tangent
from ..controllers.mpc import NominalMPC, OracleMPC
from ..controllers.phase_timed import PhaseTimedPullUp
from ..controllers.scripted import FAMILIES, ScriptedPolicy, family_grid
from ..envs.panel_env import parse_config
from ..envs.randomized import PanelFlutterPullUpRandomizedVectorEnv, parse_randomized
from ..envs.registration import ENV_ID, LANDING_ENV_ID, RANDOMIZED_ENV_ID
from ..maneuvers import ScheduledPullUp
from ..paths import scripted_randomized_file
from ..splits import grid_seeds, split_of
from ..validation import InputError, integer
from .episodes import LEVEL_TIME, SMALL_LCO_THRESHOLD, EpisodeRecorder, chaotic_time_fraction, t_quantile
from .fatigue import DEFAULT_SN, miner_damage, stress_per_unit_w
from .labels import row_kind, task_observes
from .learned import LearnedPolicy

__all__ = [
    "CLASSES",
    "ContextEpisodes",
    "Controller",
    "LearnedController",
    "ScriptedController",
    "final_classes",
    "iqm",
    "member_returns",
    "run_randomized",
    "same_task",
    "summarize_randomized",
]

#: Final / context classes (index = code); -1 = diverged or terminated.
CLASSES = ("fixed_point", "small_lco", "large_lco", "chaotic")
FINAL_CHAOS_LLE = 0.25
FIXED_RANGE = 0.02


class Controller(Protocol):
    """A policy for a batch of lanes: ``reset(venv)`` at the start, then ``act`` per step."""

    name: str
    kind: str  # scripted | learned | reference (flutter_gym.evaluation.labels; most also carry `observes`)

    def reset(self, venv: Any) -> None: ...

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray: ...


class ScriptedController:
    """Open-loop commands: lanes ``j * per + s`` fly ``policies[j]``."""

    kind = "scripted"
    observes = "sensors"  # the clock only: no more than the sensors

    def __init__(self, policies: list[ScriptedPolicy], per: int, cfg: Any, name: str | None = None) -> None:
        self.policies, self.per, self.cfg = policies, per, cfg
        self.name = name or (policies[0].name if len(policies) == 1 else "scripted")

    def reset(self, venv: Any) -> None:
        pass

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        a = np.array([p.action(tau, self.cfg.n_min, self.cfg.n_max) for p in self.policies])
        return np.repeat(a, self.per)


class LearnedController:
    """An SB3 policy flown as it was trained (:meth:`LearnedPolicy.action_fn`: observation
    statistics, frame stack, recurrent state, decision rate)."""

    kind = "learned"

    def __init__(self, pol: LearnedPolicy) -> None:
        self.pol = pol
        self.name = pol.name
        self._fn = pol.action_fn()

    def reset(self, venv: Any) -> None:
        self._fn = self.pol.action_fn()

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        return self._fn(obs, k, tau)


@dataclass
class ContextEpisodes:
    """Per-lane results of one controller on B randomized episodes."""

    seeds: list[int]
    contexts: np.ndarray  # (B, 3) lam, rx_over_pi2, pressure (flown)
    returns: np.ndarray  # (B,)
    turn_progress: np.ndarray  # (B,)
    terminated: np.ndarray  # (B,) bool
    load_factor: np.ndarray  # (B, steps)
    w: np.ndarray  # (B, steps * records) sensor w/h, NaN after termination
    chaos: np.ndarray  # (B, steps)
    t_step: np.ndarray  # (steps,)
    final_class: np.ndarray  # (B,) index into CLASSES, -1 diverged/terminated
    final_amplitude: np.ndarray  # (B,) max |w/h| over the last 10 tau of level flight
    damage: np.ndarray  # (B,) rainflow + Miner
    commands: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (B, steps) commanded n


def final_classes(
    params: list[Any], x: np.ndarray, n_final: np.ndarray, rate: float, dt: float, level_time: float = LEVEL_TIME
) -> tuple[np.ndarray, np.ndarray]:
    """Final class (index into :data:`CLASSES`, -1 for non-finite states) and amplitude of
    states ``x`` (B, 2N) flown back to level flight (module docstring)."""
    if level_time < 25.0:
        raise InputError(f"evaluate: level_time must be >= 25 tau for the final class, got {level_time!r}")
    b = x.shape[0]
    codes = np.full(b, -1, dtype=np.int64)
    amp = np.full(b, np.inf)
    ok = np.all(np.isfinite(x), axis=1) & np.isfinite(n_final)
    if not np.any(ok):
        return codes, amp
    idx = np.flatnonzero(ok)
    mans = [
        ScheduledPullUp((0.0, max(abs(float(n_final[i]) - 1.0) / rate, 1e-3)), (float(n_final[i]), 1.0)) for i in idx
    ]
    inp = pack_inputs("evaluate", [params[i] for i in idx], mans, x[idx], dt, 0.0, level_time)
    n_all = int(round(level_time / dt))
    n_amp = int(round(10.0 / dt))
    st = run_stats(inp, 0.0, dt, n_all - n_amp, n_amp, section=params[0].n_modes, max_points=4)
    every = int(round(0.1 / dt))
    n_lle = int(round(20.0 / dt)) // every * every
    n_tr = (n_all - n_lle) // every * every
    lle, _, _ = run_tangent(inp, 1, 0.0, dt, n_tr, n_lle, every)
    a = np.maximum(np.abs(st.w_min), np.abs(st.w_max))
    c = np.where(
        lle[:, 0] > FINAL_CHAOS_LLE,
        3,
        np.where(st.w_max - st.w_min < FIXED_RANGE, 0, np.where(a < SMALL_LCO_THRESHOLD, 1, 2)),
    )
    bad = st.diverged | ~np.isfinite(lle[:, 0])
    c[bad] = -1
    a[bad] = np.inf
    codes[idx] = c
    amp[idx] = a
    return codes, amp


def run_randomized(
    controller: Controller,
    seeds: list[int],
    env_kwargs: dict[str, Any] | None = None,
    level_time: float = LEVEL_TIME,
    venv: Any = None,
    classify: bool = True,
) -> ContextEpisodes:
    """Fly one episode per seed with ``controller`` in a native randomized vector env
    (``classify=False`` skips the final classes and the fatigue damage: a grid search's
    criterion is the return)."""
    b = len(seeds)
    if venv is None:
        venv = PanelFlutterPullUpRandomizedVectorEnv(b, **dict(env_kwargs or {}))
    cfg, core = venv.cfg, venv.core
    obs, info = venv.reset(seed=[int(s) for s in seeds])
    ctx = np.stack([info["context"][k] for k in ("lam", "rx_over_pi2", "pressure")], axis=1)
    params = [venv.lanes.params(i) for i in range(b)]
    controller.reset(venv)
    rec = EpisodeRecorder(cfg, core, core.x)
    for k in range(cfg.episode_steps):
        act = np.asarray(controller.act(obs, k, k * cfg.control_interval), dtype=np.float32).reshape(b, 1)
        obs, *_ = venv.step(act)
        rec.record(k)
    final_x, final_n, w, terminated = rec.final_x, rec.final_n, rec.w, rec.terminated
    if classify:
        codes, amp = final_classes(params, final_x, final_n, cfg.rate_per_tau, cfg.dt, level_time)
        k_sigma = stress_per_unit_w(nu=cfg.params.nu, h_over_a=cfg.params.h_over_a)
        damage = np.array([miner_damage(row, DEFAULT_SN, k_sigma) for row in w])
    else:
        codes, amp, damage = np.full(b, -1), np.full(b, np.nan), np.full(b, np.nan)
    codes[terminated] = -1
    return ContextEpisodes(
        seeds=list(seeds),
        contexts=ctx,
        returns=rec.ret,
        turn_progress=rec.prog,
        terminated=terminated,
        load_factor=rec.load,
        w=w,
        chaos=rec.chaos,
        t_step=(np.arange(cfg.episode_steps) + 1) * cfg.control_interval,
        final_class=codes,
        final_amplitude=amp,
        damage=damage,
        commands=rec.cmd,
    )


def iqm(x: np.ndarray) -> float:
    """Interquartile mean (rliable's ``aggregate_iqm``: the mean of the middle 50 %)."""
    return float(trim_mean(np.asarray(x, dtype=float).ravel(), proportiontocut=0.25))


def summarize_randomized(
    name: str, kind: str, ep: ContextEpisodes, level: ContextEpisodes, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One row of the randomized table; ``level`` is level flight on the same episodes."""
    k = len(ep.seeds)
    r = ep.returns
    ci = t_quantile(k) * float(np.std(r, ddof=1)) / math.sqrt(k) if k > 1 else float("nan")
    absw = np.nanmax(np.abs(ep.w), axis=1)
    chaotic = chaotic_time_fraction(ep.chaos, ep.t_step)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = ep.damage / level.damage
    ratio = ratio[np.isfinite(ratio) & (level.damage > 0)]
    ctx_class = level.final_class
    per_class = {}
    for c, cname in enumerate(CLASSES):
        m = ctx_class == c
        if np.any(m):
            per_class[cname] = {
                "episodes": int(m.sum()),
                "mean_return": float(np.mean(r[m])),
                "small_lco_fraction": float(np.mean(ep.final_class[m] == 1)),
                "turn_met_fraction": float(np.mean((ep.turn_progress[m] >= 1.0) & ~ep.terminated[m])),
            }
    row = {
        "name": name,
        "kind": kind,
        "task": "randomized",
        "mean_return": float(np.mean(r)),
        "iqm_return": iqm(r),
        "return_ci95": ci,
        "return_std": float(np.std(r, ddof=1)) if k > 1 else 0.0,
        "turn_met_fraction": float(np.mean((ep.turn_progress >= 1.0) & ~ep.terminated)),
        "small_lco_fraction": float(np.mean(ep.final_class == 1)),
        "final_class_fractions": {cname: float(np.mean(ep.final_class == c)) for c, cname in enumerate(CLASSES)}
        | {"diverged_or_terminated": float(np.mean(ep.final_class < 0))},
        "chaotic_time_fraction": float(np.mean(chaotic)),
        "max_abs_w": float(np.nanmax(absw)),
        "mean_max_abs_w": float(np.nanmean(absw)),
        "fatigue_vs_level": float(np.median(ratio)) if ratio.size else None,
        "fatigue_damage": float(np.mean(ep.damage)),
        "terminated_fraction": float(np.mean(ep.terminated)),
        "per_context_class": per_class,
        "episodes": k,
        "seeds": [int(ep.seeds[0]), int(ep.seeds[-1])] if k else [],
    }
    if extra:
        row.update(extra)
    return row


_OBS_KEYS = ("observation", "sensor_points", "context_in_obs")


def member_returns(
    members: list[ScriptedPolicy],
    seeds: list[int],
    env_kwargs: dict[str, Any] | None = None,
    lanes_per_call: int = 1024,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every scripted member flown on every episode ``seeds[i]``: the task returns and whether
    the turn was met, each ``(member, episode)``, and the episodes' contexts ``(episode, 3)``
    (at most ``lanes_per_call`` lanes per vector env)."""
    _, cfg = parse_randomized(dict(env_kwargs or {}))
    n = len(seeds)
    per_call = max(1, lanes_per_call // n)
    returns, met, contexts = [], [], np.zeros((n, 3))
    for lo in range(0, len(members), per_call):
        chunk = members[lo : lo + per_call]
        ep = run_randomized(ScriptedController(chunk, n, cfg), list(seeds) * len(chunk), env_kwargs, classify=False)
        returns.append(ep.returns.reshape(len(chunk), n))
        met.append(((ep.turn_progress >= 1.0) & ~ep.terminated).reshape(len(chunk), n))
        contexts = ep.contexts[:n]
    return np.concatenate(returns), np.concatenate(met), contexts


def same_task(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two sets of randomized-env kwargs fly the same task: equal after parsing
    (defaults filled in), the observation keys aside."""

    def strip(kw: dict[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in kw.items() if k not in _OBS_KEYS}

    return parse_randomized(strip(a)) == parse_randomized(strip(b))


def grid_search_randomized(
    family: str,
    n_seeds: int = 64,
    seed: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    lanes_per_call: int = 1024,
) -> dict[str, Any]:
    """Every member of a scripted family's grid on ``n_seeds`` training episodes (contexts of
    seeds ``seed + i``, default the grid range of the train split, :mod:`flutter_gym.splits`);
    the best member has the highest mean task return. Returns ``{"family", "seeds", "best", "grid"}``."""
    _, cfg = parse_randomized(dict(env_kwargs or {}))
    members = family_grid(family, cfg)
    if not members:
        raise InputError(
            f"grid_search_randomized: no member of the {family} grid meets the turn "
            f"(required_turn={cfg.required_turn:g} in a {cfg.maneuver_window:g}-tau window)"
        )
    seeds = grid_seeds(RANDOMIZED_ENV_ID, n_seeds, seed, "grid_search_randomized")  # the train split only
    returns, met, _ = member_returns(members, seeds, env_kwargs, lanes_per_call)
    means: list[float] = returns.mean(axis=1).tolist()
    turn: list[float] = met.mean(axis=1).tolist()
    best = int(np.argmax(means))
    return {
        "family": family,
        "task": "randomized",
        "seeds": [seeds[0], seeds[-1]],
        "n_seeds": n_seeds,
        "criterion": "max mean task return on the training contexts",
        "best": {**members[best].to_dict(), "mean_return": means[best], "turn_met_fraction": turn[best]},
        "grid": [{**m.to_dict(), "mean_return": mr, "turn_met_fraction": t} for m, mr, t in zip(members, means, turn)],
    }


class FnController:
    """A batched ``action_fn(obs, k, tau)`` (e.g. the phase-timed demonstrator) as a controller."""

    def __init__(self, name: str, kind: str, make_fn: Any, observes: str = "sensors") -> None:
        self.name, self.kind, self._make, self.observes = name, kind, make_fn, observes
        self._fn: Any = None

    def reset(self, venv: Any) -> None:
        self._fn = self._make()

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        return np.asarray(self._fn(obs, k, tau), dtype=np.float64).reshape(-1)


#: Observation-side keys a learned policy brings to the randomized task (the rest is the task's).
def policy_task_kwargs(task: dict[str, Any], pol: LearnedPolicy) -> dict[str, Any]:
    """The randomized task with a learned policy's observation: a policy trained on the
    nominal task keeps its own observation mode (default the full state)."""
    kw = dict(task)
    own = dict(pol.env_kwargs)
    if pol.entry.get("env_id", ENV_ID) != RANDOMIZED_ENV_ID:
        own.setdefault("observation", "full")
    for k in _OBS_KEYS:
        if k in own:
            kw[k] = own[k]
    return kw


def evaluate_randomized(
    episodes: int | None = None,
    seed: int | None = None,
    scripted: list[ScriptedPolicy] | None = None,
    learned: list[LearnedPolicy] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    expert: bool = True,
    mpc: bool = False,
    level_time: float = LEVEL_TIME,
) -> tuple[list[dict[str, Any]], dict[str, ContextEpisodes]]:
    """Rows of the randomized table (level flight first, then the scripted families' best
    members, the phase-timed demonstrator, with ``mpc=True`` the nominal-model MPC and the
    oracle MPC that knows the context, the learned policies)
    and their episodes. Every row flies the same held-out episodes ``seed + i`` (default: the
    test split of the task, :mod:`flutter_gym.splits`); each row carries ``kind`` and
    ``observes`` (:mod:`~flutter_gym.evaluation.labels`)."""
    test = split_of(RANDOMIZED_ENV_ID).test
    episodes = integer("evaluate: episodes", test.size if episodes is None else episodes, minimum=1)
    seed = test.start if seed is None else seed
    task = dict(env_kwargs or {})
    _, cfg = parse_randomized(task)
    tobs = task_observes(cfg)

    def labels(kind: str, observes: str) -> dict[str, str]:
        return {"kind": row_kind(kind, observes, tobs), "observes": observes}

    seeds = [seed + i for i in range(episodes)]
    level = run_randomized(
        ScriptedController([ScriptedPolicy("constant", {"n": 1.0})], episodes, cfg), seeds, task, level_time
    )
    sc = labels(ScriptedController.kind, ScriptedController.observes)
    rows = [summarize_randomized("level flight (n = 1)", "scripted", level, level, {"family": "level_flight", **sc})]
    eps: dict[str, ContextEpisodes] = {rows[0]["name"]: level}
    for p in scripted or []:
        ep = run_randomized(ScriptedController([p], episodes, cfg), seeds, task, level_time)
        rows.append(
            summarize_randomized(p.name, "scripted", ep, level, {"family": p.family, "params": dict(p.params), **sc})
        )
        eps[p.name] = ep
    if expert:
        demo_task = {**task, "observation": "full"}
        name = "phase_timed (nominal model)"
        ctrl = FnController(
            name,
            PhaseTimedPullUp.kind,
            lambda: PhaseTimedPullUp(parse_config({})).action_fn(),
            observes=PhaseTimedPullUp.observes,
        )
        ep = run_randomized(ctrl, seeds, demo_task, level_time)
        rows.append(
            summarize_randomized(
                name, ctrl.kind, ep, level, {"family": "phase_timed", **labels(ctrl.kind, ctrl.observes)}
            )
        )
        eps[name] = ep
    if mpc:
        for planner_class, family in ((NominalMPC, "mpc"), (OracleMPC, "mpc_oracle")):
            planner = planner_class(cfg)
            ep = run_randomized(planner, seeds, {**task, "observation": "full"}, level_time)
            rows.append(
                summarize_randomized(
                    planner.name,
                    planner.kind,
                    ep,
                    level,
                    {"family": family, **planner.describe(), **labels(planner.kind, planner.observes)},
                )
            )
            eps[planner.name] = ep
    for pol in learned or []:
        if pol.entry.get("env_id") == LANDING_ENV_ID:
            raise InputError(
                f"evaluate: policy {pol.name!r} is a {LANDING_ENV_ID} policy; its table is evaluate --task landing"
            )
        kw = policy_task_kwargs(task, pol)
        ep = run_randomized(LearnedController(pol), seeds, kw, level_time)
        rows.append(
            summarize_randomized(
                pol.name,
                "learned",
                ep,
                level,
                {
                    "algo": pol.entry.get("algo"),
                    "file": pol.entry.get("file"),
                    "trained_on": pol.entry.get("env_id", ENV_ID),
                    **labels("learned", pol.observes(kw, "sensors")),
                },
            )
        )
        eps[pol.name] = ep
    return rows, eps


def load_randomized_scripted(path: Any = None, run: int = 0) -> list[ScriptedPolicy]:
    """The best member of every family from the randomized grid search (run ``run``)."""
    path = Path(path) if path is not None else scripted_randomized_file()
    if not path.is_file():
        raise InputError(
            f"evaluate: {str(path)!r} does not exist; run `python experiments/scripted_grid/grid_search_randomized.py`"
        )
    data = json.loads(path.read_text())
    return [ScriptedPolicy.from_dict(data[f][run]["best"]) for f in FAMILIES if f in data and len(data[f]) > run]


def format_randomized_table(rows: list[dict[str, Any]]) -> str:
    head = (
        "policy",
        "kind",
        "observes",
        "return (mean ± 95% CI)",
        "IQM",
        "turn met",
        "final: fixed / small / large / chaos",
        "chaotic time",
        "max |w/h|",
        "fatigue vs level",
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        f = r["final_class_fractions"]
        lines.append(
            "| "
            + " | ".join(
                (
                    r["name"],
                    r["kind"],
                    r.get("observes", "-"),
                    f"{r['mean_return']:.1f} ± {r['return_ci95']:.1f}",
                    f"{r['iqm_return']:.1f}",
                    f"{r['turn_met_fraction']:.2f}",
                    f"{f['fixed_point']:.2f} / {f['small_lco']:.2f} / {f['large_lco']:.2f} / {f['chaotic']:.2f}",
                    f"{r['chaotic_time_fraction']:.3f}",
                    f"{r['max_abs_w']:.3f}",
                    "-" if r["fatigue_vs_level"] is None else f"{r['fatigue_vs_level']:.2f}",
                )
            )
            + " |"
        )
    return "\n".join(lines)


def format_class_breakdown(rows: list[dict[str, Any]]) -> str:
    """Mean return per context class (the level-flight attractor of the episode's context)."""
    head = ["policy"] + [f"{c} (n={rows[0]['per_context_class'].get(c, {}).get('episodes', 0)})" for c in CLASSES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["name"]]
        for c in CLASSES:
            d = r["per_context_class"].get(c)
            cells.append("-" if d is None else f"{d['mean_return']:.1f} (small {d['small_lco_fraction']:.2f})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
