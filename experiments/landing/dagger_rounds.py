"""The round bookkeeping of the landing study's DAgger scripts (``coaching.py``,
``plan_value.py``): a run directory's ``state.json`` (the config, one record per finished
round, the best round by validation landing), read on a rerun to resume and rewritten
atomically after every round."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any


def open_run(out: Path, config: dict[str, Any]) -> dict[str, Any]:
    """The run's state: ``out/state.json`` when it exists (resume), else a new one."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "state.json"
    if path.exists():
        return json.loads(path.read_text())
    return {"config": config, "rounds": [], "best_round": None}


def finish_round(out: Path, state: dict[str, Any], rec: dict[str, Any], save_best: Callable[[], None]) -> None:
    """Record round ``rec`` (with its ``validation_landed``); ``save_best()`` when it is the
    best so far; write the state atomically and print the record."""
    best = state["best_round"]
    if best is None or rec["validation_landed"] > state["rounds"][best]["validation_landed"]:
        save_best()
        state["best_round"] = rec["round"]
    state["rounds"].append(rec)
    path = out / "state.json"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=1))
    os.replace(tmp, path)
    print(json.dumps(rec), flush=True)
