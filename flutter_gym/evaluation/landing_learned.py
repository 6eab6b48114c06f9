"""Learned policies on the landing task: flown on the same episodes as the references, their
landing fraction per bin of ``delta = lam / 150 - 1``, paired differences and robustness.

:class:`LearnedLandingController` flies an SB3 policy (:class:`~flutter_gym.evaluation.learned.
LearnedPolicy`, with its frame stack and observation statistics) in
:func:`~flutter_gym.evaluation.landing_references.fly_landing`; :class:`StackController` flies
any ``stack -> actions`` function on a frame stack of the sensors (a student in training).
:func:`paired_difference` is the bootstrap CI of a paired difference of per-episode outcomes;
:func:`landing_robustness` gives the rows ``{policy, param, scale, landing_fraction,
turn_met_fraction, mean_return}`` of a controller against ``delta`` (every episode flies
``lam = LAM_NOMINAL (1 + delta)`` while the env's nominal model, what a nominal-model planner
plans on, stays at ``LAM_NOMINAL``) and against the sensor noise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy import stats

from ..controllers.residual import ResidualCommand, ResidualSpec
from ..envs.landing import PanelFlutterPullUpLandingVectorEnv
from ..validation import InputError, integer
from .landing_references import LandingEpisodes, fly_landing
from .learned import LearnedPolicy

__all__ = [
    "DELTAS",
    "DELTA_BINS",
    "LAM_NOMINAL",
    "NOISES",
    "FrameStack",
    "LearnedLandingController",
    "StackController",
    "bin_fractions",
    "fly_student",
    "landing_robustness",
    "paired_difference",
]

#: The nominal lam of the landing task (the centre of its default box).
LAM_NOMINAL = 150.0
#: Edges of the 0.5 % bins of delta over the default +-2 %.
DELTA_BINS = tuple(np.round(np.arange(-0.02, 0.02 + 1e-9, 0.005), 4))
#: Robustness grid: delta out to +-4 % (beyond the default box) and sensor noise 0 .. 0.1.
DELTAS = (-0.04, -0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03, 0.04)
NOISES = (0.0, 0.01, 0.02, 0.05, 0.1)


class FrameStack:
    """The last ``frames`` observations side by side, newest last, zeros before the first (as
    SB3's ``VecFrameStack`` and :class:`~flutter_gym.evaluation.learned.PolicyActions`)."""

    def __init__(self, num: int, dim: int, frames: int) -> None:
        self.frames, self.dim = integer("FrameStack: frames", frames, minimum=1), dim
        self.buf = np.zeros((num, dim * frames), dtype=np.float32)

    def push(self, obs: np.ndarray) -> np.ndarray:
        d = self.dim
        self.buf[:, :-d] = self.buf[:, d:]
        self.buf[:, -d:] = obs
        return self.buf


class LearnedLandingController:
    """An SB3 policy flown as it was trained (observation statistics, frame stack, recurrent
    state, decision rate, and the rule under a residual policy: entry ``"residual"``,
    :mod:`~flutter_gym.controllers.residual`), from the sensors."""

    kind = "learned"
    observes = "sensors"

    def __init__(self, pol: LearnedPolicy, name: str | None = None) -> None:
        self.pol = pol
        self.name = name or pol.name
        self._fn = pol.action_fn()
        spec = pol.entry.get("residual")
        self._spec = None if spec is None else ResidualSpec.parse(spec)
        self._residual: ResidualCommand | None = None

    def reset(self, venv: Any) -> None:
        self._fn = self.pol.action_fn()
        if self._spec is not None:
            self._residual = ResidualCommand(venv.cfg, self._spec)
            self._residual.lanes(venv.num_envs)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        a = self._fn(obs, k, tau)
        if self._residual is not None:  # the policy's action is a correction to its rule
            return self._residual.actions(obs, a)
        return a


class StackController:
    """``fn(stack) -> actions`` on the last ``frames`` observations (zeros before the first,
    newest last, as SB3's ``VecFrameStack``)."""

    kind = "learned"
    observes = "sensors"

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray], frames: int, name: str = "student") -> None:

        self.fn, self.frames, self.name = fn, frames, name
        self._stack_cls = FrameStack
        self._stack: Any = None

    def reset(self, venv: Any) -> None:
        self._stack = self._stack_cls(venv.num_envs, venv.single_observation_space.shape[0], self.frames)

    def act(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        return self.fn(self._stack.push(obs))


def fly_student(
    fn: Callable[[np.ndarray], np.ndarray], frames: int, seeds: list[int], env_kwargs: dict[str, Any] | None = None
) -> LandingEpisodes:
    """A ``stack -> actions`` student on the landing episodes ``seeds``."""
    return fly_landing(StackController(fn, frames), seeds, env_kwargs)


def bin_fractions(lam: np.ndarray, landed: np.ndarray, edges: Sequence[float] = DELTA_BINS) -> list[dict[str, Any]]:
    """Landing fraction in each bin ``[lo, hi)`` of delta (the last bin closed)."""
    delta = np.asarray(lam, dtype=float) / LAM_NOMINAL - 1.0
    out = []
    for j, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = j == len(edges) - 2
        m = (delta >= lo - 1e-12) & ((delta <= hi + 1e-12) if last else (delta < hi - 1e-12))
        out.append(
            {
                "lo": float(lo),
                "hi": float(hi),
                "episodes": int(m.sum()),
                "landing_fraction": float(np.mean(landed[m])) if m.any() else None,
            }
        )
    return out


def paired_difference(a: np.ndarray, b: np.ndarray, reps: int = 10_000, seed: int = 0) -> dict[str, float]:
    """Mean of ``a - b`` over paired episodes with its 95 % bootstrap CI (BCa over episodes,
    :func:`scipy.stats.bootstrap`; a constant difference has a zero-width CI)."""

    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if d.ndim != 1 or d.size < 2:
        raise InputError(f"paired_difference: needs two equal-length 1-D arrays of >= 2 episodes, got {d.shape}")
    mean = float(d.mean())
    if np.all(d == d[0]):
        return {"mean": mean, "low": mean, "high": mean, "episodes": int(d.size)}
    res = stats.bootstrap(
        (d,), np.mean, n_resamples=reps, confidence_level=0.95, method="BCa", random_state=np.random.default_rng(seed)
    )
    ci = res.confidence_interval
    return {"mean": mean, "low": float(ci.low), "high": float(ci.high), "episodes": int(d.size)}


def landing_robustness(
    make: Callable[[Any], Any],
    name: str,
    seeds: list[int],
    env_kwargs: dict[str, Any] | None = None,
    deltas: Sequence[float] = DELTAS,
    noises: Sequence[float] = NOISES,
    done: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Rows of controller ``make(cfg)`` against delta and sensor noise on episodes ``seeds``
    (each point the same seeds); ``done(row)`` is called after every point (to save as it goes).
    A controller that does not read the sensors (``observes`` without "sensors") gets no noise
    rows: the sensor noise does not reach it."""

    rows = []
    # the planning models stay nominal: the env's ``cfg.params`` is the centre of its lam box,
    # so a point keeps the box at the nominal lam and flies lam_scale = 1 + delta
    points: list[tuple[str, float, dict[str, Any]]] = [
        ("delta", float(d), {"lam_range": (LAM_NOMINAL, LAM_NOMINAL), "lam_scale": 1.0 + float(d)}) for d in deltas
    ]
    if noises:
        probe = make(PanelFlutterPullUpLandingVectorEnv(1, **dict(env_kwargs or {})).cfg)
        if "sensors" in str(getattr(probe, "observes", "sensors")):
            points += [("noise", float(s), {"sensor_noise": float(s)}) for s in noises]
    for param, scale, extra in points:
        kw = {**dict(env_kwargs or {}), **extra}
        venv = PanelFlutterPullUpLandingVectorEnv(len(seeds), **kw)
        ep = fly_landing(make(venv.cfg), seeds, venv=venv)
        row = {
            "policy": name,
            "param": param,
            "scale": scale,
            "landing_fraction": float(np.mean(ep.landed)),
            "turn_met_fraction": float(np.mean(ep.turn_met)),
            "mean_return": float(np.mean(ep.returns)),
            "episodes": len(seeds),
        }
        rows.append(row)
        if done is not None:
            done(row)
    return rows
