"""Scripted (open-loop) pull-ups that drive ``PanelFlutterPullUp-v0`` and their grid search.

Three families, each a commanded load factor ``n_cmd(tau)`` over the maneuver window (the env
follows the command at its g-onset limit and flies level in the coast window):

* ``constant``    -- ``n_cmd = n`` for the whole window;
* ``sinusoidal``  -- the paper's half-sine pull-up (Sec. III.G): ``n_cmd = 1 + (n_amp - 1)
  sin(pi (tau - t_start)/duration)`` on ``(t_start, t_start + duration)``, level outside;
* ``trapezoid``   -- ramp-hold-ramp at ``rate`` (a fraction of the g-onset limit, so the
  airplane flies it exactly): ramp from 1 to ``n_hold`` starting at ``t_start``, hold
  ``t_hold``, ramp back to 1.

Every member of a grid is built so that it meets the env's turn requirement
``J = int (n - 1) dtau >= J_req`` (the impulse of the *flown*, rate-limited profile is computed
exactly by :func:`flown_impulse`); members that do not are dropped before the search.
The grid search (:func:`grid_search`) runs all members on the training seeds
(``GRID_SEED_BASE + i``) in one batch and picks the member with the highest mean return.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.panel_env import parse_config
from ..paths import GRID_SEED_BASE, scripted_best_file
from .episodes import LEVEL_TIME, ActionFn, EpisodeBatch, run_episodes, start_states, summarize

__all__ = [
    "FAMILIES",
    "ScriptedPolicy",
    "evaluate_scripted_batch",
    "family_grid",
    "flown_impulse",
    "flown_profile",
    "grid_search",
    "load_best",
]

FAMILIES = ("constant", "sinusoidal", "trapezoid")


@dataclass(frozen=True)
class ScriptedPolicy:
    """An open-loop command ``n_cmd(tau)``; ``params`` are the family's parameters."""

    family: str
    params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"ScriptedPolicy: family must be one of {FAMILIES}, got {self.family!r}")
        need = {"constant": ("n",), "sinusoidal": ("n_amp", "t_start", "duration"),
                "trapezoid": ("n_hold", "t_start", "t_hold", "rate")}[self.family]
        missing = [k for k in need if k not in self.params]
        if missing:
            raise ValueError(f"ScriptedPolicy({self.family}): missing parameter(s) {missing}; needs {list(need)}")
        object.__setattr__(self, "params", {k: float(self.params[k]) for k in need})

    @property
    def name(self) -> str:
        p = self.params
        if self.family == "constant":
            return f"constant(n={p['n']:g})"
        if self.family == "sinusoidal":
            return f"sinusoidal(n_amp={p['n_amp']:g}, t1={p['t_start']:g}, D={p['duration']:g})"
        return f"trapezoid(n={p['n_hold']:g}, t1={p['t_start']:g}, hold={p['t_hold']:.3g}, rate={p['rate']:.3g}/tau)"

    def command(self, tau: np.ndarray | float) -> np.ndarray:
        """Commanded load factor at ``tau`` (inside the maneuver window)."""
        t = np.asarray(tau, dtype=float)
        p = self.params
        if self.family == "constant":
            return np.full_like(t, p["n"])
        if self.family == "sinusoidal":
            s = (t - p["t_start"]) / p["duration"]
            inside = (s > 0.0) & (s < 1.0)
            return np.where(inside, 1.0 + (p["n_amp"] - 1.0) * np.sin(np.pi * np.clip(s, 0.0, 1.0)), 1.0)
        t_up = (p["n_hold"] - 1.0) / p["rate"]
        t0 = p["t_start"]
        t1 = t0 + t_up
        t2 = t1 + p["t_hold"]
        t3 = t2 + t_up
        return np.interp(t, [t0, t1, t2, t3], [1.0, p["n_hold"], p["n_hold"], 1.0], left=1.0, right=1.0)

    def action(self, tau: float, n_min: float, n_max: float) -> float:
        """The env action in [-1, 1] commanding ``n_cmd(tau)``."""
        n = float(self.command(tau))
        return float(np.clip(2.0 * (n - n_min) / (n_max - n_min) - 1.0, -1.0, 1.0))

    def to_dict(self) -> dict[str, Any]:
        return {"family": self.family, "params": dict(self.params), "name": self.name}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ScriptedPolicy:
        return cls(str(d["family"]), dict(d["params"]))


def flown_profile(policy: ScriptedPolicy, cfg: Any) -> tuple[np.ndarray, np.ndarray]:
    """The load factor the airplane flies: knots (tau, n) of the piecewise-linear, rate-limited
    response to the policy's command sampled at the control steps (as the env does; the
    action travels as float32, the action space's dtype)."""
    rate = cfg.rate_per_tau
    dtc = cfg.control_interval
    n = 1.0
    ts, ns = [0.0], [1.0]

    def act_to_n(a: float) -> float:
        return cfg.n_min + (a + 1.0) / 2.0 * (cfg.n_max - cfg.n_min)

    for k in range(cfg.episode_steps):
        t = k * dtc
        cmd = act_to_n(float(np.float32(policy.action(t, cfg.n_min, cfg.n_max)))) if k < cfg.maneuver_steps else 1.0
        d = cmd - n
        reach = abs(d) / rate
        if reach < dtc and d != 0.0:
            ts.append(t + reach)
            ns.append(cmd)
        n = cmd if reach <= dtc else n + math.copysign(rate * dtc, d)
        ts.append(t + dtc)
        ns.append(n)
    return np.array(ts), np.array(ns)


def flown_impulse(policy: ScriptedPolicy, cfg: Any) -> float:
    """``J = int_0^{maneuver_window} (n - 1) dtau`` of the flown profile (exact)."""
    t, n = flown_profile(policy, cfg)
    keep = t <= cfg.maneuver_window + 1e-12
    t, n = t[keep], n[keep]
    return float(np.sum(0.5 * (n[1:] + n[:-1] - 2.0) * np.diff(t)))


def family_grid(family: str, cfg: Any, margin: float = 1.02) -> list[ScriptedPolicy]:
    """The grid of ``family``: every member meets ``J >= margin J_req`` (flown profile)."""
    jreq = cfg.required_turn
    rate = cfg.rate_per_tau
    win = cfg.maneuver_window
    out: list[ScriptedPolicy] = []
    if family == "constant":
        cands = [ScriptedPolicy("constant", {"n": n}) for n in np.round(np.arange(1.5, 6.01, 0.25), 3)]
    elif family == "sinusoidal":
        cands = []
        for n_amp, dur, t1 in itertools.product((1.75, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0),
                                                 (2.0, 5.0, 8.0, 10.0, 12.0, 15.0, 20.0),
                                                 (0.0, 2.5, 5.0, 7.5, 10.0, 12.5, 15.0)):
            if t1 + dur <= win + 1e-9:
                cands.append(ScriptedPolicy("sinusoidal", {"n_amp": n_amp, "t_start": t1, "duration": dur}))
    elif family == "trapezoid":
        cands = []
        for n_hold, frac, t1, extra in itertools.product((1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0),
                                                         (0.25, 0.5, 1.0), (0.0, 2.0, 4.0, 6.0, 8.0),
                                                         (1.05, 1.3, 1.6)):
            r = frac * rate
            t_up = (n_hold - 1.0) / r
            # impulse of the trapezoid: (n_hold - 1) (t_hold + t_up) = extra * J_req
            t_hold = extra * jreq / (n_hold - 1.0) - t_up
            if t_hold < 0.0 or t1 + 2.0 * t_up + t_hold > win + 1e-9:
                continue
            cands.append(ScriptedPolicy("trapezoid", {"n_hold": n_hold, "t_start": t1,
                                                      "t_hold": round(t_hold, 4), "rate": r}))
    else:
        raise ValueError(f"family_grid: family must be one of {FAMILIES}, got {family!r}")
    for c in cands:
        if flown_impulse(c, cfg) >= margin * jreq:
            out.append(c)
    return out


def scripted_action_fn(policies: list[ScriptedPolicy], per_policy: int, cfg: Any) -> ActionFn:
    """Actions for lanes ``j * per_policy + s`` (policy j, seed s)."""

    def fn(obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        a = np.array([p.action(tau, cfg.n_min, cfg.n_max) for p in policies])
        return np.repeat(a, per_policy)

    return fn


def evaluate_scripted_batch(policies: list[ScriptedPolicy], seeds: list[int], env_kwargs: dict[str, Any],
                            level_time: float = LEVEL_TIME) -> tuple[list[dict[str, Any]], list[EpisodeBatch]]:
    """Summary rows and episode batches of several scripted policies on the same seeds, all in
    one kernel batch."""
    cfg = parse_config(dict(env_kwargs))
    s = len(seeds)
    starts = start_states(cfg, seeds)
    big = run_episodes(scripted_action_fn(policies, s, cfg), list(seeds) * len(policies), env_kwargs,
                       level_time, x0=np.tile(starts, (len(policies), 1)))
    rows, batches = [], []
    for j, p in enumerate(policies):
        sl = slice(j * s, (j + 1) * s)
        sub = EpisodeBatch(seeds=list(seeds), returns=big.returns[sl], turn_progress=big.turn_progress[sl],
                           terminated=big.terminated[sl], final_state=big.final_state[sl],
                           final_load=big.final_load[sl], load_factor=big.load_factor[sl], w=big.w[sl],
                           chaos=big.chaos[sl], t_w=big.t_w, t_step=big.t_step,
                           small_amplitude=big.small_amplitude[sl], damage=big.damage[sl])
        rows.append(summarize(p.name, "scripted", sub, {"family": p.family, "params": dict(p.params)}))
        batches.append(sub)
    return rows, batches


def grid_search(family: str, env_kwargs: dict[str, Any] | None = None, n_seeds: int = 32,
                seed: int | None = None, grid: list[ScriptedPolicy] | None = None) -> dict[str, Any]:
    """Run every grid member of ``family`` on ``n_seeds`` training seeds; the best member is
    the one with the highest mean return. Returns ``{"family", "best", "grid": [...]}``."""
    cfg = parse_config(dict(env_kwargs or {}))
    members = grid if grid is not None else family_grid(family, cfg)
    if not members:
        raise ValueError(f"grid_search: the {family} grid is empty")
    base = GRID_SEED_BASE if seed is None else int(seed)
    seeds = [base + i for i in range(n_seeds)]
    rows, _ = evaluate_scripted_batch(members, seeds, env_kwargs or {})
    best = max(range(len(rows)), key=lambda i: rows[i]["mean_return"])
    return {"family": family, "seeds": [seeds[0], seeds[-1]], "n_seeds": n_seeds,
            "env_kwargs": _jsonable(env_kwargs or {}), "criterion": "max mean_return (all members meet the turn)",
            "best": {**members[best].to_dict(), **{k: rows[best][k] for k in ("mean_return", "small_lco_fraction",
                                                                                "turn_met_fraction")}},
            "grid": [{**m.to_dict(), **r} for m, r in zip(members, rows)]}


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
        raise ValueError(f"scripted: {str(path)!r} does not exist; run `python agents/grid_search.py` first")
    data = json.loads(path.read_text())
    return [ScriptedPolicy.from_dict(data[f]) for f in FAMILIES if f in data]
