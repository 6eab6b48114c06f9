"""Sweep checkpoints load only intact chunks (torn, edited, wrong-shape chunks and garbage
manifests are recomputed with a warning), and SIGINT / SIGTERM stop a pool sweep's workers
at once, keeping the chunks that finished."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

from flutter_gym.analysis import bifurcation
from tests.helpers import FLAT

LAMS = np.linspace(300.0, 450.0, 6)
QUICK = dict(t_transient=20.0, t_measure=10.0, progress=False, chunk_size=2)


def _fields(r) -> dict[str, np.ndarray]:
    return {k: getattr(r, k) for k in ("w_max", "w_min", "w_mean", "peaks", "section_w", "x_final")}


@pytest.fixture
def swept(tmp_path):
    ref = bifurcation(FLAT, lam=LAMS, checkpoint_dir=tmp_path, **QUICK)
    return tmp_path, ref


def _rewrite(path, **changes) -> None:
    """Rewrite a chunk with some arrays changed (None: dropped), keeping its stored hash."""
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    np.savez(path, **data)


def _truncate(path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _garbage(path) -> None:
    path.write_bytes(b"PK\x03\x04 not a zip")


@pytest.mark.parametrize(
    "damage,why",
    [
        (_truncate, "is unreadable"),
        (_garbage, "is unreadable"),
        (lambda p: _rewrite(p, w_max=np.zeros(2)), "does not match its stored hash"),
        (lambda p: _rewrite(p, w_max=np.zeros(3)), "does not match its stored hash"),
        (lambda p: _rewrite(p, in_x0s=None), "does not match its stored hash"),
        (lambda p: _rewrite(p, hash=None), "does not match its stored hash"),
    ],
)
def test_damaged_chunks_are_recomputed_with_a_warning(swept, damage, why):
    ck, ref = swept
    damage(ck / "chunk_00001.npz")
    with pytest.warns(RuntimeWarning, match=rf"chunk_00001.npz {why}"):
        again = bifurcation(FLAT, lam=LAMS, checkpoint_dir=ck, **QUICK)
    assert again.run.computed == (1,) and again.run.loaded == (0, 2)
    for k, v in _fields(ref).items():
        np.testing.assert_array_equal(_fields(again)[k], v, err_msg=k)


def test_consistent_but_wrong_length_chunk_is_refused(swept):
    from flutter_gym.analysis.sweeps import _chunk_hash

    ck, _ = swept
    p = ck / "chunk_00002.npz"
    with np.load(p) as z:
        data = {k: z[k] for k in z.files if k != "hash"}
    data = {k: (v[:1] if not k.startswith("in_") else v) for k, v in data.items()}  # one lane of two
    data["hash"] = np.array(_chunk_hash(data))
    np.savez(p, **data)
    with pytest.warns(RuntimeWarning, match="wrong shape"):
        again = bifurcation(FLAT, lam=LAMS, checkpoint_dir=ck, **QUICK)
    assert again.run.computed == (2,)


@pytest.mark.parametrize("text", ["{garbage", "[1, 2, 3]", '"a string"'])
def test_garbage_manifest_is_rewritten_with_a_warning(swept, text):
    ck, ref = swept
    (ck / "manifest.json").write_text(text)
    with pytest.warns(RuntimeWarning, match="manifest.json is unreadable"):
        again = bifurcation(FLAT, lam=LAMS, checkpoint_dir=ck, **QUICK)
    assert again.run.loaded == (0, 1, 2)
    assert json.loads((ck / "manifest.json").read_text())["n_chunks"] == 3


_POOL_SCRIPT = """
import sys, numpy as np, flutter_gym as fg
from flutter_gym.analysis import bifurcation, sweeps
sweeps.SMALL_WORK = 0  # a process pool even for this small sweep
bifurcation(fg.PanelParams(), lam=np.linspace(300.0, 450.0, 12), chunk_size=2, t_transient=float(sys.argv[2]),
            t_measure=1.0, checkpoint_dir=sys.argv[1], progress=False)
"""


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_the_pool_and_keeps_finished_chunks(tmp_path, sig):
    psutil = pytest.importorskip("psutil")
    from flutter_gym.analysis.sweeps import _chunk_hash

    ck = tmp_path / "ck"
    proc = subprocess.Popen([sys.executable, "-c", _POOL_SCRIPT, str(ck), "15000"])
    try:
        deadline = time.monotonic() + 240.0
        while not list(ck.glob("chunk_*.npz")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before the signal"
        children = psutil.Process(proc.pid).children(recursive=True)
        assert children  # the pool's workers (and multiprocessing's resource tracker)
        t0 = time.monotonic()
        proc.send_signal(sig)
        rc = proc.wait(timeout=10)
        gone, alive = psutil.wait_procs(children, timeout=max(0.1, 5.0 - (time.monotonic() - t0)))
        assert time.monotonic() - t0 < 5.0 and not alive, f"left behind: {alive}"
    finally:
        if proc.poll() is None:
            proc.kill()
    assert rc == (143 if sig == signal.SIGTERM else -signal.SIGINT)  # KeyboardInterrupt: dies by SIGINT
    saved = sorted(ck.glob("chunk_*.npz"))
    assert 1 <= len(saved) < 6 and not list(ck.glob(".*.tmp"))
    for p in saved:  # every saved chunk is intact
        with zipfile.ZipFile(p) as z:
            assert "hash.npy" in z.namelist()
        with np.load(p) as z:
            data = {k: z[k] for k in z.files}
        assert str(data.pop("hash")) == _chunk_hash(data)
