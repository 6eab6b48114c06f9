"""flutter_gym.paths: the shipped data is found through the package, an installed package is
never the default output, and no other module locates files from ``__file__``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from flutter_gym import paths


def test_shipped_data_is_inside_the_package():
    pkg = paths.package_dir()
    manifest = json.loads((paths.policies_dir() / "manifest.json").read_text())
    assert len(manifest) >= 1
    for e in manifest:
        assert (paths.policies_dir() / e["file"]).is_file()
        if e["vecnormalize"]:
            assert (paths.policies_dir() / e["vecnormalize"]).is_file()
    best = json.loads(paths.scripted_best_file().read_text())
    assert len(best) >= 3
    for algo in ("ppo", "sac", "td3"):
        assert paths.hyperparams_file(algo).is_relative_to(pkg)
    with pytest.raises(ValueError, match="no shipped file 'nope'.*'ppo'"):
        paths.hyperparams_file("nope")


def test_package_data_globs_cover_every_data_file():
    """pyproject's package-data patterns match every committed file under flutter_gym/data."""
    root = paths.source_checkout()
    if root is None:
        pytest.skip("not a source checkout")
    text = (root / "pyproject.toml").read_text()
    globs = re.search(r"^flutter_gym = \[(.*)\]$", text, re.M).group(1)
    patterns = [g.strip().strip('"') for g in globs.split(",")]
    pkg = paths.package_dir()
    covered = {p for pat in patterns for p in pkg.glob(pat) if p.is_file()}
    data = {p for p in paths.data_dir().rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert data and data <= covered
    assert pkg / "py.typed" in covered


def test_default_outputs_are_relative_to_the_working_directory():
    for d in (paths.RUNS_DIR, paths.OUT_DIR, paths.PAPER_OUT_DIR):
        assert not d.is_absolute()
    assert paths.PAPER_OUT_DIR.parts[0] == paths.OUT_DIR.name


def test_installed_package_is_never_a_default_output(monkeypatch, tmp_path):
    site = tmp_path / "lib" / "python3.11" / "site-packages" / "flutter_gym"
    (site / "data" / "policies").mkdir(parents=True)
    (site.parent / "pyproject.toml").write_text("")  # even with a stray pyproject beside it
    monkeypatch.setattr(paths, "package_dir", lambda: site)
    assert paths.is_installed()
    assert paths.source_checkout() is None
    with pytest.raises(ValueError, match="--ship-dir"):
        paths.default_ship_dir()
    with pytest.raises(ValueError, match="--update-report"):
        paths.paper_report_dir()


def test_source_checkout_defaults(monkeypatch, tmp_path):
    pkg = tmp_path / "clone" / "flutter_gym"
    (pkg / "data" / "policies").mkdir(parents=True)
    (pkg.parent / "pyproject.toml").write_text("")
    monkeypatch.setattr(paths, "package_dir", lambda: pkg)
    assert paths.source_checkout() == pkg.parent
    assert paths.default_ship_dir() == pkg / "data" / "policies"
    assert paths.paper_report_dir() == pkg.parent / "docs" / "paper"


def test_no_other_module_locates_files_from_its_own_location():
    pkg = paths.package_dir()
    offenders = []
    for py in pkg.rglob("*.py"):
        if py.name == "paths.py" and py.parent == pkg:
            continue
        text = py.read_text()
        if re.search(r"__file__|parents\[\d\]|[\"']agents[\"/]", text):
            offenders.append(str(py.relative_to(pkg)))
    assert offenders == []


def test_train_refuses_to_ship_into_an_installed_package_before_training(monkeypatch, tmp_path):
    from flutter_gym.training import train as train_mod

    pytest.importorskip("stable_baselines3")
    monkeypatch.setattr(paths, "source_checkout", lambda: None)
    monkeypatch.setattr(train_mod, "load_hyperparams", lambda *a, **k: pytest.fail("trained before refusing"))
    with pytest.raises(ValueError, match="--ship-dir"):
        train_mod.train("ppo", ship="mine", out=tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_ship_policy_writes_where_it_is_told(tmp_path):
    from flutter_gym.training.train import ship_policy

    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_bytes(b"zip")
    record = {
        "algo": "PPO",
        "env_id": "PanelFlutterPullUp-v0",
        "env_kwargs": {},
        "train_command": "x",
        "seed": 0,
        "timesteps": 1,
        "wall_seconds": 1.0,
    }
    dest = tmp_path / "mine"
    assert ship_policy(run, "p", record, dest) == dest / "p.zip"
    assert json.loads((dest / "manifest.json").read_text())[0]["file"] == "p.zip"
    assert Path(dest / "p.zip").read_bytes() == b"zip"
