"""Smaller defects: CLI inputs and output, API validation, the attractor cache's memory and
the manifest's paths and algorithm names."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

import flutter_gym as fg
from flutter_gym.analysis import lyapunov_exponent
from flutter_gym.cli import main
from flutter_gym.envs.core import attractor_samples


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"invalid JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def test_simulate_dt_zero_is_a_clear_error(capsys):
    assert main(["simulate", "--dt", "0", "--t-end", "1"]) == 2
    assert "--dt must be a finite number > 0, got 0.0" in capsys.readouterr().err
    assert main(["simulate", "--dt", "nan", "--t-end", "1"]) == 2


def test_simulate_json_of_a_diverged_run_is_valid_json(capsys):
    rc = main(["simulate", "--pressure", "3e6", "--t-end", "1", "--json"])
    assert rc == 1
    summary = _strict_json(capsys.readouterr().out)
    assert summary["diverged"] is True
    assert None in summary["final_state"] or summary["w_max"] is None


def test_sweep_plot_into_a_missing_directory(tmp_path, capsys):
    plot = tmp_path / "new" / "deeper" / "bif.png"
    out = tmp_path / "other" / "bif.npz"
    rc = main(["sweep", "bifurcation", "--lam-min", "300", "--lam-max", "310", "--lam-num", "2",
               "--t-transient", "2", "--t-measure", "2", "--no-progress", "--plot", str(plot), "--out", str(out)])
    assert rc == 0 and plot.stat().st_size > 1000 and out.is_file()


def test_train_ship_name_checked_before_training(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    rc = main(["train", "--ship", "../x", "--timesteps", "8", "--out", str(tmp_path / "r")])
    assert rc == 2 and "--ship name" in capsys.readouterr().err and not (tmp_path / "r").exists()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_analysis_t_start_must_be_finite(bad):
    with pytest.raises(ValueError, match="t_start must be a finite number"):
        lyapunov_exponent(fg.PanelParams(), t_transient=1.0, t_measure=1.0, t_start=bad)
    with pytest.raises(ValueError, match="t_start must be a finite number"):
        fg.classify(fg.PanelParams(), t_start=bad)


def test_mach_beyond_range_is_a_value_error():
    with pytest.raises(ValueError, match=r"PanelParams.mach must be > 1 and <= 1e100"):
        fg.PanelParams(mach=1e300)
    p = fg.PanelParams(mach=1e100)
    assert math.isfinite(p.beta) and math.isfinite(p.damping_factor)


def test_attractor_samples_own_their_memory():
    params = fg.PanelParams(lam=150.0, rx=-3 * math.pi**2, mach=1.31)  # not in the cache yet
    orbit = attractor_samples(params, 1e-3, "large_lco")
    assert orbit.base is None and orbit.flags.owndata  # not a view of the 110-tau transient
    assert orbit.nbytes < 1_000_000


# ---- manifest paths and algorithm names ----------------------------------------------------
def _manifest(d: Path, **entry) -> None:
    base = {"file": "p.zip", "algo": "PPO", "env_id": "PanelFlutterPullUp-v0", "env_kwargs": {},
            "vecnormalize": None, "train_command": "", "seed": 0}
    base.update(entry)
    (d / "manifest.json").write_text(json.dumps([base]))


@pytest.mark.parametrize("field,value", [
    ("vecnormalize", "../outside.pkl"), ("vecnormalize", "/tmp/outside.pkl"), ("file", "../p.zip"),
    ("file", "/etc/passwd"), ("vecnormalize", "link.pkl"),
])
def test_manifest_paths_must_stay_inside_the_policy_dir(tmp_path, field, value):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.harness import load_manifest

    d = tmp_path / "policies"
    d.mkdir()
    (d / "p.zip").write_bytes(b"not loaded")
    (tmp_path / "outside.pkl").write_bytes(b"would run code")
    os.symlink(tmp_path / "outside.pkl", d / "link.pkl")
    _manifest(d, **{field: value})
    with pytest.raises(ValueError, match=rf"manifest {field} must resolve inside"):
        load_manifest(d)


@pytest.mark.parametrize("algo", ["os", "load", "common", "HerReplayBuffer", ""])
def test_manifest_algo_is_whitelisted(tmp_path, algo):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.harness import load_learned, load_manifest

    d = tmp_path / "policies"
    d.mkdir()
    (d / "p.zip").write_bytes(b"not loaded")
    _manifest(d, algo=algo)
    with pytest.raises(ValueError, match="algo must be one of"):
        load_manifest(d)
    with pytest.raises(ValueError, match="algo must be one of"):
        load_learned(d / "p.zip", d / "p.zip", algo=algo)


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", '{"file": "p.zip"}'])
def test_garbage_manifest_is_a_value_error(tmp_path, text):
    pytest.importorskip("stable_baselines3")
    from flutter_gym.evaluation.harness import load_manifest

    (tmp_path / "manifest.json").write_text(text)
    with pytest.raises(ValueError, match="manifest"):
        load_manifest(tmp_path)
