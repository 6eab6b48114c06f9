"""CLI conventions: ``flutter-gym --version``, and ``--json`` prints exactly one JSON document
on stdout (progress, logs and tables on stderr), errors included."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import flutter_gym
from flutter_gym import paths
from flutter_gym.cli import build_parser, main


def _one_document(text: str) -> dict:
    """``text`` parsed as a single JSON document (json.loads refuses anything after it)."""
    return json.loads(text)


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"flutter-gym {flutter_gym.__version__}"


def test_every_command_has_json():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, parser in sub.choices.items():
        if name == "sweep":  # sweep KIND: every kind has it
            for sname, sparser in next(a for a in parser._actions if a.dest == "sweep").choices.items():
                assert any("--json" in a.option_strings for a in sparser._actions), sname
        else:
            assert any("--json" in a.option_strings for a in parser._actions), name


def test_json_error_is_still_one_document(capsys):
    assert main(["simulate", "--lam", "-3", "--json"]) == 2
    out = capsys.readouterr()
    assert _one_document(out.out) == {"error": "PanelParams.lam must be >= 0, got -3.0"}
    assert "lam must be >= 0" in out.err
    assert main(["simulate", "--tail", "0", "--json"]) == 2
    assert "--tail must be in (0, 1]" in _one_document(capsys.readouterr().out)["error"]


def test_sweep_json_is_one_document(capsys):
    assert (
        main(
            [
                "sweep",
                "bifurcation",
                "--lam-min",
                "300",
                "--lam-max",
                "310",
                "--lam-num",
                "2",
                "--t-transient",
                "1",
                "--t-measure",
                "1",
                "--json",
            ]
        )
        == 0
    )
    doc = _one_document(capsys.readouterr().out)
    assert isinstance(doc, dict) and doc


def test_bench_json_keeps_the_tables_off_stdout(monkeypatch, capsys):
    import flutter_gym.benchmarks.bench as bench

    def fake(argv):
        print("[core] table", argv)
        print("bench done")
        return 0

    monkeypatch.setattr(bench, "main", fake)
    assert main(["bench", "--quick", "--only", "core", "--json"]) == 0
    out = capsys.readouterr()
    doc = _one_document(out.out)
    assert doc["output"] == ["[core] table ['--quick', '--only', 'core']", "bench done"]
    assert doc["returncode"] == 0 and doc["sections"] == ["core"] and doc["quick"] is True
    assert "[core] table" in out.err


def test_bench_runs_without_a_checkout(monkeypatch, capsys):
    import flutter_gym.benchmarks.bench as bench

    monkeypatch.setattr(paths, "source_checkout", lambda: None)
    monkeypatch.setattr(bench, "main", lambda argv: print("ran", argv) or 0)
    assert main(["bench", "--only", "env"]) == 0
    assert "ran ['--only', 'env']" in capsys.readouterr().out


@pytest.mark.slow
def test_train_json_is_one_document_with_the_progress_bar_on_stderr(tmp_path):
    pytest.importorskip("stable_baselines3")
    cmd = [
        sys.executable,
        "-m",
        "flutter_gym.cli",
        "train",
        "--algo",
        "ppo",
        "--timesteps",
        "64",
        "--n-envs",
        "2",
        "--eval-freq",
        "1000000",
        "--eval-episodes",
        "1",
        "--checkpoint-freq",
        "1000000",
        "--out",
        str(tmp_path / "run"),
        "--json",
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    doc = _one_document(run.stdout)
    assert doc["seed"] == 0 and doc["timesteps"] >= 64 and doc["out"] == str(tmp_path / "run")
    assert "flutter-gym train: algo=ppo" in run.stderr and "flutter-gym train: done" in run.stderr
