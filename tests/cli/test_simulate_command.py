"""flutter-gym simulate: --json / --plot / --out, a diverged run's JSON, and its errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flutter_gym.cli import main


def test_simulate_json_summary(capsys):
    assert main(["simulate", "--lam", "150", "--rx-over-pi2", "-3", "--t-end", "40", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["params"]["rx"] == pytest.approx(-3 * math.pi**2)
    assert out["maneuver"] == "ConstantPullUp(load_factor=1.0)"
    assert out["w_max"] == pytest.approx(0.641, abs=0.003)  # the large three-orbit cycle
    assert out["w_min"] == pytest.approx(-0.641, abs=0.003)
    assert len(out["final_state"]) == 12 and out["diverged"] is False


def test_simulate_plot_and_npz(tmp_path, capsys):
    png, npz = tmp_path / "r.png", tmp_path / "r.npz"
    rc = main(
        [
            "simulate",
            "--maneuver",
            "sinusoidal",
            "--load-factor",
            "2",
            "--pull-start",
            "1",
            "--pull-end",
            "3",
            "--t-end",
            "4",
            "--plot",
            str(png),
            "--out",
            str(npz),
        ]
    )
    assert rc == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    data = np.load(npz)
    assert data["w"].shape == data["t"].shape and data["load_factor"].max() == pytest.approx(2.0, abs=1e-3)
    assert "saved" in capsys.readouterr().out


def test_simulate_scheduled(capsys):
    assert main(["simulate", "--maneuver", "scheduled", "--schedule", "0:1,1:3,2:1", "--t-end", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["maneuver"].startswith("ScheduledPullUp(times=(0.0, 1.0, 2.0)")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["simulate", "--lam", "-3"], "lam must be >= 0, got -3.0"),
        (["simulate", "--maneuver", "scheduled", "--schedule", "0-1"], "time:load_factor"),
        (["simulate", "--dt", "0.05", "--t-end", "1"], "stability limit"),
        (["simulate", "--x0", "1,2,3"], "--x0 needs 12"),
        (["simulate", "--tail", "0"], "--tail must be in"),
    ],
)
def test_simulate_bad_input_exits_2_with_message(argv, match, capsys):
    assert main(argv) == 2
    assert match in capsys.readouterr().err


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
