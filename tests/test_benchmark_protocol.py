"""flutter-gym benchmark: a tiny protocol run on local processes and on Dask gives the same
per-episode results; a rerun reuses finished runs; the output follows the documented format."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flutter_gym.evaluation.benchmark_report import load_benchmark, markdown_table, summarize_benchmark
from flutter_gym.protocol import BenchmarkConfig, run_benchmark

TINY = """PanelFlutterPullUp-v0:
  n_envs: 4
  n_timesteps: 512
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  n_steps: 128
  batch_size: 128
  n_epochs: 2
  policy_kwargs: "dict(net_arch=[32, 32])"
"""


def _config(tmp_path, executor):
    hp = tmp_path / "tiny.yml"
    hp.write_text(TINY)
    return BenchmarkConfig(
        task="nominal",
        algo="ppo",
        hyperparams=str(hp),
        seeds=2,
        timesteps=1024,
        out=str(tmp_path / executor),
        executor=executor,
        validation_episodes=4,
        test_episodes=6,
        eval_freq=512,
        references=False,
        reps=100,
    )


@pytest.mark.slow
def test_local_and_dask_give_the_same_episodes_and_a_rerun_trains_nothing(tmp_path):
    pytest.importorskip("distributed")
    local = run_benchmark(_config(tmp_path, "local"), command="test")
    dask = run_benchmark(_config(tmp_path, "dask"), command="test")
    learned = {r["name"]: r for r in local["rows"] if r["kind"] == "learned"}
    assert sorted(learned) == ["ppo_s0", "ppo_s1"]
    for r in dask["rows"]:
        other = next(x for x in local["rows"] if x["name"] == r["name"])
        assert r["returns"] == other["returns"] and r.get("metrics") == other.get("metrics"), r["name"]
        assert r.get("selection", {}).get("picked") == other.get("selection", {}).get("picked")
    # the two seeds are different runs
    assert learned["ppo_s0"]["returns"] != learned["ppo_s1"]["returns"]

    # a rerun reuses every finished run: no training, the same document
    model = tmp_path / "local" / "runs" / "ppo_s0" / "model.zip"
    stamp = model.stat().st_mtime_ns
    again = run_benchmark(_config(tmp_path, "local"), command="test")
    assert model.stat().st_mtime_ns == stamp
    assert [r["returns"] for r in again["rows"]] == [r["returns"] for r in local["rows"]]

    # the documented format, and statistics recomputable from the file alone
    doc = load_benchmark(tmp_path / "local" / "benchmark.json")
    assert doc["env_id"] == "PanelFlutterPullUp-v0" and doc["test_seeds"] == list(range(1_000_000, 1_000_006))
    for r in doc["rows"]:
        assert {"name", "kind", "observes", "algo", "seed", "returns"} <= set(r)
        assert len(r["returns"]) == 6 and r["kind"] in ("scripted", "learned", "reference")
    assert learned["ppo_s0"]["selection"]["split"] == "validation"
    assert {r["algo"] for r in doc["rows"] if r["kind"] == "learned"} == {"PPO"}
    stats = summarize_benchmark(doc, reps=100)
    assert list(stats["algorithms"]) == ["PPO (tiny)"] and stats["algorithms"]["PPO (tiny)"]["runs"] == 2
    assert stats == json.loads(json.dumps(doc["statistics"]))
    assert np.isclose(stats["rows"]["ppo_s0"]["mean"]["point"], np.mean(learned["ppo_s0"]["returns"]))
    assert "ppo_s1" in markdown_table(doc)
    assert (tmp_path / "local" / "performance_profile.png").stat().st_size > 10_000


def test_bad_arguments_name_the_value(tmp_path):
    with pytest.raises(ValueError, match="executor"):
        run_benchmark(BenchmarkConfig(task="nominal", algo="ppo", executor="slurm", out=str(tmp_path)))
    with pytest.raises(ValueError, match="--test-episodes: 31 episodes exceed the split's 30"):
        run_benchmark(BenchmarkConfig(task="nominal", algo="ppo", test_episodes=31, out=str(tmp_path)))
    with pytest.raises(ValueError, match="no fixed splits"):
        run_benchmark(BenchmarkConfig(task="PanelFlutterPullUp-v9", algo="ppo", out=str(tmp_path)))
    with pytest.raises(ValueError, match="trains on PanelFlutterPullUp-v0, not on --task randomized"):
        run_benchmark(BenchmarkConfig(task="randomized", algo="ppo", hyperparams="ppo", out=str(tmp_path)))
    with pytest.raises(ValueError, match="needs --executor dask"):
        run_benchmark(BenchmarkConfig(task="nominal", algo="ppo", scheduler="tcp://x:8786", out=str(tmp_path)))


def test_the_command_reports_bad_input(tmp_path, capsys):
    from flutter_gym.cli import main

    assert (
        main(["benchmark", "--task", "nominal", "--algo", "ppo", "--test-episodes", "31", "--out", str(tmp_path)]) == 2
    )
    assert "31 episodes exceed the split's 30" in capsys.readouterr().err
    assert main(["benchmark", "--task", "randomized", "--shipped", "nope", "--out", str(tmp_path)]) == 2
    assert "no such policy" in capsys.readouterr().err


def test_records_name_run_directories_relative_to_the_working_directory(tmp_path, monkeypatch):
    from flutter_gym.protocol import _shown

    monkeypatch.chdir(tmp_path)
    inside = tmp_path / "out" / "runs" / "ppo_s0"
    assert _shown(inside) == "out/runs/ppo_s0"
    outside = tmp_path.parent / "elsewhere"
    assert _shown(outside) == str(outside)
