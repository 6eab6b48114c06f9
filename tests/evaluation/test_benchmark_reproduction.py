"""The reproduction check of a benchmark: a shipped policy against the reruns of its command."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_gym.evaluation.benchmark_report import claims, reproductions, summarize_benchmark

CMD = "flutter-gym train --algo sac --seed 2 --hyperparams sac_x --eval-freq 5000"


def _doc(shipped_shift: float) -> dict:
    rng = np.random.default_rng(0)
    base = rng.normal(-60.0, 5.0, 200)
    rows = [{"name": "constant", "kind": "scripted", "observes": "sensors", "returns": base.tolist()}]
    for s, shift in enumerate((0.0, 1.0, 2.0)):
        rows.append(
            {
                "name": f"sac_s{s}",
                "kind": "learned",
                "observes": "sensors",
                "algo": "SAC",
                "seed": s,
                "group": "SAC (sac_x)",
                "returns": (base + shift + rng.normal(0, 0.1, 200)).tolist(),
            }
        )
    rows.append(
        {
            "name": "sac_shipped",
            "kind": "learned",
            "observes": "sensors",
            "algo": "SAC",
            "seed": 2,
            "train_command": CMD,
            "returns": (base + shipped_shift).tolist(),
        }
    )
    doc = {"env_id": "X-v1", "test_seeds": list(range(200)), "rows": rows}
    doc["statistics"] = summarize_benchmark(doc, reps=500)
    return doc


def test_inside_the_spread_and_paired_with_its_own_seed():
    (rep,) = reproductions(_doc(1.5))
    assert rep["runs"] == ["sac_s0", "sac_s1", "sac_s2"]
    assert rep["within_spread"]
    assert rep["shipped_mean"] == pytest.approx(np.mean(rep["run_means"]) - 1.0 + 1.5, abs=0.05)
    assert rep["rerun"] == "sac_s2"
    d = rep["rerun_minus_shipped"]
    assert d["point"] == pytest.approx(0.5, abs=0.05) and d["verdict"] == "beats"
    text = claims(_doc(1.5))[-1]
    assert text.startswith("Reproduction: the shipped sac_shipped (seed 2)") and "inside their spread" in text


def test_outside_the_spread_is_said():
    (rep,) = reproductions(_doc(5.0))
    assert not rep["within_spread"]
    assert "above their spread by 3.0" in claims(_doc(5.0))[-1]


def test_no_reruns_no_check():
    doc = _doc(1.0)
    doc["rows"] = [r for r in doc["rows"] if not r.get("group")]
    assert reproductions(doc) == []
