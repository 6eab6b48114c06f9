"""Every registered flutter_gym task is pinned: its defaults (registered kwargs, config,
context box, reward weights, spaces) equal the committed golden file, so changing a task
fails here until its version is bumped (register ``...-v{n+1}``, keep or refuse the old id,
add a Version History line) and the golden file is regenerated:

    PYTHONPATH=. python tests/test_task_versions.py --update
"""

from __future__ import annotations

import dataclasses
import json
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the tasks)

GOLDEN = Path(__file__).parent / "data" / "task_versions.json"


def flutter_gym_tasks() -> list[str]:
    """Every registered env id whose entry point is flutter_gym's."""
    return sorted(
        k
        for k, spec in gym.registry.items()
        if str(spec.entry_point or spec.vector_entry_point).startswith("flutter_gym.")
    )


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer, bool, int, str)) or value is None:
        return value.item() if isinstance(value, np.generic) else value
    return repr(value)


def _space(space: gym.Space) -> dict[str, Any]:
    out: dict[str, Any] = {"type": type(space).__name__, "shape": list(space.shape or ()), "dtype": str(space.dtype)}
    if isinstance(space, gym.spaces.Box):
        out["low"], out["high"] = _plain(space.low), _plain(space.high)
    elif isinstance(space, gym.spaces.Discrete):
        out["n"] = int(space.n)
    return out


def task_definition(env_id: str) -> dict[str, Any]:
    """What defines a task: its registered kwargs, every dataclass its env holds (config with
    the reward weights and windows, panel params, context box, noise) and its spaces."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium: "-v0 is out of date"
        env = gym.make(env_id)
    try:
        u = env.unwrapped
        held = {
            k: _plain(v)
            for k, v in sorted(vars(u).items())
            if dataclasses.is_dataclass(v) and not isinstance(v, type) and not k.startswith("_") and k != "spec"
        }
        return {
            "registered_kwargs": _plain(gym.spec(env_id).kwargs),
            "env_class": type(u).__qualname__,
            **held,
            "observation_space": _space(env.observation_space),
            "action_space": _space(env.action_space),
        }
    finally:
        env.close()


def _diff(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{path}.{k}" if path else k)
        return out
    return [] if a == b else [f"{path}: {a!r} -> {b!r}"[:200]]


def test_every_task_is_in_the_golden_file():
    golden = json.loads(GOLDEN.read_text())
    tasks = flutter_gym_tasks()
    assert "PanelFlutterPullUp-v0" in tasks and "PanelFlutterPullUpRandomized-v1" in tasks
    missing = sorted(set(tasks) - set(golden["tasks"]))
    assert not missing, (
        f"tasks {missing} are not pinned: add them with `PYTHONPATH=. python tests/test_task_versions.py --update`"
    )
    gone = sorted(set(golden["tasks"]) - set(tasks))
    assert not gone, f"pinned tasks {gone} are no longer registered: keep them or refuse naming the successor"


@pytest.mark.parametrize("env_id", flutter_gym_tasks())
def test_task_definition_is_unchanged(env_id):
    golden = json.loads(GOLDEN.read_text())["tasks"]
    if env_id not in golden:
        pytest.fail(f"{env_id} is not pinned (test_every_task_is_in_the_golden_file)")
    changed = _diff(golden[env_id], json.loads(json.dumps(task_definition(env_id))))
    assert not changed, (
        f"{env_id} changed without a version bump: {changed[:5]}; register a new version of "
        "the task (and a Version History line), then regenerate the golden file"
    )


def test_versions_of_the_randomized_task_differ_in_their_box_only():
    v0 = task_definition("PanelFlutterPullUpRandomized-v0")
    v1 = task_definition("PanelFlutterPullUpRandomized-v1")
    assert v0["task"]["box"] == {"lam": [140.0, 230.0], "rx_over_pi2": [-4.5, -1.5], "pressure": [0.0, 10.0]}
    assert v1["task"]["box"] == {"lam": [150.0, 230.0], "rx_over_pi2": [-4.2, -1.5], "pressure": [0.0, 25.0]}
    changed = {line.split(":")[0] for line in _diff(v0, v1)}
    assert changed == {
        "registered_kwargs.lam_range",
        "registered_kwargs.pressure_range",
        "registered_kwargs.rx_over_pi2_range",
        "task.box.lam",
        "task.box.pressure",
        "task.box.rx_over_pi2",
    }


def test_every_task_docstring_has_a_version_history():
    for env_id in flutter_gym_tasks():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            env = gym.make(env_id)
        cls = type(env.unwrapped)
        env.close()
        mod = sys.modules[cls.__module__]
        assert "Version History" in (cls.__doc__ or "") + (mod.__doc__ or ""), f"{env_id}: no Version History"


if __name__ == "__main__" and "--update" in sys.argv:
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    data = {
        "about": "task definitions pinned by tests/test_task_versions.py; regenerate only with a version bump",
        "flutter_gym_version": flutter_gym.__version__,
        "tasks": {t: task_definition(t) for t in flutter_gym_tasks()},
    }
    GOLDEN.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN} ({len(data['tasks'])} tasks)")
