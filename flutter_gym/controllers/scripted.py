"""Scripted (open-loop) pull-ups that drive ``PanelFlutterPullUp-v0``.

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
The grid search over them is :mod:`flutter_gym.evaluation.grid_search`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..validation import InputError

__all__ = [
    "FAMILIES",
    "ScriptedPolicy",
    "family_grid",
    "flown_impulse",
    "flown_profile",
]

FAMILIES = ("constant", "sinusoidal", "trapezoid")


@dataclass(frozen=True)
class ScriptedPolicy:
    """An open-loop command ``n_cmd(tau)``; ``params`` are the family's parameters."""

    family: str
    params: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise InputError(f"ScriptedPolicy: family must be one of {FAMILIES}, got {self.family!r}")
        need = {
            "constant": ("n",),
            "sinusoidal": ("n_amp", "t_start", "duration"),
            "trapezoid": ("n_hold", "t_start", "t_hold", "rate"),
        }[self.family]
        missing = [k for k in need if k not in self.params]
        if missing:
            raise InputError(f"ScriptedPolicy({self.family}): missing parameter(s) {missing}; needs {list(need)}")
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

    for k in range(cfg.episode_steps):
        t = k * dtc
        a = float(np.float32(policy.action(t, cfg.n_min, cfg.n_max)))
        cmd = float(cfg.load_factor_of(a)) if k < cfg.maneuver_steps else 1.0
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
        for n_amp, dur, t1 in itertools.product(
            (1.75, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0),
            (2.0, 5.0, 8.0, 10.0, 12.0, 15.0, 20.0),
            (0.0, 2.5, 5.0, 7.5, 10.0, 12.5, 15.0),
        ):
            if t1 + dur <= win + 1e-9:
                cands.append(ScriptedPolicy("sinusoidal", {"n_amp": n_amp, "t_start": t1, "duration": dur}))
    elif family == "trapezoid":
        cands = []
        for n_hold, frac, t1, extra in itertools.product(
            (1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0), (0.25, 0.5, 1.0), (0.0, 2.0, 4.0, 6.0, 8.0), (1.05, 1.3, 1.6)
        ):
            r = frac * rate
            t_up = (n_hold - 1.0) / r
            # impulse of the trapezoid: (n_hold - 1) (t_hold + t_up) = extra * J_req
            t_hold = extra * jreq / (n_hold - 1.0) - t_up
            if t_hold < 0.0 or t1 + 2.0 * t_up + t_hold > win + 1e-9:
                continue
            cands.append(
                ScriptedPolicy("trapezoid", {"n_hold": n_hold, "t_start": t1, "t_hold": round(t_hold, 4), "rate": r})
            )
    else:
        raise InputError(f"family_grid: family must be one of {FAMILIES}, got {family!r}")
    for c in cands:
        if flown_impulse(c, cfg) >= margin * jreq:
            out.append(c)
    return out
