"""``flutter-gym evaluate --task landing --policy ...``: a named policy of the landing task gets
its row; a named policy of another task, or a bare zip that names no task, is left out with a
note that says which and why (never silently)."""

from __future__ import annotations

import argparse
import json
import shutil

import pytest

from flutter_gym.cli.evaluate import _landing_policies
from flutter_gym.envs.registration import LANDING_ENV_ID
from flutter_gym.paths import policies_dir

pytest.importorskip("stable_baselines3")


def _args(*policy: str) -> argparse.Namespace:
    return argparse.Namespace(no_shipped=True, policy_dir=None, policy=list(policy))


def test_named_policies_of_other_tasks_are_left_out_with_a_note(tmp_path, capsys):
    src = policies_dir()
    zp, pkl = src / "ppo_pullup.zip", src / "ppo_pullup_vecnormalize.pkl"
    landing, nominal = tmp_path / "landing_run", tmp_path / "nominal_run"
    for run, env_id in ((landing, LANDING_ENV_ID), (nominal, "PanelFlutterPullUp-v0")):
        run.mkdir()
        shutil.copy(zp, run / "best_model.zip")
        (run / "run.json").write_text(json.dumps({"algo": "PPO", "env_id": env_id, "env_kwargs": {}, "seed": 0}))
    bare = tmp_path / "bare.zip"
    shutil.copy(zp, bare)
    kept = _landing_policies(
        _args(f"{landing / 'best_model.zip'}:{pkl}", f"{nominal / 'best_model.zip'}:{pkl}", f"{bare}:{pkl}")
    )
    assert [p.name for p in kept] == ["landing_run"]
    err = capsys.readouterr().err
    assert "nominal_run is a PanelFlutterPullUp-v0 policy; left out" in err
    assert "bare is a zip outside a flutter-gym train run (no run.json); left out" in err


def test_the_shipped_landing_policies_stay_and_no_note_is_printed(capsys):
    kept = _landing_policies(argparse.Namespace(no_shipped=False, policy_dir=None, policy=[]))
    assert kept and all(p.entry["env_id"] == LANDING_ENV_ID for p in kept)
    assert capsys.readouterr().err == ""
