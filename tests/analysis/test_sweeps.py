"""Sweeps: bifurcation, (lam, n) maps and basins; executors, Dask, checkpoint/resume."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym.analysis import basin_map, bifurcation, class_map, classify, lle_map, lyapunov_exponent
from flutter_gym.analysis.sweeps import _task
from flutter_gym.cli import main
from tests.helpers import BASE, FLAT

LAMS = np.array([300.0, 330.0, 350.0, 380.0, 410.0, 440.0])
QUICK = dict(t_transient=60.0, t_measure=20.0, progress=False)


def _fields(r) -> dict[str, np.ndarray]:
    return {k: getattr(r, k) for k in ("w_max", "w_min", "w_mean", "peaks", "section_w", "x_final")}


def _same(a, b) -> None:
    fa, fb = _fields(a), _fields(b)
    for k in fa:
        np.testing.assert_array_equal(fa[k], fb[k], err_msg=k)


def test_bifurcation_flutter_onset_and_agreement_with_simulate():
    r = bifurcation(FLAT, lam=LAMS, load_factor=1.0, t_transient=200.0, t_measure=30.0, progress=False)
    amp = r.w_max - r.w_min
    # Flat plate below lam_c (paper: 342.2): decays to 0; above: a growing limit cycle.
    assert np.all(amp[:2] < 1e-6)
    assert np.all(amp[2:] > 0.1) and np.all(np.diff(amp[2:]) > 0)
    traj = fg.simulate(fg.PanelParams(lam=410.0), None, 230.0)
    w = traj.w[traj.t > 200.0 + 1e-9]
    assert r.w_max[4] == pytest.approx(w.max(), abs=1e-12)
    assert r.w_min[4] == pytest.approx(w.min(), abs=1e-12)
    assert not r.diverged.any()


def test_same_numbers_whatever_the_executor():
    ref = bifurcation(FLAT, lam=LAMS, chunk_size=2, **QUICK)
    with cf.ThreadPoolExecutor(2) as ex:
        _same(ref, bifurcation(FLAT, lam=LAMS, chunk_size=2, executor=ex, **QUICK))
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as ex:
        _same(ref, bifurcation(FLAT, lam=LAMS, chunk_size=2, executor=ex, **QUICK))
    # chunking is invisible too
    _same(ref, bifurcation(FLAT, lam=LAMS, chunk_size=5, **QUICK))


def test_dask_local_cluster_matches_local():
    distributed = pytest.importorskip("distributed")
    ref = bifurcation(FLAT, lam=LAMS, chunk_size=2, **QUICK)
    with (
        distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        got = bifurcation(FLAT, lam=LAMS, chunk_size=2, executor=client.get_executor(), **QUICK)
    _same(ref, got)


class _InterruptAfter(cf.Executor):
    """Runs tasks at submit time; raises KeyboardInterrupt on submission number `after`."""

    def __init__(self, after: int) -> None:
        self.after = after
        self.submitted = 0

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        if self.submitted >= self.after:
            raise KeyboardInterrupt
        f: cf.Future = cf.Future()
        f.set_result(fn(*args, **kwargs))
        return f


def test_checkpoint_resume_runs_only_missing_chunks(tmp_path, monkeypatch):
    from flutter_gym.analysis import sweeps

    monkeypatch.setattr(sweeps.os, "cpu_count", lambda: 1)  # 2 chunks in flight
    lams = np.linspace(300.0, 450.0, 10)
    ref = bifurcation(FLAT, lam=lams, chunk_size=2, **QUICK)
    with pytest.raises(KeyboardInterrupt):
        bifurcation(FLAT, lam=lams, chunk_size=2, executor=_InterruptAfter(4), checkpoint_dir=tmp_path, **QUICK)
    saved = sorted(int(p.stem.split("_")[1]) for p in tmp_path.glob("chunk_*.npz"))
    assert 0 < len(saved) < 5
    resumed = bifurcation(FLAT, lam=lams, chunk_size=2, checkpoint_dir=tmp_path, **QUICK)
    assert resumed.run.loaded == tuple(saved)
    assert resumed.run.computed == tuple(i for i in range(5) if i not in saved)
    _same(ref, resumed)
    again = bifurcation(FLAT, lam=lams, chunk_size=2, checkpoint_dir=tmp_path, **QUICK)
    assert again.run.computed == () and len(again.run.loaded) == 5
    with pytest.raises(ValueError, match="different sweep"):
        bifurcation(FLAT, lam=lams + 1.0, chunk_size=2, checkpoint_dir=tmp_path, **QUICK)


def test_maps_agree_with_pointwise_functions():
    p = fg.PanelParams(lam=140.0, rx=-3.0 * np.pi**2)
    kw = dict(t_transient=300.0, t_measure=300.0, progress=False)
    lm = lle_map(p, lam=[140.0], load_factor=[1.0, 1.2], chunk_size=1, **kw)
    for i, n in enumerate([1.0, 1.2]):
        assert lm.lle[i, 0] == lyapunov_exponent(p, fg.ConstantPullUp(n), 300.0, 300.0)
    assert abs(lm.lle[0, 0]) < 0.01 and lm.lle[1, 0] > 0.5
    cm = class_map(p, lam=[140.0], load_factor=[1.0, 1.2], **kw)
    assert [cm.kinds[k] for k in cm.kind[:, 0]] == ["periodic", "chaotic"]
    r = classify(p, fg.ConstantPullUp(1.0), 300.0, 300.0)
    assert cm.n_orbits[0, 0] == r.n_orbits == 1
    assert cm.lle[0, 0] == r.lle and cm.w_max[0, 0] == r.w_max


def test_basin_map_finds_the_two_coexisting_limit_cycles():
    # lam = 150, Rx = -3 pi^2, n = 1: the 3-orbit snap-through cycle (|w| = 0.641) and a
    # simple cycle (|w| = 0.365) coexist; which one is reached depends on x0.
    b = basin_map(BASE, None, "a1", "adot1", np.linspace(-1.5, 1.5, 8), np.linspace(-3.0, 3.0, 8), progress=False)
    assert b.label.shape == (8, 8) and b.label.min() >= 0
    assert b.attractors.shape[0] == 2
    np.testing.assert_allclose(np.sort(b.attractors[:, 1]), [0.3647, 0.6410], atol=2e-3)
    assert b.counts.sum() == 64


def test_chunk_outputs_are_reductions_only():
    # memory: a basin chunk returns O(1) numbers per point, never a trajectory
    from flutter_gym.analysis._common import pack_inputs
    from flutter_gym.analysis.sweeps import _settings

    s = _settings("t", "stats", 1e-3, 1.0, 1.0, 6, 1, 1e-3)
    inp = pack_inputs("t", [BASE] * 64, [None] * 64, None, 1e-3, 0.0, 2.0)
    out = _task(s, inp.coefs, inp.kinds, inp.tabs, inp.x0s, 6, None)
    assert sum(a.nbytes for a in out.values()) / 64 < 256


def test_cli_sweep_json_and_npz(tmp_path, capsys):
    import json

    from flutter_gym.cli import main

    out = tmp_path / "bif.npz"
    rc = main(
        [
            "sweep",
            "bifurcation",
            "--lam-min",
            "300",
            "--lam-max",
            "440",
            "--lam-num",
            "3",
            "--t-transient",
            "60",
            "--t-measure",
            "20",
            "--no-progress",
            "--json",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    ref = bifurcation(FLAT, lam=np.linspace(300.0, 440.0, 3), **QUICK)
    assert summary["w_max"] == ref.w_max.tolist()
    assert summary["chunks"]["computed"] == 1
    with np.load(out) as z:
        np.testing.assert_array_equal(z["w_min"], ref.w_min)


_KILL_SCRIPT = """
import sys, numpy as np, flutter_gym as fg
from flutter_gym.analysis import bifurcation
bifurcation(fg.PanelParams(), lam=np.linspace(300.0, 450.0, 24), chunk_size=2, t_transient=100.0,
            t_measure=50.0, checkpoint_dir=sys.argv[1], progress=False)
"""


@pytest.mark.slow
def test_checkpoint_survives_sigkill(tmp_path):
    # A real kill (SIGKILL, no cleanup) mid-sweep, then a resume that runs only the missing chunks.
    import subprocess
    import sys
    import time

    ck = tmp_path / "ck"
    proc = subprocess.Popen([sys.executable, "-c", _KILL_SCRIPT, str(ck)])
    try:
        deadline = time.monotonic() + 120.0
        while not list(ck.glob("chunk_*.npz")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    saved = sorted(int(p.stem.split("_")[1]) for p in ck.glob("chunk_*.npz"))
    assert len(saved) >= 1
    kw = dict(t_transient=100.0, t_measure=50.0, progress=False)
    lams = np.linspace(300.0, 450.0, 24)
    resumed = bifurcation(FLAT, lam=lams, chunk_size=2, checkpoint_dir=ck, **kw)
    assert resumed.run.loaded == tuple(saved)
    assert resumed.run.computed == tuple(i for i in range(12) if i not in saved)
    _same(bifurcation(FLAT, lam=lams, chunk_size=2, **kw), resumed)


def test_sweep_plot_into_a_missing_directory(tmp_path, capsys):
    plot = tmp_path / "new" / "deeper" / "bif.png"
    out = tmp_path / "other" / "bif.npz"
    rc = main(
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
            "2",
            "--t-measure",
            "2",
            "--no-progress",
            "--plot",
            str(plot),
            "--out",
            str(out),
        ]
    )
    assert rc == 0 and plot.stat().st_size > 1000 and out.is_file()
