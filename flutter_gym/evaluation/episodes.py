"""Episodes of ``PanelFlutterPullUp-v0`` flown in one batch, and their per-episode metrics.

Every policy flies the same K episodes: lane i starts where ``PanelFlutterPullUp-v0`` reset
with seed ``seed + i`` starts (same generator, same start state), and all lanes are stepped by
the env's own compiled batch kernel (:class:`flutter_gym.envs.core.BatchCore`, the one the
scalar env, the vector env and the SB3 adapter call), so the returns are the env's returns.

Per episode: the return; turn met (``J/J_req >= 1`` at the end of the maneuver window);
*ended on the small limit cycle* -- the final panel state is flown on (the load factor
ramped back to 1 at the g-onset limit, then level flight) for ``level_time`` tau with
:func:`flutter_gym.simulate` (all lanes in one batch) and the amplitude ``max |w/h|`` over the
last 5 tau is compared with ``SMALL_LCO_THRESHOLD`` = 0.5 (the small cycle's is 0.365, the
large one's 0.641); the fraction of control steps whose online chaos estimate (the env's
Lyapunov EMA) exceeds ``CHAOS_THRESHOLD`` = 0.3 1/tau (limit cycles stay within -0.4 ..
+0.23), counted after the EMA's 5-tau warm-up; max ``|w/h|``; fatigue damage of the episode's
sensor history (0.01 tau records) by rainflow counting and Miner's rule
(:mod:`flutter_gym.evaluation.fatigue`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from scipy.stats import t as student_t

from ..envs.core import BatchCore, start_state
from ..envs.landing import LEVEL_TIME, SMALL_LCO_THRESHOLD
from ..envs.panel_env import parse_config
from ..kernels.layout import BOOK_CHAOS, ST_NCMD, ST_PROGRESS, ST_REWARD, ST_TERMINATED
from ..maneuvers import ScheduledPullUp
from ..simulate import simulate
from ..validation import InputError
from .fatigue import DEFAULT_SN, miner_damage, stress_per_unit_w

__all__ = [
    "CHAOS_THRESHOLD",
    "CHAOS_WARMUP",
    "LEVEL_TIME",
    "SMALL_LCO_THRESHOLD",
    "ActionFn",
    "EpisodeBatch",
    "EpisodeRecorder",
    "chaotic_time_fraction",
    "run_episodes",
    "small_lco_amplitude",
    "start_states",
    "summarize",
    "t_quantile",
]

CHAOS_THRESHOLD = 0.3
#: The chaos estimate is an EMA started at 0 with a 5 tau window: steps before this tau are
#: not counted in the chaotic-time fraction.
CHAOS_WARMUP = 5.0

ActionFn = Callable[[np.ndarray, int, float], np.ndarray]


@dataclass
class EpisodeBatch:
    """Per-lane results of one policy on B episodes."""

    seeds: list[int]
    returns: np.ndarray  # (B,)
    turn_progress: np.ndarray  # (B,) J/J_req at the end of the maneuver window
    terminated: np.ndarray  # (B,) bool
    final_state: np.ndarray  # (B, 2N)
    final_load: np.ndarray  # (B,)
    load_factor: np.ndarray  # (B, steps) load factor at the end of each control step
    w: np.ndarray  # (B, steps * records) sensor w/h, NaN after termination
    chaos: np.ndarray  # (B, steps) online Lyapunov EMA
    t_w: np.ndarray  # (steps * records,)
    t_step: np.ndarray  # (steps,)
    small_amplitude: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (B,)
    damage: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (B,)


def start_states(cfg: Any, seeds: list[int]) -> np.ndarray:
    """The start state of ``PanelFlutterPullUp-v0`` reset with each seed, (B, 2N)."""
    return np.stack([start_state(cfg, seeding.np_random(int(s))[0]) for s in seeds])


class EpisodeRecorder:
    """Per-lane records of B episodes stepped by a :class:`~flutter_gym.envs.core.BatchCore`,
    each lane up to its termination: return, turn progress at the end of the maneuver window,
    load factor, command, sensor w, chaos estimate, final state and load factor."""

    def __init__(self, cfg: Any, core: Any, x0: np.ndarray) -> None:
        b, steps, nrec = core.num, cfg.episode_steps, core.n_rec
        self.cfg, self.core = cfg, core
        self.ret = np.zeros(b)
        self.alive = np.ones(b, dtype=bool)
        self.terminated = np.zeros(b, dtype=bool)
        self.prog = np.zeros(b)
        self.load = np.full((b, steps), np.nan)
        self.cmd = np.full((b, steps), np.nan)
        self.w = np.full((b, steps * nrec), np.nan)
        self.chaos = np.full((b, steps), np.nan)
        self.final_x = np.array(x0, dtype=float)
        self.final_n = np.ones(b)

    def record(self, k: int) -> None:
        """Record control step k, just flown by the core."""
        core, alive, man = self.core, self.alive, self.cfg.maneuver_steps
        st, nrec = core.stats, core.n_rec
        self.ret += np.where(alive, st[:, ST_REWARD], 0.0)
        self.load[alive, k] = core.nload[alive]
        self.cmd[alive, k] = st[alive, ST_NCMD]
        self.w[alive, k * nrec : (k + 1) * nrec] = core.wrec[alive, :, 0]
        self.chaos[alive, k] = core.book[alive, BOOK_CHAOS]
        self.final_x[alive] = core.x[alive]
        self.final_n[alive] = core.nload[alive]
        if k == man - 1:
            self.prog = np.where(alive, st[:, ST_PROGRESS], self.prog)
        term = alive & (st[:, ST_TERMINATED] > 0.5)
        if k < man - 1:
            self.prog = np.where(term, st[:, ST_PROGRESS], self.prog)
        self.terminated |= term
        self.alive &= ~term


def chaotic_time_fraction(chaos: np.ndarray, t_step: np.ndarray) -> np.ndarray:
    """Per lane, the fraction of the recorded control steps after the chaos estimate's
    warm-up whose Lyapunov EMA exceeds ``CHAOS_THRESHOLD`` (steps after termination, NaN,
    do not count)."""
    c = chaos[:, t_step > CHAOS_WARMUP]
    return np.nanmean(np.where(np.isnan(c), np.nan, c > CHAOS_THRESHOLD), axis=1)


def run_episodes(
    action_fn: ActionFn,
    seeds: list[int],
    env_kwargs: dict[str, Any] | None = None,
    level_time: float = LEVEL_TIME,
    x0: np.ndarray | None = None,
) -> EpisodeBatch:
    """Fly one episode per seed with ``action_fn(obs (B, d) float32, k, tau) -> actions (B,)``."""
    cfg = parse_config(dict(env_kwargs or {}))
    b = len(seeds)
    core = BatchCore(cfg, b)
    starts = start_states(cfg, seeds) if x0 is None else np.asarray(x0, dtype=float)
    for i in range(b):
        core.reset_lane(i, starts[i])
    rec = EpisodeRecorder(cfg, core, starts)
    for k in range(cfg.episode_steps):
        # actions travel as float32, the action space's dtype (as through gym / SB3)
        act = np.asarray(action_fn(core.obs.copy(), k, k * cfg.control_interval), dtype=np.float32).reshape(b)
        core.step(np.clip(act.astype(np.float64), -1.0, 1.0))
        rec.record(k)
    steps, nrec = cfg.episode_steps, core.n_rec
    ret, prog, terminated, final_x, final_n = rec.ret, rec.prog, rec.terminated, rec.final_x, rec.final_n
    load, w, chaos = rec.load, rec.w, rec.chaos
    dt_rec = cfg.control_interval / nrec
    batch = EpisodeBatch(
        seeds=list(seeds),
        returns=ret,
        turn_progress=prog,
        terminated=terminated,
        final_state=final_x,
        final_load=final_n,
        load_factor=load,
        w=w,
        chaos=chaos,
        t_w=(np.arange(steps * nrec) + 1) * dt_rec,
        t_step=(np.arange(steps) + 1) * cfg.control_interval,
    )
    batch.small_amplitude = small_lco_amplitude(cfg, final_x, final_n, level_time)
    batch.small_amplitude[terminated] = np.inf
    k_sigma = stress_per_unit_w(nu=cfg.params.nu, h_over_a=cfg.params.h_over_a)
    batch.damage = np.array([miner_damage(row, DEFAULT_SN, k_sigma) for row in w])
    return batch


def small_lco_amplitude(
    cfg: Any, x: np.ndarray, n_final: np.ndarray, level_time: float = LEVEL_TIME, window: float = 5.0
) -> np.ndarray:
    """max |w/h| over the last ``window`` tau of ``level_time`` tau flown from states ``x``
    (B, 2N): the load factor ramps from ``n_final`` back to 1 at the g-onset limit, then level."""
    if level_time <= window:
        raise InputError(f"evaluate: level_time must exceed {window} tau, got {level_time!r}")
    ok = np.all(np.isfinite(x), axis=1) & np.isfinite(n_final)
    out = np.full(x.shape[0], np.inf)
    if not np.any(ok):
        return out
    rate = cfg.rate_per_tau
    mans = []
    for n in n_final[ok]:
        t_down = max(abs(float(n) - 1.0) / rate, 1e-3)
        mans.append(ScheduledPullUp((0.0, t_down), (float(n), 1.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = simulate([cfg.params] * int(ok.sum()), mans, level_time, dt=cfg.dt, x0=x[ok], record_dt=0.01)
    w = np.atleast_2d(tr.w)
    tail = tr.t >= tr.t[-1] - window
    amp = np.max(np.abs(w[:, tail]), axis=1)
    amp[~np.isfinite(amp)] = np.inf
    out[ok] = amp
    return out


def t_quantile(k: int) -> float:
    """The two-sided 95 % Student-t quantile for a mean over ``k`` samples (NaN for k < 2)."""
    if k < 2:
        return float("nan")
    return float(student_t.ppf(0.975, k - 1))


def summarize(name: str, kind: str, batch: EpisodeBatch, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """One row of the evaluation table (the documented ``--json`` keys first)."""
    k = len(batch.seeds)
    r = batch.returns
    ci = t_quantile(k) * float(np.std(r, ddof=1)) / math.sqrt(k) if k > 1 else float("nan")
    absw = np.nanmax(np.abs(batch.w), axis=1)
    chaotic = chaotic_time_fraction(batch.chaos, batch.t_step)
    row = {
        "name": name,
        "kind": kind,
        "mean_return": float(np.mean(r)),
        "small_lco_fraction": float(np.mean(batch.small_amplitude < SMALL_LCO_THRESHOLD)),
        "turn_met_fraction": float(np.mean((batch.turn_progress >= 1.0) & ~batch.terminated)),
        "return_ci95": ci,
        "return_std": float(np.std(r, ddof=1)) if k > 1 else 0.0,
        "chaotic_time_fraction": float(np.mean(chaotic)),
        "max_abs_w": float(np.max(absw)),
        "mean_max_abs_w": float(np.mean(absw)),
        "fatigue_damage": float(np.mean(batch.damage)),
        "terminated_fraction": float(np.mean(batch.terminated)),
        "mean_turn_progress": float(np.mean(batch.turn_progress)),
        "fatigue_model": f"rainflow + Miner, sigma = {stress_per_unit_w() / 1e6:.1f} MPa x w/h, {DEFAULT_SN.name}",
        "episodes": k,
        "seeds": [int(batch.seeds[0]), int(batch.seeds[-1])] if k else [],
    }
    if extra:
        row.update(extra)
    return row
