"""Statistics of benchmark rows that cover what varies: episodes and training runs.

A row's scores are a ``(runs, episodes)`` matrix of task returns, episode j being the same
test episode (seed) in every row. Intervals are percentile intervals of a two-way bootstrap:
every replicate draws whole runs with replacement and episodes with replacement, and takes the
statistic over the drawn runs x drawn episodes, so the interval covers the spread over
episodes as well as over training seeds (a one-run row: the episodes alone). Whole runs are
drawn (not a run per episode, as rliable's ``StratifiedBootstrap`` does) because a training
seed shifts a policy on every episode at once. The statistics are rliable's: the mean and the
interquartile mean (``rliable.metrics.aggregate_iqm``, the mean of the middle 50 %).

A comparison of two rows is *paired*: both rows pass through the same bootstrap, so each
replicate draws the same episodes for both and the difference keeps the episodes' common part
out of its spread (:func:`paired_difference`). :func:`unpaired_difference` resamples the rows
independently, for contrast. :func:`verdict` says "beats" only when the paired interval of the
difference excludes zero.

The resamples come from ``numpy.random.default_rng(seed)``: the same seed, the same interval.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import trim_mean

from ..validation import InputError, integer

__all__ = [
    "DEFAULT_REPS",
    "Interval",
    "aggregate",
    "as_scores",
    "interval_estimates",
    "paired_difference",
    "row_statistics",
    "unpaired_difference",
    "verdict",
    "win_fraction",
]

#: Bootstrap replicates of the intervals.
DEFAULT_REPS = 2000
#: The statistics of every interval, in this order.
STATISTICS = ("mean", "iqm")


@dataclass(frozen=True)
class Interval:
    """A point estimate and its bootstrap interval."""

    point: float
    low: float
    high: float

    def to_dict(self) -> dict[str, float]:
        return {"point": self.point, "low": self.low, "high": self.high}

    def excludes_zero(self) -> bool:
        return self.low > 0.0 or self.high < 0.0

    def __str__(self) -> str:
        return f"{self.point:.2f} [{self.low:.2f}, {self.high:.2f}]"


def as_scores(returns: Any, owner: str = "statistics") -> np.ndarray:
    """``returns`` as a finite ``(runs, episodes)`` float array (a 1-D array is one run)."""
    a = np.asarray(returns, dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 2:
        raise InputError(
            f"{owner}: returns must be (episodes,) or (runs, episodes) with at least 2 episodes, "
            f"got shape {np.shape(returns)}"
        )
    if not np.all(np.isfinite(a)):
        raise InputError(f"{owner}: returns must be finite")
    return a


def _stats(x: np.ndarray) -> np.ndarray:
    """Mean and IQM over all entries of each ``(..., runs, episodes)`` matrix: shape (..., 2)."""
    flat = x.reshape(*x.shape[:-2], -1)
    return np.stack([flat.mean(axis=-1), trim_mean(flat, 0.25, axis=-1)], axis=-1)


#: Replicates drawn at once (memory: chunk x runs x episodes per array).
_CHUNK = 250


def _bootstrap(func: Any, arrays: tuple[np.ndarray, ...], reps: int, seed: int) -> np.ndarray:
    """``func(*resampled)`` for ``reps`` replicates, each drawing runs and episodes with
    replacement, the same draws for every array (all of one shape): shape (reps, k)."""
    reps = integer("statistics: reps", reps, minimum=10)
    rng = np.random.default_rng(integer("statistics: seed", seed, minimum=0))
    n_runs, n_eps = arrays[0].shape
    out = []
    for lo in range(0, reps, _CHUNK):
        n = min(_CHUNK, reps - lo)
        runs = rng.integers(0, n_runs, (n, n_runs))[:, :, None]
        eps = rng.integers(0, n_eps, (n, n_eps))[:, None, :]
        out.append(func(*(a[runs, eps] for a in arrays)))
    return np.concatenate(out)


def _intervals(point: np.ndarray, dist: np.ndarray, confidence: float) -> dict[str, Interval]:
    if not 0.0 < confidence < 1.0:
        raise InputError(f"statistics: confidence must lie in (0, 1), got {confidence!r}")
    q = 100.0 * np.array([(1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0])
    lo, hi = np.percentile(dist, q, axis=0)
    return {s: Interval(float(point[i]), float(lo[i]), float(hi[i])) for i, s in enumerate(STATISTICS)}


def interval_estimates(
    returns: Any, reps: int = DEFAULT_REPS, seed: int = 0, confidence: float = 0.95
) -> dict[str, Interval]:
    """Mean and IQM of a row (or of several runs of one algorithm), each with its interval."""
    x = as_scores(returns)
    return _intervals(_stats(x), _bootstrap(_stats, (x,), reps, seed), confidence)


def _paired_arrays(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray]:
    x, y = as_scores(a), as_scores(b)
    if x.shape[1] != y.shape[1]:
        raise InputError(f"statistics: a paired comparison needs the same episodes, got {x.shape[1]} and {y.shape[1]}")
    if x.shape[0] != y.shape[0]:  # a one-run row (scripted, reference) is the same in every run
        if y.shape[0] == 1:
            y = np.repeat(y, x.shape[0], axis=0)
        elif x.shape[0] == 1:
            x = np.repeat(x, y.shape[0], axis=0)
        else:
            raise InputError(
                f"statistics: rows of {x.shape[0]} and {y.shape[0]} runs cannot be paired; "
                "pair a row with a one-run row or with one of as many runs"
            )
    return x, y


def paired_difference(
    a: Any, b: Any, reps: int = DEFAULT_REPS, seed: int = 0, confidence: float = 0.95
) -> dict[str, Interval]:
    """Mean and IQM of row ``a`` minus those of row ``b``, both resampled on the same episodes."""
    x, y = _paired_arrays(a, b)

    def diff(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return _stats(u) - _stats(v)

    return _intervals(diff(x, y), _bootstrap(diff, (x, y), reps, seed), confidence)


def unpaired_difference(
    a: Any, b: Any, reps: int = DEFAULT_REPS, seed: int = 0, confidence: float = 0.95
) -> dict[str, Interval]:
    """As :func:`paired_difference`, but the rows resampled independently (episode sets drawn
    apart): the interval a comparison of two separately run tables would give."""
    x, y = as_scores(a), as_scores(b)
    dx = _bootstrap(_stats, (x,), reps, seed)
    dy = _bootstrap(_stats, (y,), reps, seed + 1)
    return _intervals(_stats(x) - _stats(y), dx - dy, confidence)


def win_fraction(a: Any, b: Any) -> float:
    """Fraction of (run, episode) pairs in which row ``a`` scores more than row ``b`` on the
    same episode (ties count one half)."""
    x, y = _paired_arrays(a, b)
    return float(np.mean((x > y) + 0.5 * (x == y)))


def verdict(diff: Interval) -> str:
    """``"beats"`` / ``"behind"`` when the paired interval of the difference excludes zero,
    else ``"tie"``."""
    if diff.low > 0.0:
        return "beats"
    if diff.high < 0.0:
        return "behind"
    return "tie"


def row_statistics(
    returns: Any, baseline: Any | None = None, reps: int = DEFAULT_REPS, seed: int = 0, confidence: float = 0.95
) -> dict[str, Any]:
    """A row's mean and IQM with intervals, and against ``baseline`` (same episodes) the paired
    differences, the fraction of episodes won and the verdict on the mean (JSON-ready)."""
    est = interval_estimates(returns, reps, seed, confidence)
    out: dict[str, Any] = {k: v.to_dict() for k, v in est.items()}
    out["runs"], out["episodes"] = as_scores(returns).shape
    if baseline is not None:
        d = paired_difference(returns, baseline, reps, seed, confidence)
        out["paired"] = {
            **{k: v.to_dict() for k, v in d.items()},
            "win_fraction": win_fraction(returns, baseline),
            "verdict": verdict(d["mean"]),
            "verdict_iqm": verdict(d["iqm"]),
        }
    return out


def aggregate(rows: list[dict[str, Any]], group: str = "group") -> dict[str, np.ndarray]:
    """The training runs of one algorithm (learned rows with the same ``row[group]``, e.g.
    ``"SAC (sac_randomized_asymmetric)"``) stacked into ``(runs, episodes)`` matrices."""
    out: dict[str, list[list[float]]] = {}
    for r in rows:
        if r.get("kind") == "learned" and r.get(group):
            out.setdefault(str(r[group]), []).append(list(r["returns"]))
    return {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}
