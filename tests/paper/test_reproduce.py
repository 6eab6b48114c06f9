"""The paper reproduction (flutter_gym/paper; committed results in docs/paper): REPORT.md is
rendered from results.json, the numbers of results.json are what the package computes now
(cheap parts recomputed here), and a run writes only where it is told."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import flutter_gym as fg
from tests.helpers import ROOT

PAPER = ROOT / "docs" / "paper"
RESULTS = PAPER / "results.json"
PI = math.pi

pytestmark = pytest.mark.skipif(not RESULTS.exists(), reason="docs/paper/results.json not generated")


@pytest.fixture(scope="module")
def res() -> dict:
    return json.loads(RESULTS.read_text())


@pytest.fixture(scope="module")
def repro():
    from flutter_gym.paper import reproduce as mod

    yield mod
    if mod._POOL is not None:
        mod._POOL.shutdown()


def test_report_is_rendered_from_results(res):
    from flutter_gym.paper import report

    assert (PAPER / "REPORT.md").read_text() == report.render(res)


def test_every_figure_png_exists(res):
    names = [
        "fig02_convergence",
        "fig03a_n1p0",
        "fig03b_n1p28",
        "fig03c_n3p0",
        "fig03d_n1p67",
        "fig04_new_limit_cycle",
        "fig05_load_factor",
        "fig06_pressure",
        "fig07_pressure_maneuver",
        "fig08_time_response",
        "fig09_inplane",
        "fig10a_level_flight",
        "fig10b_constant_pullup",
        "fig10c_sinusoidal_pullup",
        "beyond_class_map",
        "beyond_basin_level_flight",
    ]
    for n in names:
        assert (PAPER / f"{n}.png").exists(), n
    text = (PAPER / "REPORT.md").read_text()
    for n in names:
        assert f"({n}.png)" in text, n


@pytest.mark.parametrize(
    "key", ["P0_n1", "P0_n3", "P30_n3", "P60_n3", "P60_n1", "P60_n2", "Rx1.5_n1", "Rx1.5_n2", "Rx1.5_n3"]
)
def test_flutter_boundaries_match_the_package(res, repro, key):
    row = res["lam_c"][key]
    (case,) = [c for c in repro.PAPER_LAM_C if c[0] == key]
    _, fig, p, n, paper = case
    assert row["paper"] == paper and row["figure"] == fig
    assert fg.flutter_boundary(p, n) == pytest.approx(row["ours"], abs=1e-6)


def test_net_pressure_explains_the_maneuver(res, repro):
    eq = res["equivalent_pressure"]
    assert eq["c_per_lam"] == pytest.approx(repro.coefficients_ratio(fg.PanelParams()), rel=1e-12)
    for r in eq["rows"]:
        # the pull-up is an extra pressure: level flight at the net pressure gives the same boundary
        assert r["lam_c_level_flight_at_net"] == pytest.approx(r["ours"], abs=0.05)
    ranked = sorted(eq["rows"], key=lambda r: abs(r["p_net"]))
    ours = [r["ours"] for r in ranked]
    assert ours == sorted(ours)  # ours: monotone in the net load
    paper = [r["paper"] for r in ranked]
    assert paper != sorted(paper)  # the paper's: not


def test_damping_conventions(res):
    p = fg.PanelParams()
    assert res["damping"]["paper"] == pytest.approx(fg.flutter_boundary(p), abs=1e-6)
    assert res["damping"]["high_mach"] == pytest.approx(fg.flutter_boundary(replace(p, damping="high_mach")), abs=1e-6)
    assert res["damping"]["signed"] == 0.0


def test_response_classes_at_the_base_case(res):
    """Fig. 3 with shorter windows than the report (300 + 500): the same class and orbits."""
    base = fg.PanelParams(lam=150.0, rx=-3.0 * PI**2)
    for tag in ("a", "b", "c", "d"):
        ref = res["fig3"][tag]
        r = fg.classify(base, fg.ConstantPullUp(ref["n"]), t_transient=300.0, t_measure=500.0)
        assert r.kind == ref["kind"] == "periodic", tag
        assert abs(r.lle) < 0.01 and abs(ref["lle"]) < 0.01, tag
        assert r.w_max == pytest.approx(ref["w_max"], abs=2e-3), tag
        if tag != "b":  # the 8-orbit n = 1.28 cycle needs the long window
            assert r.n_orbits == ref["n_orbits"], tag
    assert res["fig3"]["a"]["n_orbits"] == 3 and res["fig3"]["c"]["n_orbits"] == 2
    assert res["fig3"]["n3_from_near_equilibrium"]["kind"] == "fixed_point"


@pytest.mark.slow
def test_fig8_and_fig5_rerun(res, repro, tmp_path, monkeypatch):
    monkeypatch.setattr(repro, "OUT", tmp_path)
    new: dict = {}
    repro.fig8(new)
    repro.fig5(new)
    # same code, same numbers (bit for bit); the tolerances only absorb a kernel rounding change
    for n in ("n1", "n2"):
        a, b = new["fig8"][n], res["fig8"][n]
        assert (a["kind"], a["n_orbits"]) == (b["kind"], b["n_orbits"])
        for k in ("lle", "w_min", "w_max", "w_mean"):
            assert a[k] == pytest.approx(b[k], abs=1e-4), (n, k)
    for key in ("P0_n1", "P0_n3"):
        assert new["lam_c"][key]["sim_onset"]["lam_onset"] == pytest.approx(
            res["lam_c"][key]["sim_onset"]["lam_onset"], abs=1e-3
        )
        assert new["lam_c"][key]["ours"] == pytest.approx(res["lam_c"][key]["ours"], abs=1e-6)
    assert (tmp_path / "fig08_time_response.png").exists() and (tmp_path / "fig05_load_factor.png").exists()


def test_basin_and_fig10_numbers(res):
    b = res["basin"]
    cycles = sorted(w for w in b["attractor_w_max"] if w > 0.01)  # (0, 0) itself: the unstable flat plate
    np.testing.assert_allclose(cycles, [0.3647, 0.6410], atol=3e-3)
    assert b["paper_x0_attractor_w_max"] == pytest.approx(0.641, abs=3e-3)
    f10 = res["fig10"]
    assert f10["a_small_x0"]["n_orbits"] == 1 and f10["a_paper_x0"]["n_orbits"] == 3
    assert f10["b_n2"]["n_orbits"] == 2
    assert 0.0 < f10["c_fraction_all"] < 1.0


def test_cli_reproduce_is_registered():
    from flutter_gym.cli import build_parser
    from flutter_gym.cli import reproduce as reproduce_cli
    from flutter_gym.paper import FIGURES, reproduce

    args = build_parser().parse_args(["reproduce", "--figure", "5", "--figure", "beyond"])
    assert args.func is reproduce_cli.run and args.figure == ["5", "beyond"]
    assert reproduce_cli.reproduce_command(args)[1:] == [
        "-m",
        "flutter_gym.paper.reproduce",
        "--figure",
        "5",
        "--figure",
        "beyond",
    ]
    assert tuple(reproduce.STEPS) == FIGURES
    with pytest.raises(SystemExit):  # --out and --update-report exclude each other
        build_parser().parse_args(["reproduce", "--out", "x", "--update-report"])


def test_update_report_needs_a_source_checkout(monkeypatch):
    from flutter_gym import paths
    from flutter_gym.paper import output_dir

    assert output_dir(None, False) == Path("out/paper") and output_dir("d", False) == Path("d")
    assert output_dir(None, True) == PAPER
    monkeypatch.setattr(paths, "source_checkout", lambda: None)
    with pytest.raises(ValueError, match="--update-report"):
        output_dir(None, True)


@pytest.mark.slow
def test_a_partial_run_writes_only_into_its_out_dir(tmp_path):
    """``reproduce --figure 7 --json``: PNG + results.json in --out, one JSON document on stdout,
    no REPORT.md from partial results, the committed report untouched."""
    before = {p.name: p.stat().st_mtime_ns for p in PAPER.iterdir()}
    out = tmp_path / "paper"
    run = subprocess.run(
        [sys.executable, "-m", "flutter_gym.cli", "reproduce", "--figure", "7", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    assert doc["returncode"] == 0 and doc["figures"] == ["7"] and doc["report"] is None
    assert doc["results"] == str(out / "results.json") and set(doc["timings_s"]) == {"7"}
    assert (out / "fig07_pressure_maneuver.png").is_file() and not (out / "REPORT.md").exists()
    assert "REPORT.md not rendered" in run.stderr
    assert {p.name: p.stat().st_mtime_ns for p in PAPER.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]
