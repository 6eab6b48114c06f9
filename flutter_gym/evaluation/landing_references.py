"""The landing task's reference controllers, flown on the same test episodes.

:func:`fly_landing` flies one controller on the episodes ``seeds`` of
``PanelFlutterPullUpLanding-v0`` in one native vector env (episode i = the env reset with
seed ``seeds[i]``: same flight condition, start and sensor noise for every controller) and
returns the task's own per-episode returns, the env's landed flags (``info["landed"]`` at
the episode's end) and whether the turn was met. :func:`fly_controllers` does that for a
list. A controller has ``name``, ``kind`` ("scripted" | "learned" | "reference"),
``observes`` ("sensors" | "full_state" | "full_state+context"), ``reset(venv)`` and
``act(obs, k, tau) -> actions (B,)``.

Besides the MPCs of :mod:`flutter_gym.controllers.landing_mpc` (:func:`reference_controllers`):
:class:`PhaseTimedController`, the open-loop phase-timed rule timed on the nominal model
(it reads the true state to find the phase), and :class:`ConstantController`, a constant
pull-up over the window.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers.landing_mpc import MPCSettings, adaptive_mpc, oracle_mpc, robust_mpc, sensor_mpc
from ..controllers.phase_timed import PhaseTimedPullUp
from ..envs.core import observation_map
from ..envs.landing import PanelFlutterPullUpLandingVectorEnv
from ..kernels.layout import ST_PROGRESS
from ..validation import InputError
from .episodes import t_quantile

__all__ = [
    "ConstantController",
    "LandingEpisodes",
    "PhaseTimedController",
    "fly_controllers",
    "fly_landing",
    "note_landings",
    "reference_controllers",
    "summary_row",
]


@dataclass
class LandingEpisodes:
    """Per-episode results of one controller on the landing task."""

    name: str
    kind: str
    observes: str
    seeds: list[int]
    returns: np.ndarray  # (B,) the task's return (landing term included)
    landed: np.ndarray  # (B,) bool, the env's judgement at the episode's end
    turn_met: np.ndarray  # (B,) bool, J >= J_req at the window's end and not terminated
    lam: np.ndarray  # (B,) the episode's hidden lam
    amplitude: np.ndarray  # (B,) the judge's max |w/h| over the last 5 tau of level flight
    seconds: float  # wall time of the batch

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready per-episode lists."""
        return {
            "name": self.name,
            "kind": self.kind,
            "observes": self.observes,
            "seeds": list(self.seeds),
            "returns": self.returns.tolist(),
            "landed": self.landed.astype(bool).tolist(),
            "turn_met": self.turn_met.astype(bool).tolist(),
            "lam": self.lam.tolist(),
            "amplitude": [float(a) if np.isfinite(a) else None for a in self.amplitude],
            "seconds": self.seconds,
            "landing_fraction": float(np.mean(self.landed)),
            "turn_met_fraction": float(np.mean(self.turn_met)),
        }


def summary_row(ep: LandingEpisodes) -> dict[str, Any]:
    """One row of an evaluation table: ``name, kind, observes, mean_return,
    landing_fraction`` (also as ``small_lco_fraction``), ``turn_met_fraction``, the return's
    95 % interval half-width, the episodes and their seeds' range, and the per-episode
    returns in seed order."""
    k = len(ep.seeds)
    sd = float(np.std(ep.returns, ddof=1)) if k > 1 else float("nan")
    return {
        "name": ep.name,
        "kind": ep.kind,
        "observes": ep.observes,
        "mean_return": float(np.mean(ep.returns)),
        "landing_fraction": float(np.mean(ep.landed)),
        "small_lco_fraction": float(np.mean(ep.landed)),
        "turn_met_fraction": float(np.mean(ep.turn_met)),
        "return_ci95": t_quantile(k) * sd / np.sqrt(k),
        "episodes": k,
        "seeds": [ep.seeds[0], ep.seeds[-1]] if k else [],
        "returns": ep.returns.tolist(),
    }


class PhaseTimedController:
    """The phase-timed rule (:class:`~flutter_gym.controllers.phase_timed.PhaseTimedPullUp`)
    timed on the nominal model; it reads the true panel state to find the phase."""

    kind = "scripted"
    observes = "full_state"

    def __init__(self, cfg: Any, n_peak: float = 2.0) -> None:
        self.full = dataclasses.replace(cfg, observation="full")
        self.rule = PhaseTimedPullUp(self.full, n_peak=n_peak)
        self.M = observation_map(self.full)
        self.name = f"phase_timed(n_peak {n_peak:g})"
        self.venv: Any = None

    def reset(self, venv: Any) -> None:
        self.venv = venv

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        core = self.venv.core
        full = np.concatenate((core.x @ self.M.T, core.obs[:, core.k_state :]), axis=1).astype(np.float32)
        return self.rule.act(full)


class ConstantController:
    """A constant pull-up ``n`` over the maneuver window (open loop)."""

    kind = "scripted"
    observes = "sensors"

    def __init__(self, cfg: Any, n: float) -> None:
        if not cfg.n_min <= n <= cfg.n_max:
            raise InputError(f"ConstantController: n must lie in [{cfg.n_min}, {cfg.n_max}], got {n!r}")
        self.cfg, self.n = cfg, float(n)
        self.name = f"constant(n {n:g})"
        self.b = 0

    def reset(self, venv: Any) -> None:
        self.b = venv.num_envs

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        cfg = self.cfg
        return np.full(self.b, cfg.action_of(self.n))


def reference_controllers(cfg: Any, settings: MPCSettings | None = None) -> list[Any]:
    """The robust MPC (true state), the sensor MPC and the adaptive sensor MPC (deployable),
    and the oracle MPC (true lam and state)."""
    return [robust_mpc(cfg, settings), sensor_mpc(cfg, settings), adaptive_mpc(cfg), oracle_mpc(cfg, settings)]


def note_landings(
    info: dict[str, Any],
    alive: np.ndarray,
    term: Any,
    trunc: Any,
    landed: np.ndarray,
    amplitude: np.ndarray | None = None,
) -> np.ndarray:
    """Write the judge's verdicts (and amplitudes) of the lanes that ended in this step of a
    landing vector env into ``landed`` (``amplitude``); return which lanes ended."""
    if "landed" in info:
        ended = alive & np.asarray(info["_landed"], dtype=bool)
        landed[ended] = np.asarray(info["landed"], dtype=bool)[ended]
        if amplitude is not None:
            amplitude[ended] = np.asarray(info["landing_amplitude"], dtype=float)[ended]
    return np.asarray(term, dtype=bool) | np.asarray(trunc, dtype=bool)


def fly_landing(
    controller: Any, seeds: list[int], env_kwargs: dict[str, Any] | None = None, venv: Any = None
) -> LandingEpisodes:
    """Fly ``controller`` on the landing episodes ``seeds`` (module docstring)."""
    seeds = [int(s) for s in seeds]
    b = len(seeds)
    if venv is None:
        venv = PanelFlutterPullUpLandingVectorEnv(b, **dict(env_kwargs or {}))
    elif venv.num_envs != b:
        raise InputError(f"fly_landing: venv has {venv.num_envs} lanes for {b} seeds")
    t0 = time.perf_counter()
    cfg, core = venv.cfg, venv.core
    obs, info = venv.reset(seed=seeds)
    lam = np.asarray(info["context"]["lam"], dtype=float).copy()
    controller.reset(venv)
    ret = np.zeros(b)
    alive = np.ones(b, dtype=bool)
    terminated = np.zeros(b, dtype=bool)
    progress = np.zeros(b)
    landed = np.zeros(b, dtype=bool)
    amp = np.full(b, np.inf)
    for k in range(cfg.episode_steps):
        act = np.asarray(controller.act(obs, k, k * cfg.control_interval), dtype=np.float32).reshape(b, 1)
        obs, reward, term, trunc, info = venv.step(act)
        ret += np.where(alive, reward, 0.0)
        if k < cfg.maneuver_steps:
            progress = np.where(alive, core.stats[:, ST_PROGRESS], progress)
        terminated |= alive & np.asarray(term, dtype=bool)
        alive &= ~note_landings(info, alive, term, trunc, landed, amp)
    return LandingEpisodes(
        name=controller.name,
        kind=controller.kind,
        observes=controller.observes,
        seeds=seeds,
        returns=ret,
        landed=landed & ~terminated,
        turn_met=(progress >= 1.0) & ~terminated,
        lam=lam,
        amplitude=amp,
        seconds=time.perf_counter() - t0,
    )


def fly_controllers(
    controllers: list[Any], seeds: list[int], env_kwargs: dict[str, Any] | None = None
) -> list[LandingEpisodes]:
    """Every controller on the same episodes ``seeds`` (one vector env, reset per controller)."""
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds), **dict(env_kwargs or {}))
    return [fly_landing(c, seeds, venv=venv) for c in controllers]
