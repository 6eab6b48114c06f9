"""What a row of a table is and what it sees: ``kind`` and ``observes``.

``kind``:

- ``scripted``: a fixed profile, or a rule on the task's own observation;
- ``learned``: a trained policy on the task's own observation;
- ``reference``: it uses something a policy of the task cannot have (the true panel state on a
  sensor task, the hidden flight condition). Not a baseline: a bound.

``observes``: ``sensors`` (the noisy sensors, or less: an open-loop profile sees only the
clock), ``full_state`` (the true modal state), ``full_state+context`` (and the hidden flight
condition); ``sensors+context`` for a policy whose actor reads an appended context.

Each controller declares its own ``kind`` and ``observes``; :func:`row_kind` makes a row a
reference when the controller observes more than the task it flies gives.
"""

from __future__ import annotations

from typing import Any

from ..validation import InputError

__all__ = ["KINDS", "OBSERVES", "observes_of_kwargs", "row_kind", "task_observes"]

KINDS = ("scripted", "learned", "reference")
OBSERVES = ("sensors", "full_state", "full_state+context", "sensors+context")


def _parts(observes: str) -> tuple[int, bool]:
    if observes not in OBSERVES:
        raise InputError(f"labels: observes must be one of {OBSERVES}, got {observes!r}")
    return (1 if observes.startswith("full_state") else 0), observes.endswith("+context")


def observes_of_kwargs(observation: str, context_in_obs: bool = False) -> str:
    """``observes`` of an env built with ``observation=`` (``"full"`` | ``"sensors"``) and
    ``context_in_obs=``."""
    base = "full_state" if observation == "full" else "sensors"
    return base + ("+context" if context_in_obs else "")


def task_observes(cfg: Any) -> str:
    """What a task's own observation is (the context is hidden: it is never the task's)."""
    return observes_of_kwargs(cfg.observation)


def row_kind(kind: str, observes: str, task: str) -> str:
    """``kind``, or ``"reference"`` when ``observes`` holds more than the task's observation ``task``."""
    if kind not in KINDS:
        raise InputError(f"labels: kind must be one of {KINDS}, got {kind!r}")
    (s, c), (ts, tc) = _parts(observes), _parts(task)
    return "reference" if s > ts or (c and not tc) else kind
