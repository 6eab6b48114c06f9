"""Reproduce Sipcic & Morino (1991), Figs. 2-10, from the flutter_gym API.

Writes ``figNN*.png``, ``results.json`` (every number of the report) and ``REPORT.md``
(rendered from it by :mod:`flutter_gym.paper.report`) into ``--out`` (default
``./out/paper``); ``--update-report`` writes into the committed ``docs/paper/`` of a
source checkout instead.

    flutter-gym reproduce                        # everything (prints its total time)
    flutter-gym reproduce --figure 5             # one figure (merged into the out dir's results.json)
    flutter-gym reproduce --figure beyond        # the class map and the basin maps
    flutter-gym reproduce --update-report        # rewrite docs/paper/ (source checkout)
    python -m flutter_gym.paper.reproduce ...    # the same, without the CLI

Windows (dimensionless tau, RK4 dt = 1e-3, the paper's x0 a_1' = 1 unless stated):

- bifurcation diagrams (Figs. 2, 5, 6, 7, 9): transient 400, measure 50. The slowest
  approach to a limit cycle is near the onset, at a rate ~ the linear growth rate there; the
  onset estimate fitted to these diagrams uses only points well above it (see ``_onset_fit``).
- response classes (Figs. 3, 4, 8, 10): transient 1000, measure 2000 (Benettin LLE + Poincare
  orbit count, :mod:`flutter_gym.analysis.classify` rules); the n scan around 1.28: 500 + 1000;
  the figures show the last 30 tau.
- class map: transient 300, measure 300; basin maps: transient 150, measure 50 (defaults of
  :func:`flutter_gym.analysis.basin_map`, checked against 300 + 100 at the base state).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import multiprocessing
import os
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np

import flutter_gym as fg
from flutter_gym import plotting
from flutter_gym.analysis import (
    basin_map,
    bifurcation,
    class_map,
    equilibria,
    poincare_section,
    power_spectrum,
)
from flutter_gym.analysis.classify import KINDS
from flutter_gym.paper import add_arguments, continuation, output_dir, report
from flutter_gym.paths import PAPER_OUT_DIR
from flutter_gym.simulate import default_initial_state

#: Output directory of the current run (set by :func:`main`).
OUT: Path = PAPER_OUT_DIR
PI = math.pi
BASE = fg.PanelParams(lam=150.0, rx=-3.0 * PI**2)

BIF_TRANSIENT, BIF_MEASURE = 400.0, 50.0
CLS_TRANSIENT, CLS_MEASURE = 1000.0, 2000.0
MAP_TRANSIENT, MAP_MEASURE = 300.0, 300.0
NEAR_TRANSIENT, NEAR_MEASURE = 500.0, 1000.0

#: The paper's flutter boundaries: (key, figure, params, load factor, value).
PAPER_LAM_C = [
    ("P0_n1", 5, fg.PanelParams(), 1.0, 342.2),
    ("P0_n3", 5, fg.PanelParams(), 3.0, 359.5),
    ("P30_n3", 6, fg.PanelParams(pressure=30.0), 3.0, 346.0),
    ("P60_n3", 6, fg.PanelParams(pressure=60.0), 3.0, 341.7),
    ("P60_n1", 7, fg.PanelParams(pressure=60.0), 1.0, 361.0),
    ("P60_n2", 7, fg.PanelParams(pressure=60.0), 2.0, 353.0),
    ("Rx1.5_n1", 9, fg.PanelParams(rx=-1.5 * PI**2), 1.0, 228.0),
    ("Rx1.5_n2", 9, fg.PanelParams(rx=-1.5 * PI**2), 2.0, 230.0),
    ("Rx1.5_n3", 9, fg.PanelParams(rx=-1.5 * PI**2), 3.0, 233.0),
]


_POOL: cf.ProcessPoolExecutor | None = None


def _init_worker() -> None:
    numba.set_num_threads(1)


def pool() -> cf.ProcessPoolExecutor:
    """One process per core for the whole run (lanes of a sweep, single classify calls)."""
    global _POOL
    if _POOL is None:
        _POOL = cf.ProcessPoolExecutor(
            max_workers=os.cpu_count() or 1, initializer=_init_worker, mp_context=multiprocessing.get_context("spawn")
        )
    return _POOL


def _classify_task(p: fg.PanelParams, man: fg.Maneuver | None, x0: np.ndarray | None) -> dict:
    return _response_dict(fg.classify(p, man, t_transient=CLS_TRANSIENT, t_measure=CLS_MEASURE, x0=x0))


def classify_many(jobs: list[tuple]) -> list[dict]:
    """fg.classify over (params, maneuver, x0) jobs, one per process (windows CLS_*)."""
    futs = [pool().submit(_classify_task, *job) for job in jobs]
    return [f.result() for f in futs]


def _figure(nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = (7.5, 4.8)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _save(fig, name: str) -> str:
    fig.savefig(OUT / name, dpi=110)
    print(f"  wrote {name}")
    return name


def _case(p: fg.PanelParams, n: float) -> str:
    parts = [f"P={p.pressure:g}", f"Rx={p.rx / PI**2:g}pi^2" if p.rx else "Rx=0", f"n={n:g}"]
    return ", ".join(parts)


def _response_dict(r: fg.Response) -> dict:
    return {
        "kind": r.kind,
        "lle": r.lle,
        "n_orbits": r.n_orbits,
        "period": r.period,
        "w_min": r.w_min,
        "w_max": r.w_max,
        "w_mean": r.w_mean,
        "t_transient": r.t_transient,
        "t_measure": r.t_measure,
    }


def _classify(p: fg.PanelParams, man: fg.Maneuver | None, x0: np.ndarray | None = None) -> dict:
    return classify_many([(p, man, x0)])[0]


def _onset_fit(lam: np.ndarray, w_max: np.ndarray, w_min: np.ndarray, lam_c: float) -> dict:
    """Onset read off a simulated bifurcation diagram, as the paper did: near a supercritical
    Hopf point the cycle's amplitude A = (w_max - w_min)/2 grows like sqrt(lam - lam_c), so
    a straight line through A^2 over lam_c + 4 .. lam_c + 30 (points whose transient has died)
    meets A^2 = 0 at the simulation's onset. ``lam_c`` (the eigenvalue boundary) only picks
    the window."""
    amp = 0.5 * (w_max - w_min)
    sel = (lam >= lam_c + 4.0) & (lam <= lam_c + 30.0) & np.isfinite(amp)
    slope, icpt = np.polyfit(lam[sel], amp[sel] ** 2, 1)
    return {
        "lam_onset": float(-icpt / slope),
        "points": int(sel.sum()),
        "first_lam_above_0.01": float(lam[np.argmax((amp > 0.01) & (lam > lam_c - 20))]),
    }


def _bif_pair(p: fg.PanelParams, lam: np.ndarray, n: float, x0: np.ndarray | None = None):
    return bifurcation(
        p,
        lam=lam,
        load_factor=n,
        t_transient=BIF_TRANSIENT,
        t_measure=BIF_MEASURE,
        x0=x0,
        progress=False,
        executor=pool(),
        chunk_size=8,
    )


def _plot_bifs(
    curves: list[tuple[str, object]],
    marks: list[tuple[str, float, float | None]],
    title: str,
    xlabel: str = r"dynamic pressure $\lambda$",
):
    """Several bifurcation diagrams (max and min of w/h) on one axis; marks: (label, ours, paper)."""
    fig, axes = _figure(figsize=(8.0, 5.0))
    ax = axes[0, 0]
    for i, (label, b) in enumerate(curves):
        c = f"C{i}"
        ax.plot(b.lam, b.w_max, color=c, lw=1.3, label=label)
        ax.plot(b.lam, b.w_min, color=c, lw=1.3, ls="--")
    for i, (_label, ours, paper) in enumerate(marks):
        c = f"C{i}"
        if ours is not None:
            ax.axvline(ours, color=c, lw=0.7, ls=":")
        if paper is not None:
            ax.plot([paper], [0.0], marker="x", color=c, ms=9, mew=2, ls="none")
    ax.plot([], [], "kx", ms=8, mew=2, label=r"paper $\lambda_c$")
    ax.plot([], [], "k:", lw=0.7, label=r"ours $\lambda_c$ (eigenvalues)")
    ax.plot([], [], "k--", lw=1.0, label="min w/h (solid: max)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$w/h$ at $z/a = 0.75$ (max, min over the last 50 $\tau$)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title, fontsize=10)
    return fig


# ------------------------------------------------------------------------------------------
# Fig. 2: convergence in the number of modes
# ------------------------------------------------------------------------------------------


def fig2(res: dict) -> None:
    lam = np.arange(200.0, 602.0, 10.0)
    curves, out = [], {}
    for n_modes in (2, 4, 6, 8):
        p = fg.PanelParams(n_modes=n_modes)
        b = _bif_pair(p, lam, 2.0)
        curves.append((f"{n_modes} modes, n = 2", b))
        out[f"n2_m{n_modes}"] = {
            "lam_c": fg.flutter_boundary(p, 2.0),
            "w_max": b.w_max.tolist(),
            "w_min": b.w_min.tolist(),
        }
    for n_modes in (2, 4, 6):
        p = fg.PanelParams(n_modes=n_modes)
        b = _bif_pair(p, lam, 1.0)
        curves.append((f"{n_modes} modes, n = 1", b))
        out[f"n1_m{n_modes}"] = {
            "lam_c": fg.flutter_boundary(p, 1.0),
            "w_max": b.w_max.tolist(),
            "w_min": b.w_min.tolist(),
        }
    fig, axes = _figure(figsize=(8.0, 5.0))
    ax = axes[0, 0]
    for i, (label, b) in enumerate(curves):
        ls = "-" if "n = 2" in label else "-."
        ax.plot(
            b.lam, 0.5 * (b.w_max - b.w_min), color=f"C{i}", ls=ls, lw=1.3, label=label, marker="." if i == 3 else None
        )
    ax.set_xlabel(r"dynamic pressure $\lambda$")
    ax.set_ylabel(r"limit-cycle amplitude $(w_{max} - w_{min})/2$ at $z/a = 0.75$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Fig. 2: convergence in the number of modes (P = 0, Rx = 0)", fontsize=10)
    _save(fig, "fig02_convergence.png")

    def amp(a: str) -> np.ndarray:
        return 0.5 * (np.array(out[a]["w_max"]) - np.array(out[a]["w_min"]))

    def diff(a: str, b: str) -> float:
        return float(np.max(np.abs(amp(a) - amp(b))))

    amp8 = float(np.max(amp("n2_m8")))
    res["fig2"] = {
        "lam": lam.tolist(),
        "lam_c_n2": {m: out[f"n2_m{m}"]["lam_c"] for m in (2, 4, 6, 8)},
        "lam_c_n1": {m: out[f"n1_m{m}"]["lam_c"] for m in (2, 4, 6)},
        "max_diff_6_8": diff("n2_m6", "n2_m8"),
        "max_diff_4_8": diff("n2_m4", "n2_m8"),
        "max_diff_2_8": diff("n2_m2", "n2_m8"),
        "max_diff_n1_2_6": diff("n1_m2", "n1_m6"),
        "max_diff_n1_4_6": diff("n1_m4", "n1_m6"),
        "amp8_max": amp8,
        "curves": out,
    }


# ------------------------------------------------------------------------------------------
# Fig. 3: phase planes and spectra at lam = 150, Rx = -3 pi^2
# ------------------------------------------------------------------------------------------

FIG3 = [
    ("a", 1.0, "periodic, three orbits (vibration about up- and down-buckled states, snap-through)"),
    ("b", 1.28, "chaotic (judged from phase plane and spectrum)"),
    ("c", 3.0, "fixed point, all motion ceases"),
    ("d", 1.67, "periodic; vibration about the up-buckled state suppressed"),
]


def _response_figure(traj: fg.Trajectory, t_min: float, title: str, n_show: float = 30.0):
    """Time history (last n_show tau), phase plane (w, dw/dtau) with Poincare points, spectrum."""
    fig, axes = _figure(1, 3, figsize=(14.0, 4.0))
    ax_t, ax_p, ax_s = axes[0]
    keep = traj.t >= traj.t[-1] - n_show
    ax_t.plot(traj.t[keep], traj.w[keep], lw=0.8)
    ax_t.set_xlabel(r"$\tau$")
    ax_t.set_ylabel(r"$w/h$")
    ax_t.set_title(f"time history, last {n_show:g} tau", fontsize=9)
    sel = traj.t >= t_min
    wdot = np.gradient(traj.w, traj.t)
    ax_p.plot(traj.w[sel], wdot[sel], lw=0.3)
    sec = poincare_section(traj, "adot1", 0.0, "up", t_min=t_min)
    ax_p.plot(
        sec.w, np.interp(sec.t, traj.t, wdot), "o", ms=3, color="C3", label=f"Poincare points a1'=0 up ({len(sec)})"
    )
    ax_p.legend(fontsize=7, loc="upper right")
    ax_p.set_xlabel(r"$w/h$")
    ax_p.set_ylabel(r"$d(w/h)/d\tau$")
    ax_p.set_title(f"phase plane, tau >= {t_min:g}", fontsize=9)
    if np.ptp(traj.w[sel]) > 1e-6:
        ps = power_spectrum(traj, t_min=t_min, nperseg=8192)
        k = ps.freq > 0
        ax_s.semilogy(ps.freq[k], ps.psd[k], lw=0.7)
        ax_s.set_xlim(0, 8)
        top = ps.psd[k & (ps.freq <= 8)].max()
        ax_s.set_ylim(top * 1e-9, top * 10)
    else:
        ax_s.text(0.5, 0.5, "no motion (fixed point)", ha="center", transform=ax_s.transAxes)
    ax_s.set_xlabel(r"frequency (cycles per unit $\tau$)")
    ax_s.set_ylabel("PSD of w/h")
    ax_s.set_title("power spectrum (Welch)", fontsize=9)
    fig.suptitle(title, fontsize=10)
    return fig


def fig3(res: dict) -> None:
    t_end, t_min = 400.0, 200.0
    trajs = fg.simulate([BASE] * 4, [fg.ConstantPullUp(n) for _, n, _ in FIG3], t_end=t_end, record_dt=0.005)
    cm = class_map(
        BASE,
        lam=[150.0],
        load_factor=[n for _, n, _ in FIG3],
        t_transient=CLS_TRANSIENT,
        t_measure=CLS_MEASURE,
        progress=False,
        executor=pool(),
        chunk_size=1,
    )
    out = {}
    for i, (tag, n, paper) in enumerate(FIG3):
        kind = "diverged" if cm.kind[i, 0] < 0 else KINDS[cm.kind[i, 0]]
        r = {
            "n": n,
            "paper": paper,
            "kind": kind,
            "lle": float(cm.lle[i, 0]),
            "n_orbits": int(cm.n_orbits[i, 0]),
            "period": float(cm.period[i, 0]),
            "w_min": float(cm.w_min[i, 0]),
            "w_max": float(cm.w_max[i, 0]),
        }
        tr = fg.Trajectory(trajs.t, trajs.a[i], trajs.adot[i], trajs.w[i], trajs.load_factor[i], False, math.nan)
        orb = f", {r['n_orbits']} orbits, period {r['period']:.3f}" if kind == "periodic" else ""
        fig = _response_figure(
            tr,
            t_min,
            f"Fig. 3{tag}: lam = 150, Rx = -3 pi^2, n = {n:g} from a1' = 1 -- "
            f"ours: {kind}{orb}, LLE = {r['lle']:+.4f} (paper: {paper})",
        )
        _save(fig, f"fig03{tag}_n{str(n).replace('.', 'p')}.png")
        out[tag] = r
    # is n = 1.28 chaos or a long periodic orbit? LLE over the same window at neighbouring n
    near = np.round(np.arange(1.20, 1.361, 0.02), 4)
    cm2 = class_map(
        BASE,
        lam=[150.0],
        load_factor=near,
        t_transient=NEAR_TRANSIENT,
        t_measure=NEAR_MEASURE,
        progress=False,
        executor=pool(),
        chunk_size=1,
    )
    out["near_1p28"] = {
        "n": near.tolist(),
        "windows": [NEAR_TRANSIENT, NEAR_MEASURE],
        "lle": cm2.lle[:, 0].tolist(),
        "kind": [KINDS[k] if k >= 0 else "diverged" for k in cm2.kind[:, 0]],
        "n_orbits": cm2.n_orbits[:, 0].tolist(),
    }
    # n = 3: the fixed point exists and is stable; is it reached from the equilibrium's neighbourhood?
    eqs = equilibria(BASE, 3.0)
    stable = [e for e in eqs if e.stable]
    out["n3_equilibria"] = [{"w": e.w, "stable": e.stable, "max_real": e.max_real} for e in eqs]
    out["n3_lam_c"] = fg.flutter_boundary(BASE, 3.0)
    if stable:
        x0 = np.concatenate([stable[0].a, np.zeros(BASE.n_modes)])
        x0[BASE.n_modes] = 0.05
        out["n3_from_near_equilibrium"] = _classify(BASE, fg.ConstantPullUp(3.0), x0)
    res["fig3"] = out


# ------------------------------------------------------------------------------------------
# Fig. 4: the "new limit cycle" at Rx = -4 pi^2, lam 119.275 - 120.496
# ------------------------------------------------------------------------------------------


def fig4(res: dict) -> None:
    p = fg.PanelParams(lam=119.5, rx=-4.0 * PI**2)
    traj = fg.simulate(p, None, t_end=400.0, record_dt=0.005)
    r = _classify(p, None)
    fig = _response_figure(
        traj,
        200.0,
        f"Fig. 4: n = 1, lam = 119.5, Rx = -4 pi^2 from a1' = 1 -- ours: {r['kind']}, "
        f"LLE = {r['lle']:+.3f} (paper: a new type of limit cycle)",
    )
    _save(fig, "fig04_new_limit_cycle.png")
    lam_c = fg.flutter_boundary(p, 1.0)
    lam = np.round(np.arange(100.0, 140.01, 0.25), 3)
    b = _bif_pair(p, lam, 1.0)
    window = np.round(np.array([119.275, 119.5, 120.0, 120.496]), 3)
    lam_fine = np.round(np.arange(np.floor(lam_c * 10) / 10 - 0.3, np.floor(lam_c * 10) / 10 + 1.21, 0.1), 3)
    lam_hi = np.round(np.arange(136.0, 140.01, 0.5), 3)
    lams = np.concatenate([window, lam_fine, lam_hi])
    cm = class_map(
        p,
        lam=lams,
        load_factor=[1.0],
        t_transient=MAP_TRANSIENT,
        t_measure=MAP_MEASURE,
        progress=False,
        executor=pool(),
        chunk_size=1,
    )
    kinds = [KINDS[k] if k >= 0 else "diverged" for k in cm.kind[0]]
    # the same window from the small initial state a1' = 0.05
    x0s = np.zeros(2 * p.n_modes)
    x0s[p.n_modes] = 0.05
    cm_s = class_map(
        p,
        lam=window,
        load_factor=[1.0],
        t_transient=MAP_TRANSIENT,
        t_measure=MAP_MEASURE,
        x0=x0s,
        progress=False,
        executor=pool(),
        chunk_size=1,
    )
    fig = plotting.plot_bifurcation(
        b,
        title="Fig. 4 context: n = 1, Rx = -4 pi^2, from a1' = 1 "
        f"(ours lam_c = {lam_c:.2f}; paper's window 119.275-120.496 shaded)",
    )
    ax = fig.axes[0]
    ax.axvspan(119.275, 120.496, color="C2", alpha=0.25)
    ax.axvline(lam_c, color="k", ls=":", lw=0.8)
    _save(fig, "fig04b_bifurcation_rx4.png")
    nw = len(window)
    nf = nw + len(lam_fine)
    res["fig4"] = {
        "response_119p5": r,
        "lam_c": lam_c,
        "window": {
            "lam": window.tolist(),
            "kind": kinds[:nw],
            "lle": cm.lle[0, :nw].tolist(),
            "w_max": cm.w_max[0, :nw].tolist(),
        },
        "window_small_x0": {
            "kind": [KINDS[k] if k >= 0 else "diverged" for k in cm_s.kind[0]],
            "lle": cm_s.lle[0].tolist(),
            "n_orbits": cm_s.n_orbits[0].tolist(),
            "w_max": cm_s.w_max[0].tolist(),
        },
        "onset_scan": {
            "lam": lam_fine.tolist(),
            "kind": kinds[nw:nf],
            "lle": cm.lle[0, nw:nf].tolist(),
            "n_orbits": cm.n_orbits[0, nw:nf].tolist(),
            "w_max": cm.w_max[0, nw:nf].tolist(),
            "w_min": cm.w_min[0, nw:nf].tolist(),
        },
        "high_scan": {
            "lam": lam_hi.tolist(),
            "kind": kinds[nf:],
            "lle": cm.lle[0, nf:].tolist(),
            "n_orbits": cm.n_orbits[0, nf:].tolist(),
            "w_max": cm.w_max[0, nf:].tolist(),
            "w_min": cm.w_min[0, nf:].tolist(),
        },
    }
    # fraction of the scanned lam in (lam_c, 140] whose peaks fill a band (distinct maxima > 8)
    amp_band = [np.unique(np.round(pk[np.isfinite(pk)], 3)).size for pk in b.peaks]
    above = lam > lam_c
    res["fig4"]["many_peaks_fraction_above_lam_c"] = float(np.mean(np.array(amp_band)[above] > 8))


# ------------------------------------------------------------------------------------------
# Figs. 5, 6, 7, 9: max/min deflection vs lam, and the flutter boundaries
# ------------------------------------------------------------------------------------------


def _lam_c_row(res: dict, key: str) -> dict:
    """The row of ``key`` in res["lam_c"], with the paper's value and our eigenvalue boundary."""
    (case,) = [c for c in PAPER_LAM_C if c[0] == key]
    _, fig_no, p, n, paper = case
    row = res.setdefault("lam_c", {}).setdefault(key, {})
    row.update({"case": _case(p, n), "figure": fig_no, "paper": paper, "ours": fg.flutter_boundary(p, n)})
    return row


def _bif_figure(
    res: dict,
    figure: int,
    lam: np.ndarray,
    cases: list[tuple[str, fg.PanelParams, float]],
    title: str,
    name: str,
    mirror: bool = False,
) -> None:
    curves, marks = [], []
    for key, p, n in cases:
        row = _lam_c_row(res, key)
        b = _bif_pair(p, lam, n)
        row["sim_onset"] = _onset_fit(b.lam, b.w_max, b.w_min, row["ours"])
        curves.append((_case(p, n), b))
        marks.append((_case(p, n), row["ours"], row["paper"]))
        row["w_max_at"] = {f"{x:g}": float(b.w_max[np.argmin(np.abs(lam - x))]) for x in (lam[0], lam[-1])}
    fig = _plot_bifs(curves, marks, title)
    if mirror:
        ax = fig.axes[0]
        x0 = np.zeros(2 * cases[0][1].n_modes)
        x0[cases[0][1].n_modes] = -1.0
        for i, (key, p, n) in enumerate(cases):
            b = _bif_pair(p, lam, n, x0=x0)
            ax.plot(b.lam, b.w_max, color=f"C{i}", lw=0.9, alpha=0.6, ls=(0, (1, 1)))
            ax.plot(b.lam, b.w_min, color=f"C{i}", lw=0.9, alpha=0.6, ls=(0, (1, 1)))
            b0 = curves[i][1]
            up = ((b.w_min > 0.1) | (b0.w_min > 0.1)) & (lam < 150.0)
            res["lam_c"][key]["upper_buckled_until"] = float(lam[up].max()) if up.any() else None
        ax.plot([], [], color="0.4", ls=(0, (1, 1)), label="from a1' = -1 (other buckled branch)")
        ax.legend(fontsize=8, loc="best")
    _save(fig, name)


def fig5(res: dict) -> None:
    _bif_figure(
        res,
        5,
        np.arange(300.0, 421.0, 2.0),
        [("P0_n1", fg.PanelParams(), 1.0), ("P0_n3", fg.PanelParams(), 3.0)],
        "Fig. 5: effect of the load factor (P = 0, Rx = 0)",
        "fig05_load_factor.png",
    )


def fig6(res: dict) -> None:
    cases = [
        ("P0_n3", fg.PanelParams(), 3.0),
        ("P30_n3", fg.PanelParams(pressure=30.0), 3.0),
        ("P60_n3", fg.PanelParams(pressure=60.0), 3.0),
    ]
    _bif_figure(
        res, 6, np.arange(300.0, 421.0, 2.0), cases, "Fig. 6: static pressure at n = 3 (Rx = 0)", "fig06_pressure.png"
    )
    # why lam_c(P) at n = 3 is not monotone: the pull-up enters the static problem only as an
    # extra pressure, so lam_c is (to 1e-5) a function of the net load |P - c (n - 1) lam|
    p = fg.PanelParams()
    c = coefficients_ratio(p)
    eq = []
    for key, pp, n, paper in [(k, pr, nn, v) for k, _, pr, nn, v in PAPER_LAM_C if k.startswith("P")]:
        lam_c = fg.flutter_boundary(pp, n)
        p_net = pp.pressure - c * (n - 1.0) * lam_c
        lam_equiv = fg.flutter_boundary(replace(pp, pressure=abs(p_net)), 1.0)
        eq.append(
            {
                "key": key,
                "P": pp.pressure,
                "n": n,
                "paper": paper,
                "ours": lam_c,
                "p_net": p_net,
                "lam_c_level_flight_at_net": lam_equiv,
            }
        )
    res["equivalent_pressure"] = {"c_per_lam": c, "c_at_345": c * 345.0, "rows": eq}


def coefficients_ratio(p: fg.PanelParams) -> float:
    """``(beta/mu)(a/h) ag/v0^2``: the pressure equivalent of (n - 1) per unit lam (v_r = -this p_r/P)."""
    return p.beta / p.mu / p.h_over_a * p.ag_over_v0sq


def fig7(res: dict) -> None:
    cases = [("P60_n1", fg.PanelParams(pressure=60.0), 1.0), ("P60_n2", fg.PanelParams(pressure=60.0), 2.0)]
    _bif_figure(
        res,
        7,
        np.arange(300.0, 421.0, 2.0),
        cases,
        "Fig. 7: load factor at P = 60 (Rx = 0)",
        "fig07_pressure_maneuver.png",
    )


def fig9(res: dict) -> None:
    p = fg.PanelParams(rx=-1.5 * PI**2)
    cases = [("Rx1.5_n1", p, 1.0), ("Rx1.5_n2", p, 2.0), ("Rx1.5_n3", p, 3.0)]
    _bif_figure(
        res,
        9,
        np.arange(2.0, 302.0, 3.0),
        cases,
        "Fig. 9: load factor at Rx = -1.5 pi^2 (P = 0); dotted: from a1' = -1",
        "fig09_inplane.png",
        mirror=True,
    )


# ------------------------------------------------------------------------------------------
# Fig. 8: time responses at lam = 355, P = 60
# ------------------------------------------------------------------------------------------


def fig8(res: dict) -> None:
    p = fg.PanelParams(lam=355.0, pressure=60.0)
    mans = [fg.ConstantPullUp(1.0), fg.ConstantPullUp(2.0)]
    tr = fg.simulate([p, p], mans, t_end=300.0, record_dt=0.01)
    out = {f"n{n:g}": _classify(p, m) for n, m in zip((1.0, 2.0), mans)}
    fig, axes = _figure(2, 2, figsize=(12.0, 6.0))
    for i, n in enumerate((1.0, 2.0)):
        r = out[f"n{n:g}"]
        ax = axes[i, 0]
        ax.plot(tr.t, tr.w[i], lw=0.6)
        ax.set_ylabel(r"$w/h$")
        ax.set_title(
            f"n = {n:g}: ours {r['kind']} (LLE {r['lle']:+.3f}); paper: "
            f"{'fixed point' if n == 1 else 'simple periodic'}",
            fontsize=9,
        )
        ax = axes[i, 1]
        keep = tr.t >= 290.0
        ax.plot(tr.t[keep], tr.w[i, keep], lw=0.9)
        if np.ptp(tr.w[i, keep]) < 1e-6:
            mid = float(np.mean(tr.w[i, keep]))
            ax.set_ylim(mid - 0.15, mid + 0.15)
            ax.ticklabel_format(useOffset=False, axis="y")
        ax.set_title("last 10 tau", fontsize=9)
    for ax in axes[1]:
        ax.set_xlabel(r"dimensionless time $\tau$")
    fig.suptitle("Fig. 8: lam = 355, Rx = 0, P = 60 from a1' = 1", fontsize=10)
    _save(fig, "fig08_time_response.png")
    res["fig8"] = out


# ------------------------------------------------------------------------------------------
# Fig. 10: constant and sinusoidal pull-ups at lam = 150, Rx = -3 pi^2
# ------------------------------------------------------------------------------------------

SMALL_X0 = 0.05
PULSE_DURATIONS = (1.0, 2.0, 5.0, 10.0, 20.0)
N_PHASES = 16
LARGE_THRESHOLD = 0.5  # max |w/h| over the last 20 tau: the large cycle has 0.641, the small 0.365


def _small_cycle_states(k: int) -> tuple[np.ndarray, dict]:
    """k states equally spaced in time along one period of the small simple-harmonic cycle."""
    x0 = np.zeros(2 * BASE.n_modes)
    x0[BASE.n_modes] = SMALL_X0
    r = _classify(BASE, None, x0)
    settle = fg.simulate(BASE, None, t_end=300.0, x0=x0, record_dt=1.0)
    one = fg.simulate(BASE, None, t_end=300.0 + r["period"] + 0.01, t_start=300.0, x0=settle.x[-1])
    idx = np.round(np.arange(k) * r["period"] / k / 1e-3).astype(int)
    return one.x[idx], r


def fig10(res: dict) -> None:
    out: dict = {}
    # a: level flight from the paper's x0 (large three-orbit cycle) and from a1' = 0.05 (small)
    x_small, r_small = _small_cycle_states(N_PHASES)
    out["a_paper_x0"] = _classify(BASE, None)
    out["a_small_x0"] = r_small
    out["b_n2"] = _classify(BASE, fg.ConstantPullUp(2.0))
    out["b_n2_from_small"] = _classify(BASE, fg.ConstantPullUp(2.0), x_small[0])
    tr = fg.simulate(
        [BASE, BASE], None, t_end=300.0, x0=np.stack([default_initial_state(6), x_small[0]]), record_dt=0.005
    )
    for _tag, i, r in (("a", 1, r_small), ("a_paper", 0, out["a_paper_x0"])):
        t1 = fg.Trajectory(tr.t, tr.a[i], tr.adot[i], tr.w[i], tr.load_factor[i], False, math.nan)
        lbl = "from a state on the small cycle (a1' = 0.05 settled)" if i else "from the paper's a1' = 1"
        orb = f"{r['n_orbits']} orbit(s), " if r["kind"] == "periodic" else ""
        name = "fig10a_level_flight.png" if i else "fig10a_level_flight_paper_x0.png"
        _save(
            _response_figure(
                t1,
                100.0,
                f"Fig. 10a: n = 1, lam = 150, Rx = -3 pi^2 {lbl} -- ours: {r['kind']}, {orb}"
                f"max w/h {r['w_max']:.3f} (paper: simple harmonic)",
            ),
            name,
        )
    trb = fg.simulate(BASE, fg.ConstantPullUp(2.0), t_end=300.0, record_dt=0.005)
    rb = out["b_n2"]
    _save(
        _response_figure(
            trb,
            100.0,
            f"Fig. 10b: constant pull-up n = 2 from a1' = 1 -- ours: {rb['kind']}, "
            f"{rb['n_orbits']} orbits (paper: limit cycle with two orbits)",
        ),
        "fig10b_constant_pullup.png",
    )
    # c: half-sine pull-ups of amplitude n = 2 started from 16 phases of the small cycle
    t_after = 200.0
    x0s, mans, tags = [], [], []
    for d in PULSE_DURATIONS:
        for k in range(N_PHASES):
            x0s.append(x_small[k])
            mans.append(fg.SinusoidalPullUp(2.0, 0.0, d))
            tags.append((d, k))
    rec = 0.05
    t_end = max(PULSE_DURATIONS) + t_after
    batch = fg.simulate([BASE] * len(x0s), mans, t_end=t_end, x0=np.array(x0s), record_dt=rec)
    last = batch.t >= t_end - 20.0
    # each lane's own end time: the pulse end + t_after (later records are also level flight)
    wmax = np.max(np.abs(batch.w[:, last]), axis=1)
    large = wmax > LARGE_THRESHOLD
    frac = {f"{d:g}": float(np.mean(large[[i for i, (dd, _) in enumerate(tags) if dd == d]])) for d in PULSE_DURATIONS}
    end_states = np.array([batch.x[i, round(d / rec)] for i, (d, _) in enumerate(tags)])
    out["c_fraction_to_large"] = frac
    out["c_fraction_all"] = float(np.mean(large))
    out["c_n_phases"] = N_PHASES
    out["c_n_runs"] = len(tags)
    out["c_wmax_levels"] = sorted({round(float(v), 3) for v in wmax})
    d_rep = 10.0
    k_rep = next((k for i, (d, k) in enumerate(tags) if d == d_rep and large[i]), None)
    out["c_representative"] = {"duration": d_rep, "phase_index": k_rep}
    if k_rep is not None:
        man = fg.SinusoidalPullUp(2.0, 0.0, d_rep)
        trc = fg.simulate(BASE, man, t_end=d_rep + t_after, x0=x_small[k_rep], record_dt=0.005)
        out["c_after"] = _classify(BASE, None, trc.x[-1])
        fig, axes = _figure(2, 2, figsize=(13.0, 7.0))
        ax = axes[0, 0]
        keep = trc.t <= 40.0
        ax.plot(trc.t[keep], trc.w[keep], lw=0.6)
        ax2 = ax.twinx()
        ax2.plot(trc.t[keep], trc.load_factor[keep], color="C3", lw=1.0)
        ax2.set_ylabel("load factor n", color="C3")
        ax.set_xlabel(r"$\tau$")
        ax.set_ylabel(r"$w/h$")
        ax.set_title(f"half-sine pull-up, amplitude n = 2, 0 < tau < {d_rep:g}, from the small cycle", fontsize=9)
        wdot = np.gradient(trc.w, trc.t)
        ax = axes[0, 1]
        before = tr.t >= 250.0
        wd_small = np.gradient(tr.w[1], tr.t)
        ax.plot(tr.w[1, before], wd_small[before], lw=0.8, color="C0", label="before: small cycle")
        after = trc.t >= trc.t[-1] - 50.0
        ax.plot(trc.w[after], wdot[after], lw=0.4, color="C1", label="after the pull-up")
        ax.set_xlabel(r"$w/h$")
        ax.set_ylabel(r"$d(w/h)/d\tau$")
        ax.legend(fontsize=8)
        ax.set_title(
            f"phase plane: after the pull-up {out['c_after']['kind']}, {out['c_after']['n_orbits']} orbits, "
            f"max w/h {out['c_after']['w_max']:.3f}",
            fontsize=9,
        )
        ax = axes[1, 0]
        for d in PULSE_DURATIONS:
            sel = [i for i, (dd, _) in enumerate(tags) if dd == d]
            ax.plot(np.arange(N_PHASES) / N_PHASES, wmax[sel], "o-", ms=4, label=f"D = {d:g}")
        ax.axhline(LARGE_THRESHOLD, color="k", lw=0.6, ls=":")
        ax.set_xlabel("phase of the small cycle when the pull-up starts (fraction of a period)")
        ax.set_ylabel(rf"max $|w/h|$ over $\tau$ = {t_end - 20:g}..{t_end:g}")
        ax.legend(fontsize=7, ncol=3)
        ax.set_title("where the half-sine pull-ups of duration D leave the panel", fontsize=9)
        ax = axes[1, 1]
        ax.bar([f"{d:g}" for d in PULSE_DURATIONS], [frac[f"{d:g}"] for d in PULSE_DURATIONS], color="C1")
        ax.set_xlabel("pull-up duration D (tau)")
        ax.set_ylabel("fraction ending on the large 3-orbit cycle")
        ax.set_ylim(0, 1)
        fig.suptitle(
            "Fig. 10c: time-dependent pull-up at lam = 150, Rx = -3 pi^2 (paper: the panel ends on a "
            "three-orbit cycle)",
            fontsize=10,
        )
        _save(fig, "fig10c_sinusoidal_pullup.png")
        res["_fig10_rep"] = {"x0": x_small[k_rep].tolist(), "end": trc.x[round(d_rep / 0.005)].tolist()}
    res["_fig10_ends"] = {"x": end_states.tolist(), "large": large.tolist(), "tags": tags}
    res["fig10"] = out


# ------------------------------------------------------------------------------------------
# Beyond the paper: class map over (lam, n), basin maps
# ------------------------------------------------------------------------------------------


def _mark_and_move_legend(fig, stars: tuple[float, ...] = (1.0, 1.28, 1.67)) -> None:
    ax = fig.axes[0]
    for n_p in stars:
        ax.plot([150.0], [n_p], marker="*", ms=12, color="yellow", mec="k", ls="none")
    leg = ax.get_legend()
    if leg is not None:
        handles = leg.legend_handles
        labels = [t.get_text() for t in leg.get_texts()]
        leg.remove()
        ax.legend(handles, labels, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _second_legend(ax, **kw) -> None:
    """A legend for the markers added to a basin map, keeping the attractor legend."""
    old = ax.get_legend()
    if old is not None:
        ax.add_artist(old)
    ax.legend(handles=[h for h in ax.get_lines() if not h.get_label().startswith("_")], **kw)


def _nearest_chaos(cm, lam0: float, n0: float) -> float | None:
    """Distance in lam (n scaled by 100: 0.01 in n ~ 1 in lam) to the nearest chaotic cell."""
    ii, jj = np.nonzero(cm.kind == 3)
    if ii.size == 0:
        return None
    return float(np.min(np.hypot(cm.lam[jj] - lam0, 100.0 * (cm.load_factor[ii] - n0))))


def beyond(res: dict) -> None:
    lam = np.arange(130.0, 170.01, 4.0)
    nn = np.round(np.arange(1.0, 2.001, 0.1), 3)
    cm = class_map(
        BASE,
        lam=lam,
        load_factor=nn,
        t_transient=MAP_TRANSIENT,
        t_measure=MAP_MEASURE,
        progress=False,
        executor=pool(),
        chunk_size=1,
    )
    fig = plotting.plot_class_map(
        cm,
        title=f"Response class, Rx = -3 pi^2, P = 0, from a1' = 1 "
        f"(transient {MAP_TRANSIENT:g}, measure {MAP_MEASURE:g} tau)",
    )
    _mark_and_move_legend(fig)
    _save(fig, "beyond_class_map.png")
    counts = {KINDS[k] if k >= 0 else "diverged": int(np.sum(cm.kind == k)) for k in range(-1, 4)}
    res["class_map"] = {
        "lam": lam.tolist(),
        "n": nn.tolist(),
        "counts": counts,
        "total": int(cm.kind.size),
        "lle_max": float(np.nanmax(cm.lle)),
        "chaotic_cells": [
            [float(nn[i]), float(lam[j]), float(cm.lle[i, j])] for i, j in zip(*np.nonzero(cm.kind == 3))
        ],
    }
    # zoom around the paper's "chaotic" point (150, 1.28)
    lz = np.arange(145.0, 155.01, 1.0)
    nz = np.round(np.arange(1.22, 1.341, 0.02), 3)
    cz = class_map(
        BASE,
        lam=lz,
        load_factor=nz,
        t_transient=MAP_TRANSIENT,
        t_measure=MAP_MEASURE,
        progress=False,
        executor=pool(),
        chunk_size=1,
    )
    fig = plotting.plot_class_map(cz, title="Zoom around the paper's n = 1.28, lam = 150 (star)")
    _mark_and_move_legend(fig, stars=(1.28,))
    _save(fig, "beyond_class_map_zoom.png")
    res["class_map_zoom"] = {
        "lam": lz.tolist(),
        "n": nz.tolist(),
        "total": int(cz.kind.size),
        "counts": {KINDS[k]: int(np.sum(cz.kind == k)) for k in range(4)},
        "chaotic_cells": [[float(nz[i]), float(lz[j]), float(cz.lle[i, j])] for i, j in zip(*np.nonzero(cz.kind == 3))],
        "nearest_chaos_distance_lam": _nearest_chaos(cz, 150.0, 1.28),
    }
    # basin map over (a1, adot1), other components zero
    xs, ys = np.linspace(-1.5, 1.5, 61), np.linspace(-3.0, 3.0, 61)
    bm = basin_map(BASE, None, "a1", "adot1", xs, ys, progress=False, executor=pool(), chunk_size=64)
    fig = plotting.plot_basin_map(
        bm, title="Basins, lam = 150, Rx = -3 pi^2, n = 1: initial (a1, a1'), other components 0"
    )
    ax = fig.axes[0]
    ax.plot([0.0], [1.0], "w*", ms=14, mec="k", label="paper's x0 (a1' = 1)")
    ax.plot([0.0], [SMALL_X0], "wo", ms=8, mec="k", label=f"a1' = {SMALL_X0}")
    _second_legend(ax, fontsize=8, loc="lower left", framealpha=0.85)
    _save(fig, "beyond_basin_level_flight.png")
    att = bm.attractors
    lab_paper = int(bm.label[np.argmin(np.abs(ys - 1.0)), np.argmin(np.abs(xs))])
    res["basin"] = {
        "grid": [int(xs.size), int(ys.size)],
        "attractor_w_max": att[:, 1].tolist(),
        "attractor_w_min": att[:, 0].tolist(),
        "fractions": (bm.counts / bm.counts.sum()).tolist(),
        "paper_x0_attractor_w_max": float(att[lab_paper, 1]),
    }
    # check of the window: 300 + 100 tau at a coarse sub-grid gives the same labels
    bm_chk = basin_map(
        BASE,
        None,
        "a1",
        "adot1",
        xs[::6],
        ys[::6],
        t_transient=300.0,
        t_measure=100.0,
        progress=False,
        executor=pool(),
        chunk_size=16,
    )
    same = np.mean(np.isclose(bm_chk.w_max, bm.w_max[::6, ::6], atol=0.02))
    res["basin"]["window_check_agreement"] = float(same)
    res["basin"]["check_grid"] = [int(bm_chk.x_values.size), int(bm_chk.y_values.size)]
    res["basin"]["check_windows"] = [300.0, 100.0]
    # slice through the state at the end of the representative pull-up (Fig. 10c)
    rep = res.get("_fig10_rep")
    if rep is not None:
        end = np.array(rep["end"])
        bx = np.linspace(end[0] - 1.0, end[0] + 1.0, 41)
        by = np.linspace(end[6] - 2.0, end[6] + 2.0, 41)
        bm2 = basin_map(
            BASE, None, "a1", "adot1", bx, by, base_state=end, progress=False, executor=pool(), chunk_size=64
        )
        fig = plotting.plot_basin_map(
            bm2, title="Basins (n = 1), (a1, a1') slice through the state at the end of the Fig. 10c pull-up"
        )
        ax = fig.axes[0]
        ax.plot([end[0]], [end[6]], "w*", ms=14, mec="k", label="end of the pull-up (in this slice)")
        ax.set_xlim(bx[0], bx[-1])
        ax.set_ylim(by[0], by[-1])
        _second_legend(ax, fontsize=7, loc="lower left", framealpha=0.85)
        _save(fig, "beyond_basin_after_pullup.png")
        lab_end = int(bm2.label[20, 20])
        res["basin"]["after_pullup"] = {
            "attractor_w_max": bm2.attractors[:, 1].tolist(),
            "fractions": (bm2.counts / bm2.counts.sum()).tolist(),
            "end_state_attractor_w_max": float(bm2.attractors[lab_end, 1]),
        }
    # end-of-pulse states of all Fig. 10c runs, projected on the level-flight slice
    ends = res.get("_fig10_ends")
    if ends is not None:
        fig = plotting.plot_basin_map(
            bm, title=f"End-of-pull-up states ({len(ends['x'])} runs of Fig. 10c) projected on the (a1, a1') slice"
        )
        ax = fig.axes[0]
        x = np.array(ends["x"])
        lg = np.array(ends["large"], bool)
        ax.plot(x[lg, 0], x[lg, 6], "w^", ms=5, mec="k", label="ended on the large cycle")
        ax.plot(x[~lg, 0], x[~lg, 6], "ko", ms=4, mfc="none", label="ended on the small cycle")
        ax.set_xlim(xs[0] - 0.025, xs[-1] + 0.025)
        ax.set_ylim(ys[0] - 0.05, ys[-1] + 0.05)
        _second_legend(ax, fontsize=7, loc="lower left", framealpha=0.85)
        _save(fig, "beyond_basin_pullup_ends.png")
        # how often the projection's basin label predicts the true outcome
        ix = np.clip(np.searchsorted(xs, x[:, 0]), 0, xs.size - 1)
        iy = np.clip(np.searchsorted(ys, x[:, 6]), 0, ys.size - 1)
        inside = (np.abs(x[:, 0]) <= 1.5) & (np.abs(x[:, 6]) <= 3.0)
        big = int(np.argmax(att[:, 1]))
        pred = bm.label[iy, ix] == big
        res["basin"]["projection_predicts_outcome"] = (
            float(np.mean(pred[inside] == lg[inside])) if inside.any() else None
        )
        res["basin"]["projection_inside"] = int(inside.sum())


# ------------------------------------------------------------------------------------------


def continuation_step(res: dict) -> None:
    """Periodic orbits and their continuation (:mod:`flutter_gym.paper.continuation`)."""
    continuation.run(res.setdefault("continuation", {}), OUT)


STEPS = {
    "2": fig2,
    "3": fig3,
    "4": fig4,
    "5": fig5,
    "6": fig6,
    "7": fig7,
    "8": fig8,
    "9": fig9,
    "10": fig10,
    "beyond": beyond,
    "continuation": continuation_step,
}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def extra(res: dict) -> None:
    """Damping conventions at the base flutter case (why lam_c can differ from the paper's)."""
    p = fg.PanelParams()
    res["damping"] = {
        "paper": fg.flutter_boundary(p),
        "high_mach": fg.flutter_boundary(replace(p, damping="high_mach")),
        "factor_printed": (p.mach**2 - 2.0) / (p.mach**2 - 1.0),
    }

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res["damping"]["signed"] = fg.flutter_boundary(replace(p, damping="signed"))


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m flutter_gym.paper.reproduce", description=__doc__.splitlines()[0])
    add_arguments(ap)
    return ap


def main(argv: list[str] | None = None) -> int:
    global OUT
    args = build_parser().parse_args(argv)
    try:
        OUT = output_dir(args.out, args.update_report)
    except ValueError as err:
        print(f"reproduce: {err}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    RESULTS = OUT / "results.json"
    print(f"reproduce: writing into {OUT}", flush=True)
    t0 = time.perf_counter()
    res: dict = json.loads(RESULTS.read_text()) if RESULTS.exists() and args.figure else {}
    todo = args.figure or list(STEPS)
    if "beyond" in todo and "10" not in todo and "_fig10_rep" not in res:
        todo = ["10", *todo]
    timings = res.get("timings_s", {})
    for key in todo:
        t1 = time.perf_counter()
        print(f"figure {key} ...", flush=True)
        STEPS[key](res)
        timings[key] = time.perf_counter() - t1
        print(f"  {timings[key]:.1f} s", flush=True)
    if not args.figure or "5" in todo:
        extra(res)
    res["timings_s"] = timings
    total = time.perf_counter() - t0
    if not args.figure:
        res["full_run"] = {
            "total_s": total,
            "timings_s": dict(timings),
            "cpus": os.cpu_count(),
            "load_average_1min_end": os.getloadavg()[0],
        }
    res["windows"] = {
        "bifurcation": [BIF_TRANSIENT, BIF_MEASURE],
        "classify": [CLS_TRANSIENT, CLS_MEASURE],
        "class_map": [MAP_TRANSIENT, MAP_MEASURE],
        "basin": [150.0, 50.0],
        "dt": 1e-3,
    }
    RESULTS.write_text(json.dumps(_jsonable(res), indent=1))
    print(f"  wrote {RESULTS.name}")
    missing = [k for k in STEPS if k not in timings]
    if not args.no_report and missing:
        print(f"  REPORT.md not rendered: {RESULTS} lacks figures {missing} (run them into this directory)")
    elif not args.no_report:
        (OUT / "REPORT.md").write_text(report.render(json.loads(RESULTS.read_text())))
        print("  wrote REPORT.md")
    if _POOL is not None:
        _POOL.shutdown()
    print(f"reproduce: total {total:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
