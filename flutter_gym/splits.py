"""Fixed seed splits of every task: train, validation and test episodes.

Episode ``i`` of a split is the env reset with seed ``split.start + i``: the same flight
condition, start state and sensor noise for every policy that flies it. The three splits of a
task are disjoint, and the same for every algorithm and every run:

- **train** ``[0, 50 000)``: the training lanes of ``flutter-gym train`` (``seed + i``, below
  ``GRID_SEED_BASE``) and the scripted grid searches (``GRID_SEED_BASE`` upwards, inside the
  train split);
- **validation** ``[50 000, 50 000 + size)``: ``train``'s EvalCallback (its best model) and the
  model selection of ``flutter-gym benchmark``; nothing is selected on any other split;
- **test**: what ``flutter-gym evaluate`` and ``flutter-gym benchmark`` report. Every task
  whose episodes differ in their flight condition has at least 1024 test episodes.

``train`` refuses a seed whose lanes reach a test split (:func:`check_training_seeds`).

| task | train | validation | test |
|---|---|---|---|
| ``PanelFlutterPullUp-v0`` | 0 .. 49 999 | 50 000 .. 50 031 | 1 000 000 .. 1 000 029 |
| ``PanelFlutterPullUpRandomized-v0`` | 0 .. 49 999 | 50 000 .. 50 255 | 3 000 000 .. 3 001 023 |
| ``PanelFlutterPullUpRandomized-v1`` | 0 .. 49 999 | 50 000 .. 50 255 | 3 000 000 .. 3 001 023 |
| ``PanelFlutterPullUpLanding-v0`` | 0 .. 49 999 | 50 000 .. 50 255 | 3 000 000 .. 3 000 255 |

The nominal task's episodes differ only in their random start state (one flight condition);
its 30 test episodes are the held-out episodes its published tables use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .paths import EVAL_SEED_BASE, GRID_SEED_BASE, HELDOUT_SEED_BASE
from .validation import InputError, integer

__all__ = ["SPLITS", "SeedRange", "Splits", "check_training_seeds", "grid_seeds", "split_of"]


@dataclass(frozen=True)
class SeedRange:
    """The seeds ``start .. stop - 1`` (episode i of the range is seed ``start + i``)."""

    start: int
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start

    def __contains__(self, seed: object) -> bool:
        return isinstance(seed, int) and self.start <= seed < self.stop

    def seeds(self, n: int | None = None, owner: str = "splits") -> list[int]:
        """The first ``n`` seeds of the range (all of them by default); ValueError beyond its size."""
        n = self.size if n is None else integer(f"{owner}: episodes", n, minimum=1)
        if n > self.size:
            raise InputError(
                f"{owner}: {n} episodes exceed the split's {self.size} (seeds {self.start}..{self.stop - 1})"
            )
        return list(range(self.start, self.start + n))

    def overlaps(self, start: int, n: int) -> bool:
        """Whether ``[start, start + n)`` touches this range."""
        return start < self.stop and start + n > self.start

    def __str__(self) -> str:
        return f"{self.start}..{self.stop - 1}"


@dataclass(frozen=True)
class Splits:
    """The train / validation / test seeds of one task; ``grid`` (inside train) is where the
    scripted grid searches draw their episodes."""

    env_id: str
    train: SeedRange
    validation: SeedRange
    test: SeedRange
    grid: SeedRange

    def to_dict(self) -> dict[str, Any]:
        return {
            "env_id": self.env_id,
            **{k: [getattr(self, k).start, getattr(self, k).stop - 1] for k in ("train", "validation", "test", "grid")},
        }


_TRAIN = SeedRange(0, EVAL_SEED_BASE)
_GRID = SeedRange(GRID_SEED_BASE, GRID_SEED_BASE + 10_000)
#: First seed of the test split of every task with randomized flight conditions.
RANDOMIZED_TEST_BASE = 3_000_000


def _splits(env_id: str, validation: int, test_start: int, test: int) -> Splits:
    return Splits(
        env_id,
        _TRAIN,
        SeedRange(EVAL_SEED_BASE, EVAL_SEED_BASE + validation),
        SeedRange(test_start, test_start + test),
        _GRID,
    )


#: The splits of every task, by env id.
SPLITS: dict[str, Splits] = {
    s.env_id: s
    for s in (
        _splits("PanelFlutterPullUp-v0", 32, HELDOUT_SEED_BASE, 30),
        _splits("PanelFlutterPullUpRandomized-v0", 256, RANDOMIZED_TEST_BASE, 1024),
        _splits("PanelFlutterPullUpRandomized-v1", 256, RANDOMIZED_TEST_BASE, 1024),
        _splits("PanelFlutterPullUpLanding-v0", 256, RANDOMIZED_TEST_BASE, 256),
    )
}


def split_of(env_id: str) -> Splits:
    """The splits of ``env_id``; ValueError naming the tasks that have splits."""
    try:
        return SPLITS[env_id]
    except KeyError:
        raise InputError(f"splits: no fixed splits for {env_id!r}; tasks with splits: {sorted(SPLITS)}") from None


def grid_seeds(env_id: str, n: int, start: int | None = None, owner: str = "grid search") -> list[int]:
    """Seeds ``start .. start + n - 1`` of a scripted grid search (default: from the grid
    range of ``env_id``); ValueError unless they all lie in its train split."""
    sp = split_of(env_id)
    n = integer(f"{owner}: n_seeds", n, minimum=1)
    first = sp.grid.start if start is None else integer(f"{owner}: seed", start, minimum=0)
    if not (first in sp.train and first + n - 1 in sp.train):
        raise InputError(
            f"{owner}: seeds {first}..{first + n - 1} leave the train split of {env_id} ({sp.train}); "
            f"a grid search selects on training episodes only"
        )
    return list(range(first, first + n))


def check_training_seeds(env_id: str, seed: int, n_lanes: int, owner: str = "train") -> None:
    """Refuse training lanes ``seed .. seed + n_lanes - 1`` outside the train split of
    ``env_id`` (a test or validation seed is named in the error)."""
    sp = split_of(env_id)
    for name in ("test", "validation"):
        rng: SeedRange = getattr(sp, name)
        if rng.overlaps(seed, n_lanes):
            bad = max(seed, rng.start)
            raise InputError(
                f"{owner}: seed {bad} lies in the {name} split of {env_id} (seeds {rng}); training "
                f"lanes seed .. seed + n_envs - 1 must lie in the train split ({sp.train})"
            )
    if seed + n_lanes > sp.grid.start:
        raise InputError(
            f"{owner}: seed + n_envs = {seed + n_lanes} must stay at most {sp.grid.start}: the training "
            f"lanes use seeds below the grid search's ({sp.grid}), inside the train split ({sp.train})"
        )
