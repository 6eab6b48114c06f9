"""Sweeps at scale: bifurcation diagrams, Lyapunov / response-class maps over (lam, n), and
basin-of-attraction maps over a 2-D slice of initial states.

Every point is one lane of the compiled kernels: the reductions (min/max/mean of ``w``,
peaks, Poincare points, final state; or the Benettin sums) are computed inside the kernel,
so no trajectory is ever stored (a 200 x 200 basin map needs a few MB). Points are cut
into chunks of ``chunk_size`` lanes; each chunk is one task for the ``executor``:

- ``None``: in this process when the work is small (the kernels already use every core
  through numba threads), else a local ``ProcessPoolExecutor`` over the cores (one numba
  thread per worker);
- any ``concurrent.futures.Executor`` (``ThreadPoolExecutor``, ``ProcessPoolExecutor``,
  Dask's ``client.get_executor()``, ...).

Lanes never interact and the chunking does not depend on the executor, so the same inputs
give the same numbers, bit for bit, whatever runs them. With ``checkpoint_dir`` each
finished chunk is saved at once (``chunk_#####.npz``, holding its inputs and outputs, next
to a ``manifest.json`` with a digest of the whole sweep); a rerun with the same inputs loads
the saved chunks (after checking their stored inputs and hash; a torn or edited chunk is
recomputed with a warning) and computes only the missing ones. SIGINT / SIGTERM during a pool
sweep stop the workers at once and keep the chunks that finished (then KeyboardInterrupt /
SystemExit(128 + signal)).
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import multiprocessing
import os
import signal
import threading
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numba
import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from tqdm.auto import tqdm

from ..maneuvers import ConstantPullUp, Maneuver
from ..params import PanelParams
from ..validation import InputError, integer
from ._common import KernelInputs, check_positive, pack_inputs, run_stats, steps_of
from .classify import KINDS, classify_arrays
from .lyapunov import run_tangent
from .poincare import _coordinate_index

__all__ = [
    "BasinMap",
    "BifurcationResult",
    "ClassMap",
    "LyapunovMap",
    "basin_map",
    "bifurcation",
    "class_map",
    "lle_map",
]

#: Below this many lane-steps, executor=None runs in-process.
SMALL_WORK = 4e8


@dataclass(frozen=True)
class _Settings:
    mode: str  # "stats" | "tangent" | "class"
    t_start: float
    dt: float
    n_transient: int
    n_measure: int
    section: int
    max_points: int
    renorm_every: int

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _task(
    s: _Settings,
    coefs: np.ndarray,
    kinds: np.ndarray,
    tabs: np.ndarray,
    x0s: np.ndarray,
    n_modes: int,
    threads: int | None,
) -> dict[str, np.ndarray]:
    """One chunk (top-level, picklable): the kernel outputs of its lanes."""
    if threads is not None:
        max_threads = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # numba sets it at import
        numba.set_num_threads(min(threads, max_threads))
    inp = KernelInputs(coefs, kinds, tabs, x0s, n_modes)
    out: dict[str, np.ndarray] = {}
    if s.mode in ("stats", "class"):
        st = run_stats(inp, s.t_start, s.dt, s.n_transient, s.n_measure, s.section, 0.0, s.max_points)
        out.update(
            w_min=st.w_min,
            w_max=st.w_max,
            w_mean=st.w_mean,
            w_rms=st.w_rms,
            n_peaks=st.n_peaks,
            peaks=st.peaks,
            n_cross=st.n_cross,
            cross_w=st.cross[:, :, 1].copy(),
            x_final=st.x_final,
            done=st.done,
        )
    if s.mode in ("tangent", "class"):
        lle, xf, done = run_tangent(inp, 1, s.t_start, s.dt, s.n_transient, s.n_measure, s.renorm_every)
        out["lle"] = lle[:, 0].copy()
        if s.mode == "tangent":
            out.update(x_final=xf, done=done)
    if s.mode == "class":
        codes, n_orb, period = classify_arrays(st, out["lle"], n_modes)
        out.update(kind=codes, n_orbits=n_orb, period=period)
    return out


def _digest(s: _Settings, inp: KernelInputs, chunk_size: int) -> str:
    h = hashlib.sha256(json.dumps(s.as_dict(), sort_keys=True).encode())
    h.update(str(chunk_size).encode())
    for a in (inp.coefs, inp.kinds, inp.tabs, inp.x0s):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _chunk_hash(arrays: dict[str, np.ndarray]) -> str:
    """sha256 over the names, dtypes, shapes and bytes of a chunk's arrays."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class _Checkpoint:
    """``checkpoint_dir`` layout: manifest.json + one npz per finished chunk (its inputs,
    outputs and the hash of both)."""

    def __init__(self, root: str | os.PathLike, digest: str, n_chunks: int, what: str) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        manifest = self.root / "manifest.json"
        info = {"sweep": what, "digest": digest, "n_chunks": n_chunks}
        old = None
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text())
                if not isinstance(old, dict):
                    raise InputError(f"a JSON {type(old).__name__}, not an object")
            except (OSError, ValueError) as exc:
                warnings.warn(
                    f"{what}: {manifest} is unreadable ({exc}); rewriting it (every chunk is checked "
                    "against its own inputs and hash)",
                    RuntimeWarning,
                    stacklevel=3,
                )
                old = None
        if old is not None and old.get("digest") != digest:
            raise InputError(
                f"checkpoint_dir={str(self.root)!r} holds chunks of a different sweep "
                f"({old.get('sweep')!r}, digest {str(old.get('digest'))[:12]}); use an empty directory"
            )
        if old is None:
            tmp = manifest.with_suffix(".tmp")
            tmp.write_text(json.dumps(info, indent=1))
            os.replace(tmp, manifest)
        self.what = what

    def path(self, i: int) -> Path:
        return self.root / f"chunk_{i:05d}.npz"

    def _reject(self, p: Path, why: str) -> None:
        warnings.warn(f"{self.what}: checkpoint chunk {p} {why}; recomputing it", RuntimeWarning, stacklevel=4)

    def load(self, i: int, inp: KernelInputs, s: _Settings) -> dict[str, np.ndarray] | None:
        """The saved outputs of chunk i, or None (missing; torn, tampered or of other inputs:
        with a warning) -- only a chunk whose stored hash matches its content is loaded."""
        p = self.path(i)
        if not p.exists():
            return None
        try:
            with open(p, "rb") as fh, np.load(fh, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:  # BadZipFile, EOFError, OSError, ValueError: a torn file
            self._reject(p, f"is unreadable ({type(exc).__name__}: {exc})")
            return None
        stored = data.pop("hash", None)
        if stored is None or str(stored) != _chunk_hash(data):
            self._reject(p, "does not match its stored hash (torn or edited)")
            return None
        ins = ("coefs", "kinds", "tabs", "x0s")
        if any(f"in_{k}" not in data for k in ins) or "in_settings" not in data:
            self._reject(p, "lacks its inputs")
            return None
        same = all(np.array_equal(data.pop(f"in_{k}"), getattr(inp, k)) for k in ins)
        same &= json.loads(str(data.pop("in_settings"))) == s.as_dict()
        if not same:
            self._reject(p, "holds other inputs")
            return None
        if not data or any(v.ndim < 1 or v.shape[0] != len(inp) for v in data.values()):
            self._reject(p, f"has outputs of the wrong shape (expected {len(inp)} lanes)")
            return None
        return data

    def save(self, i: int, inp: KernelInputs, s: _Settings, out: dict[str, np.ndarray]) -> None:
        p = self.path(i)
        tmp = p.with_name(f".{p.name}.tmp")  # not matched by chunk_*.npz while it is written
        payload: dict[str, Any] = dict(
            out,
            in_coefs=inp.coefs,
            in_kinds=inp.kinds,
            in_tabs=inp.tabs,
            in_x0s=inp.x0s,
            in_settings=np.array(json.dumps(s.as_dict())),
        )
        payload["hash"] = np.array(_chunk_hash(payload))
        with open(tmp, "wb") as fh:
            np.savez(fh, **payload)
        os.replace(tmp, p)


@dataclass(frozen=True)
class RunInfo:
    """Bookkeeping of a sweep: which chunks were computed now and which were loaded."""

    n_chunks: int
    computed: tuple[int, ...]
    loaded: tuple[int, ...]


def _catch_signals(stop: list[int]) -> dict[int, Any]:
    """Record SIGINT / SIGTERM in ``stop`` instead of dying (main thread only); returns the
    previous handlers."""
    handlers: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, lambda signum, frame: stop.append(signum))
    return handlers


def _terminate_pool(pool: cf.ProcessPoolExecutor, timeout: float = 3.0) -> None:
    """Stop a process pool's workers now (SIGTERM, then SIGKILL after ``timeout`` s)."""
    procs = list(getattr(pool, "_processes", {}).values())
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout)
        if p.is_alive():
            p.kill()
            p.join(1.0)
    pool.shutdown(wait=False, cancel_futures=True)


def _run(
    what: str,
    inp: KernelInputs,
    s: _Settings,
    executor: cf.Executor | None,
    chunk_size: int,
    checkpoint_dir: str | os.PathLike | None,
    progress: bool | None,
) -> tuple[dict[str, np.ndarray], RunInfo]:
    """Cut into chunks, run them (executor / in-process), checkpoint, and concatenate."""
    chunk_size = integer(f"{what}: chunk_size", chunk_size, minimum=1)
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(
            f"{what}: executor must be a concurrent.futures.Executor or None, got {type(executor).__name__}"
        )
    b = len(inp)
    bounds = [(lo, min(lo + chunk_size, b)) for lo in range(0, b, chunk_size)]
    ck = None
    if checkpoint_dir is not None:
        ck = _Checkpoint(checkpoint_dir, _digest(s, inp, chunk_size), len(bounds), what)
    results: dict[int, dict[str, np.ndarray]] = {}
    loaded = []
    if ck is not None:
        for i, (lo, hi) in enumerate(bounds):
            got = ck.load(i, inp.take(slice(lo, hi)), s)
            if got is not None:
                results[i] = got
                loaded.append(i)
    todo = [i for i in range(len(bounds)) if i not in results]
    cost = (s.n_transient + s.n_measure) * b * (3 if s.mode != "stats" else 1)
    own_pool = None
    threads: int | None = None
    if executor is None and len(todo) > 1 and cost > SMALL_WORK:
        workers = os.cpu_count() or 1
        own_pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
        executor, threads = own_pool, 1
    show = progress if progress is not None else (len(todo) > 4 and cost > SMALL_WORK)
    bar = tqdm(total=len(bounds), initial=len(loaded), desc=what, unit="chunk", disable=not show)

    def finish(i: int, out: dict[str, np.ndarray]) -> None:
        results[i] = out
        if ck is not None:
            lo, hi = bounds[i]
            ck.save(i, inp.take(slice(lo, hi)), s, out)
        bar.update(1)

    def args(i: int) -> tuple:
        lo, hi = bounds[i]
        c = inp.take(slice(lo, hi))
        return (s, c.coefs, c.kinds, c.tabs, c.x0s, inp.n_modes, threads)

    stop: list[int] = []  # SIGINT / SIGTERM received while an executor runs the chunks
    try:
        if executor is None:
            for i in todo:
                finish(i, _task(*args(i)))
        else:
            window = max(2, 2 * (os.cpu_count() or 1))
            pending: dict[cf.Future, int] = {}
            queue = list(todo)
            handlers = _catch_signals(stop)
            try:
                while (queue or pending) and not stop:
                    while queue and len(pending) < window:
                        i = queue.pop(0)
                        pending[executor.submit(_task, *args(i))] = i
                    done, _ = cf.wait(pending, timeout=0.2, return_when=cf.FIRST_COMPLETED)
                    for f in done:
                        i = pending.pop(f)
                        if stop and f.exception() is not None:  # a worker hit by the same Ctrl-C
                            continue
                        finish(i, f.result())
                if stop:  # keep the chunks that finished meanwhile
                    for f in [f for f in pending if f.done() and not f.cancelled() and f.exception() is None]:
                        finish(pending.pop(f), f.result())
            finally:
                for f in pending:
                    f.cancel()
                for sig, old in handlers.items():
                    signal.signal(sig, old)
    finally:
        bar.close()
        if own_pool is not None:
            if stop:
                _terminate_pool(own_pool)
            else:
                own_pool.shutdown(wait=True, cancel_futures=True)
    if stop:
        if stop[0] == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + stop[0])
    keys = results[0].keys() if 0 in results else next(iter(results.values())).keys()
    merged = {k: np.concatenate([results[i][k] for i in range(len(bounds))]) for k in keys}
    return merged, RunInfo(len(bounds), tuple(todo), tuple(loaded))


def _settings(
    owner: str,
    mode: str,
    dt: float,
    t_transient: float,
    t_measure: float,
    section: int,
    max_points: int,
    renorm_dt: float,
    t_start: float = 0.0,
) -> _Settings:
    dt = check_positive(owner, "dt", dt)
    every = steps_of(owner, "renorm_dt", renorm_dt, dt)
    mult = every if mode != "stats" else 1
    n_tr = steps_of(owner, "t_transient", t_transient, dt, mult, allow_zero=True)
    n_me = steps_of(owner, "t_measure", t_measure, dt, mult)
    max_points = integer(f"{owner}: max_points", max_points, minimum=1)
    return _Settings(mode, float(t_start), dt, n_tr, n_me, int(section), int(max_points), every)


def _values(owner: str, name: str, values: object) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise InputError(f"{owner}: {name} must be a non-empty 1-D sequence of finite numbers, got {values!r}")
    return arr


# ----------------------------------------------------------------------------------------
# Bifurcation diagram
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BifurcationResult:
    """Max/min deflection per ``lam`` (paper Figs. 2, 5, 6, 7, 9).

    Attributes: lam (L,); w_max, w_min, w_mean (L,); peaks (L, M) local maxima of ``w``
    and section_w (L, M) ``w`` at the Poincare crossings (upward ``a_1' = 0``), NaN-padded;
    x_final (L, 2N); diverged (L,); params (lam ignored); load_factor; windows; run info.
    """

    lam: np.ndarray
    w_max: np.ndarray
    w_min: np.ndarray
    w_mean: np.ndarray
    peaks: np.ndarray
    section_w: np.ndarray
    x_final: np.ndarray
    diverged: np.ndarray
    params: PanelParams
    load_factor: float
    t_transient: float
    t_measure: float
    run: RunInfo


def bifurcation(
    params: PanelParams,
    lam: Sequence[float] | np.ndarray,
    load_factor: float = 1.0,
    t_transient: float = 300.0,
    t_measure: float = 100.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    executor: cf.Executor | None = None,
    chunk_size: int = 16,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: bool | None = None,
    max_points: int = 64,
) -> BifurcationResult:
    """Long-time max/min of ``w/h`` for each ``lam`` (other fields of ``params`` fixed).

    Each ``lam`` starts from ``x0`` (default the paper's ``a_1' = 1``) under a steady pull-up
    at ``load_factor``; the first ``t_transient`` are discarded.
    """
    owner = "bifurcation"
    lam_v = _values(owner, "lam", lam)
    if np.any(lam_v < 0):
        raise InputError(f"{owner}: lam values must be >= 0, got min {lam_v.min()!r}")
    s = _settings(owner, "stats", dt, t_transient, t_measure, params.n_modes, max_points, dt)
    plist = [replace(params, lam=float(v)) for v in lam_v]
    man = ConstantPullUp(load_factor)
    t_end = s.t_start + (s.n_transient + s.n_measure) * s.dt
    inp = pack_inputs(owner, plist, [man] * len(plist), x0, s.dt, s.t_start, t_end)
    out, info = _run(owner, inp, s, executor, chunk_size, checkpoint_dir, progress)
    return BifurcationResult(
        lam_v,
        out["w_max"],
        out["w_min"],
        out["w_mean"],
        out["peaks"],
        out["cross_w"],
        out["x_final"],
        out["done"] < s.n_transient + s.n_measure,
        params,
        float(load_factor),
        s.n_transient * s.dt,
        s.n_measure * s.dt,
        info,
    )


# ----------------------------------------------------------------------------------------
# (lam, n) maps
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LyapunovMap:
    """Largest Lyapunov exponent over a grid: lle[i, j] at (load_factor[i], lam[j])."""

    lam: np.ndarray
    load_factor: np.ndarray
    lle: np.ndarray
    params: PanelParams
    t_transient: float
    t_measure: float
    run: RunInfo


@dataclass(frozen=True, eq=False)
class ClassMap:
    """Response class over a grid: kind[i, j] indexes :data:`KINDS` (-1: diverged) at
    (load_factor[i], lam[j]); lle, n_orbits (0 if not periodic), period, w_max, w_min."""

    lam: np.ndarray
    load_factor: np.ndarray
    kind: np.ndarray
    lle: np.ndarray
    n_orbits: np.ndarray
    period: np.ndarray
    w_max: np.ndarray
    w_min: np.ndarray
    params: PanelParams
    t_transient: float
    t_measure: float
    run: RunInfo
    kinds: tuple[str, ...] = KINDS


def _grid(
    owner: str, params: PanelParams, lam: object, load_factor: object, x0: np.ndarray | None, s: _Settings
) -> tuple[np.ndarray, np.ndarray, KernelInputs]:
    lam_v = _values(owner, "lam", lam)
    n_v = _values(owner, "load_factor", load_factor)
    plist, mlist = [], []
    for n in n_v:
        for v in lam_v:
            plist.append(replace(params, lam=float(v)))
            mlist.append(ConstantPullUp(float(n)))
    t_end = s.t_start + (s.n_transient + s.n_measure) * s.dt
    return lam_v, n_v, pack_inputs(owner, plist, mlist, x0, s.dt, s.t_start, t_end)


def lle_map(
    params: PanelParams,
    lam: Sequence[float] | np.ndarray,
    load_factor: Sequence[float] | np.ndarray,
    t_transient: float = 300.0,
    t_measure: float = 300.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    executor: cf.Executor | None = None,
    chunk_size: int = 16,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: bool | None = None,
    renorm_dt: float = 0.1,
) -> LyapunovMap:
    """Largest Lyapunov exponent over the (load_factor x lam) grid (steady pull-ups)."""
    owner = "lle_map"
    s = _settings(owner, "tangent", dt, t_transient, t_measure, params.n_modes, 1, renorm_dt)
    lam_v, n_v, inp = _grid(owner, params, lam, load_factor, x0, s)
    out, info = _run(owner, inp, s, executor, chunk_size, checkpoint_dir, progress)
    return LyapunovMap(
        lam_v, n_v, out["lle"].reshape(n_v.size, lam_v.size), params, s.n_transient * s.dt, s.n_measure * s.dt, info
    )


def class_map(
    params: PanelParams,
    lam: Sequence[float] | np.ndarray,
    load_factor: Sequence[float] | np.ndarray,
    t_transient: float = 300.0,
    t_measure: float = 300.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    executor: cf.Executor | None = None,
    chunk_size: int = 16,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: bool | None = None,
    renorm_dt: float = 0.1,
    max_points: int = 256,
) -> ClassMap:
    """Response class (the rules of :mod:`flutter_gym.analysis.classify`) over the grid."""
    owner = "class_map"
    s = _settings(owner, "class", dt, t_transient, t_measure, params.n_modes, max_points, renorm_dt)
    lam_v, n_v, inp = _grid(owner, params, lam, load_factor, x0, s)
    out, info = _run(owner, inp, s, executor, chunk_size, checkpoint_dir, progress)
    shape = (n_v.size, lam_v.size)
    return ClassMap(
        lam_v,
        n_v,
        out["kind"].reshape(shape),
        out["lle"].reshape(shape),
        out["n_orbits"].reshape(shape),
        out["period"].reshape(shape),
        out["w_max"].reshape(shape),
        out["w_min"].reshape(shape),
        params,
        s.n_transient * s.dt,
        s.n_measure * s.dt,
        info,
    )


# ----------------------------------------------------------------------------------------
# Basins of attraction
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BasinMap:
    """Attractor reached from each initial state of a 2-D slice.

    Attributes:
        x_values (nx,), y_values (ny,): the slice coordinates; x_coord, y_coord: their
            state indices; base_state (2N,): the other components.
        label (ny, nx): attractor index (0 = the most frequent; -1: diverged).
        attractors (A, 3): ``(w_min, w_max, w_mean)`` of each attractor (median over its
            points); counts (A,).
        w_min, w_max, w_mean (ny, nx): the measured signatures.
    """

    x_values: np.ndarray
    y_values: np.ndarray
    x_coord: int
    y_coord: int
    base_state: np.ndarray
    label: np.ndarray
    attractors: np.ndarray
    counts: np.ndarray
    w_min: np.ndarray
    w_max: np.ndarray
    w_mean: np.ndarray
    params: PanelParams
    t_transient: float
    t_measure: float
    run: RunInfo


def label_attractors(sig: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Group signatures (B, D) into attractors: complete linkage (diameter < tol) on the
    distinct values quantised to tol/8. Returns (labels (B,), centres (A, D), counts (A,))."""
    ok = np.all(np.isfinite(sig), axis=1)
    labels = np.full(sig.shape[0], -1, dtype=np.int64)
    if not ok.any():
        return labels, np.zeros((0, sig.shape[1])), np.zeros(0, dtype=np.int64)
    q = np.round(sig[ok] / (tol / 8.0))
    keys, inv = np.unique(q, axis=0, return_inverse=True)
    inv = inv.ravel()
    if keys.shape[0] == 1:
        kl = np.ones(1, dtype=np.int64)
    else:
        kl = fcluster(linkage(keys * (tol / 8.0), method="complete"), t=tol, criterion="distance")
    raw = kl[inv] - 1
    counts = np.bincount(raw)
    order = np.argsort(-counts, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    labels[ok] = rank[raw]
    centres = np.array([np.median(sig[ok][rank[raw] == a], axis=0) for a in range(order.size)])
    return labels, centres, counts[order]


def basin_map(
    params: PanelParams,
    maneuver: Maneuver | None = None,
    x_coord: int | str = "a1",
    y_coord: int | str = "adot1",
    x_values: Sequence[float] | np.ndarray | None = None,
    y_values: Sequence[float] | np.ndarray | None = None,
    base_state: np.ndarray | None = None,
    t_transient: float = 150.0,
    t_measure: float = 50.0,
    dt: float = 1e-3,
    executor: cf.Executor | None = None,
    chunk_size: int = 256,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: bool | None = None,
    attractor_tol: float = 0.02,
) -> BasinMap:
    """Basins of attraction over the slice ``(x_coord, y_coord)`` of the initial state.

    Each grid point starts from ``base_state`` (default zeros) with the two coordinates
    replaced (default grids: 41 values over [-1.5, 1.5] for x, over [-3, 3] for y), runs
    ``t_transient + t_measure`` (default 200 tau per point), and is labelled
    by the attractor its ``(w_min, w_max, w_mean)`` over the last ``t_measure`` belongs to
    (groups of diameter below ``attractor_tol``).
    """
    owner = "basin_map"
    n = params.n_modes
    ix, iy = _coordinate_index(x_coord, n), _coordinate_index(y_coord, n)
    if ix == iy:
        raise InputError(f"{owner}: x_coord and y_coord must differ, got {x_coord!r} and {y_coord!r}")
    x_values = np.linspace(-1.5, 1.5, 41) if x_values is None else x_values
    y_values = np.linspace(-3.0, 3.0, 41) if y_values is None else y_values
    xv, yv = _values(owner, "x_values", x_values), _values(owner, "y_values", y_values)
    base = np.zeros(2 * n) if base_state is None else np.asarray(base_state, dtype=float)
    if base.shape != (2 * n,) or not np.all(np.isfinite(base)):
        raise InputError(f"{owner}: base_state must be a finite ({2 * n},) array, got shape {base.shape}")
    tol = check_positive(owner, "attractor_tol", attractor_tol)
    s = _settings(owner, "stats", dt, t_transient, t_measure, n, 1, dt)
    gx, gy = np.meshgrid(xv, yv)
    x0s = np.tile(base, (gx.size, 1))
    x0s[:, ix] = gx.ravel()
    x0s[:, iy] = gy.ravel()
    t_end = s.t_start + (s.n_transient + s.n_measure) * s.dt
    inp = pack_inputs(owner, [params], [maneuver], None, s.dt, s.t_start, t_end)
    inp = KernelInputs(
        np.repeat(inp.coefs, gx.size, 0), np.repeat(inp.kinds, gx.size, 0), np.repeat(inp.tabs, gx.size, 0), x0s, n
    )
    out, info = _run(owner, inp, s, executor, chunk_size, checkpoint_dir, progress)
    sig = np.stack([out["w_min"], out["w_max"], out["w_mean"]], axis=1)
    sig[out["done"] < s.n_transient + s.n_measure] = np.nan
    labels, centres, counts = label_attractors(sig, tol)
    shape = gx.shape
    return BasinMap(
        xv,
        yv,
        ix,
        iy,
        base,
        labels.reshape(shape),
        centres,
        counts,
        out["w_min"].reshape(shape),
        out["w_max"].reshape(shape),
        out["w_mean"].reshape(shape),
        params,
        s.n_transient * s.dt,
        s.n_measure * s.dt,
        info,
    )
