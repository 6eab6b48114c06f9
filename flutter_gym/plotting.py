"""Matplotlib figures from analysis results (never steps an env, never simulates).

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no GUI
backend needed; save with ``fig.savefig(path)``). Matplotlib is imported inside the
functions, so importing this module is cheap and the physics never imports matplotlib.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from .analysis.poincare import _coordinate_index
from .validation import InputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .analysis.equilibria import Equilibrium
    from .analysis.poincare import PeakMap, PoincareSection
    from .analysis.spectra import PowerSpectrum
    from .analysis.sweeps import BasinMap, BifurcationResult, ClassMap, LyapunovMap
    from .simulate import Trajectory


def _figure(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (7.0, 5.0), sharex: bool = False):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    return fig, axes


# --- a single response -----------------------------------------------------------------


def plot_response(traj: Trajectory, *, title: str | None = None, tail: float = 0.25) -> Figure:
    """Time history of the sensor deflection ``w/h`` (with the load factor) and the phase
    plane ``(w, dw/dtau)`` of the last ``tail`` fraction of the run (a single trajectory)."""
    if traj.batched:
        raise InputError("plot_response needs a single trajectory, got a batch")

    fig, axes = _figure(1, 2, figsize=(11.0, 4.2))
    ax_t, ax_p = axes[0]
    ax_t.plot(traj.t, traj.w, lw=0.7, color="C0")
    ax_t.set_xlabel(r"$\tau$")
    ax_t.set_ylabel(r"$w/h$ at sensor")
    if np.ptp(traj.load_factor) > 0 or traj.load_factor[0] != 1.0:
        ax_n = ax_t.twinx()
        ax_n.plot(traj.t, traj.load_factor, lw=1.0, color="C3", alpha=0.7)
        ax_n.set_ylabel("load factor n", color="C3")
    keep = traj.t >= traj.t[0] + (1.0 - tail) * (traj.t[-1] - traj.t[0])
    ax_t.axvspan(traj.t[keep][0], traj.t[-1], color="0.9", zorder=-1)
    wdot = np.gradient(traj.w, traj.t)
    ax_p.plot(traj.w[keep], wdot[keep], lw=0.6, color="C0")
    ax_p.set_xlabel(r"$w/h$")
    ax_p.set_ylabel(r"$d(w/h)/d\tau$")
    ax_p.set_title(f"phase plane, tau >= {traj.t[keep][0]:.4g}", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


# --- equilibria and flutter -----------------------------------------------------------


def plot_equilibria(
    lam_values: Sequence[float],
    equilibria: Sequence[Sequence[Equilibrium]],
    *,
    lam_c: float | None = None,
    title: str | None = None,
) -> Figure:
    """Static equilibria vs ``lam``: sensor deflection ``w/h`` (top) and the largest real
    part of the eigenvalues (bottom); stable filled, unstable open.

    Args:
        lam_values: the ``lam`` of each entry of ``equilibria``.
        equilibria: per ``lam``, the list returned by :func:`flutter_gym.analysis.equilibria`.
        lam_c: a flutter boundary to mark (:func:`flutter_gym.flutter_boundary`).
        title: figure title.
    """
    if len(lam_values) != len(equilibria):
        raise InputError(
            f"lam_values and equilibria must have the same length, got {len(lam_values)} and {len(equilibria)}"
        )
    fig, axes = _figure(2, 1, figsize=(7.0, 6.0), sharex=True)
    ax_w, ax_m = axes[0, 0], axes[1, 0]
    for stable, style in (
        (True, dict(color="C0", marker="o", s=14, label="stable")),
        (False, dict(facecolors="none", edgecolors="C3", marker="o", s=14, label="unstable")),
    ):
        lam = [x for x, eqs in zip(lam_values, equilibria) for e in eqs if e.stable == stable]
        w = [e.w for eqs in equilibria for e in eqs if e.stable == stable]
        m = [e.max_real for eqs in equilibria for e in eqs if e.stable == stable]
        ax_w.scatter(lam, w, **style)
        ax_m.scatter(lam, m, **style)
    ax_m.axhline(0.0, color="k", lw=0.6)
    ax_m.set_yscale("symlog", linthresh=1.0)
    for ax in (ax_w, ax_m):
        if lam_c is not None:
            ax.axvline(lam_c, color="k", ls="--", lw=0.8, label=f"flutter boundary {lam_c:.1f}")
        ax.grid(alpha=0.3)
    ax_w.set_ylabel("static deflection w/h at sensor")
    ax_m.set_ylabel("max Re(eigenvalue)")
    ax_m.set_xlabel("dynamic pressure $\\lambda$")
    ax_w.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def plot_flutter_eigenvalues(
    lam_values: Sequence[float], eigenvalues: np.ndarray, *, lam_c: float | None = None, title: str | None = None
) -> Figure:
    """Frequency coalescence: ``Im(s) > 0`` (top) and ``Re(s)`` (bottom) of the linearised
    system vs ``lam`` (rows of :func:`flutter_gym.analysis.linear_eigenvalues`)."""
    eig = np.asarray(eigenvalues)
    lam = np.asarray(lam_values, dtype=float)
    if eig.ndim != 2 or eig.shape[0] != lam.size:
        raise InputError(f"eigenvalues must be (len(lam_values), 2N), got shape {eig.shape} for {lam.size} lam values")
    fig, axes = _figure(2, 1, figsize=(7.0, 6.0), sharex=True)
    ax_f, ax_r = axes[0, 0], axes[1, 0]
    lam_rep = np.repeat(lam[:, None], eig.shape[1], axis=1)
    up = eig.imag >= 0
    ax_f.scatter(lam_rep[up], eig.imag[up], s=3, color="C0")
    ax_r.scatter(lam_rep.ravel(), eig.real.ravel(), s=3, color="C1")
    ax_r.axhline(0.0, color="k", lw=0.6)
    for ax in (ax_f, ax_r):
        if lam_c is not None:
            ax.axvline(lam_c, color="k", ls="--", lw=0.8, label=f"flutter boundary {lam_c:.1f}")
        ax.grid(alpha=0.3)
    ax_f.set_ylabel("frequency Im(s)")
    ax_r.set_ylabel("growth rate Re(s)")
    ax_r.set_xlabel("dynamic pressure $\\lambda$")
    if lam_c is not None:
        ax_f.legend(loc="upper left", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def plot_flutter_boundary(
    curves: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    *,
    reference: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
    title: str | None = None,
) -> Figure:
    """Flutter boundary ``lam_c`` vs load factor ``n``: one line per label in ``curves``
    (``(load_factors, lam_c)``), with optional published points in ``reference`` drawn as
    markers in the same colour (same labels)."""
    fig, axes = _figure(figsize=(7.0, 4.5))
    ax = axes[0, 0]
    for i, (label, (n, lam)) in enumerate(curves.items()):
        ax.plot(n, lam, color=f"C{i}", marker=".", label=label)
        if reference and label in reference:
            rn, rl = reference[label]
            ax.plot(rn, rl, color=f"C{i}", ls="none", marker="x", ms=8, mew=2, label=f"{label} (paper)")
    ax.set_xlabel("load factor n")
    ax.set_ylabel("flutter boundary $\\lambda_c$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


# --- dynamics diagnostics and sweeps (flutter_gym.analysis) ---------------------------


def plot_phase_plane(
    traj: Trajectory,
    x: str = "a1",
    y: str = "adot1",
    *,
    t_min: float | None = None,
    section: PoincareSection | None = None,
    title: str | None = None,
) -> Figure:
    """Phase plane of two state coordinates ("a1".."aN", "adot1".."adotN", or "w") after
    ``t_min``, with the points of a Poincare ``section`` overlaid."""

    def coord(tr_x: np.ndarray, w: np.ndarray, name: str) -> np.ndarray:
        return w if name == "w" else tr_x[..., _coordinate_index(name, tr_x.shape[-1] // 2)]

    if traj.batched:
        raise InputError("plot_phase_plane needs a single trajectory, got a batch")
    keep = np.ones(traj.t.size, bool) if t_min is None else traj.t >= t_min
    fig, axes = _figure(figsize=(6.0, 5.0))
    ax = axes[0, 0]
    ax.plot(coord(traj.x[keep], traj.w[keep], x), coord(traj.x[keep], traj.w[keep], y), lw=0.5, color="C0")
    if section is not None and len(section):
        ax.plot(
            coord(section.x, section.w, x),
            coord(section.x, section.w, y),
            ls="none",
            marker="o",
            ms=4,
            color="C3",
            label=f"Poincare points ({len(section)})",
        )
        ax.legend(fontsize=8)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title or f"phase plane ({x}, {y})", fontsize=10)
    return fig


def plot_power_spectrum(spectrum: PowerSpectrum, *, title: str | None = None, f_max: float | None = None) -> Figure:
    """Welch PSD of ``w/h`` (log scale) with the dominant frequencies marked."""
    fig, axes = _figure(figsize=(7.0, 4.0))
    ax = axes[0, 0]
    keep = spectrum.freq > 0
    ax.semilogy(spectrum.freq[keep], spectrum.psd[keep], lw=0.8, color="C0")
    for f, pw in zip(spectrum.dominant, spectrum.dominant_power):
        ax.plot(f, pw, "v", color="C3", ms=6)
        ax.annotate(f"{f:.3g}", (f, pw), textcoords="offset points", xytext=(3, 4), fontsize=7)
    top = f_max if f_max is not None else float(spectrum.freq.max())
    ax.set_xlim(0, top)
    vis = spectrum.psd[keep & (spectrum.freq <= top)]
    if vis.size and vis.max() > 0:
        ax.set_ylim(max(float(vis[vis > 0].min()), 1e-12 * float(vis.max())), 10.0 * float(vis.max()))
    ax.set_xlabel(r"frequency (cycles per unit $\tau$)")
    ax.set_ylabel(r"PSD of $w/h$")
    ax.grid(alpha=0.3)
    ax.set_title(title or "power spectrum (Welch)", fontsize=10)
    return fig


def plot_poincare(
    section: PoincareSection, *, peaks: PeakMap | None = None, x: str = "a1", y: str = "a2", title: str | None = None
) -> Figure:
    """Poincare points in the (x, y) plane of modal amplitudes (or "w"), and, when
    ``peaks`` is given, the return map of successive maxima of ``w``."""

    def coord(name: str) -> np.ndarray:
        return section.w if name == "w" else section.x[:, _coordinate_index(name, section.x.shape[1] // 2)]

    ncols = 2 if peaks is not None else 1
    fig, axes = _figure(1, ncols, figsize=(5.5 * ncols, 4.8))
    ax = axes[0, 0]
    ax.plot(coord(x), coord(y), ls="none", marker=".", ms=3, color="C0")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    nm = section.x.shape[1] // 2
    cname = f"a{section.coordinate + 1}" if section.coordinate < nm else f"a{section.coordinate - nm + 1}'"
    ax.set_title(
        f"Poincare section {cname} = {section.level:g} ({section.direction}), {len(section)} points", fontsize=9
    )
    if peaks is not None:
        ax2 = axes[0, 1]
        xs, ys = peaks.return_map
        ax2.plot(xs, ys, ls="none", marker=".", ms=3, color="C1")
        lo = float(min(xs.min(), ys.min())) if xs.size else 0.0
        hi = float(max(xs.max(), ys.max())) if xs.size else 1.0
        ax2.plot([lo, hi], [lo, hi], color="0.7", lw=0.7)
        ax2.set_xlabel(r"$w_k$ (local maximum)")
        ax2.set_ylabel(r"$w_{k+1}$")
        ax2.set_title("peak return map", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_bifurcation(result: BifurcationResult, *, title: str | None = None, show_peaks: bool = True) -> Figure:
    """Max/min of ``w/h`` vs ``lam`` (the paper's Figs. 2, 5-7, 9), with every local maximum
    of ``w`` in the measured window as dots (period-k cycles show k dots, chaos a cloud)."""
    fig, axes = _figure(figsize=(7.5, 4.8))
    ax = axes[0, 0]
    if show_peaks:
        lam = np.repeat(result.lam[:, None], result.peaks.shape[1], axis=1)
        ax.plot(lam.ravel(), result.peaks.ravel(), ls="none", marker=".", ms=1.5, color="0.55", label="local maxima")
    ax.plot(result.lam, result.w_max, color="C0", lw=1.2, label="max w/h")
    ax.plot(result.lam, result.w_min, color="C3", lw=1.2, label="min w/h")
    ax.set_xlabel(r"dynamic pressure $\lambda$")
    ax.set_ylabel(r"$w/h$ at sensor")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    p = result.params
    ax.set_title(
        title or f"n = {result.load_factor:g}, Rx = {p.rx / np.pi**2:.3g} pi^2, P = {p.pressure:g}", fontsize=10
    )
    return fig


def _grid_edges(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate(([2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]))


def plot_lyapunov_map(lmap: LyapunovMap, *, title: str | None = None, vmax: float | None = None) -> Figure:
    """Largest Lyapunov exponent over (lam, n): diverging colours centred on 0."""
    from matplotlib.colors import TwoSlopeNorm

    fig, axes = _figure(figsize=(7.5, 5.0))
    ax = axes[0, 0]
    lle = np.asarray(lmap.lle, dtype=float)
    top = vmax if vmax is not None else max(float(np.nanmax(np.abs(lle))), 1e-3)
    low = min(float(np.nanmin(lle)), -1e-3)
    mesh = ax.pcolormesh(
        _grid_edges(lmap.lam),
        _grid_edges(lmap.load_factor),
        lle,
        cmap="RdBu_r",
        norm=TwoSlopeNorm(0.0, vmin=max(low, -top), vmax=top),
    )
    fig.colorbar(mesh, ax=ax, label=r"largest Lyapunov exponent (per unit $\tau$)")
    ax.set_xlabel(r"dynamic pressure $\lambda$")
    ax.set_ylabel("load factor n")
    ax.set_title(title or "largest Lyapunov exponent", fontsize=10)
    return fig


def plot_class_map(cmap_: ClassMap, *, title: str | None = None, annotate_orbits: bool = True) -> Figure:
    """Response class over (lam, n); periodic cells carry their number of orbits."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    colours = ["0.2", "#4c72b0", "#55a868", "#dd8452", "#c44e52"]  # diverged, fp, periodic, qp, chaotic
    labels = ["diverged", *cmap_.kinds]
    fig, axes = _figure(figsize=(8.0, 5.0))
    ax = axes[0, 0]
    ax.pcolormesh(
        _grid_edges(cmap_.lam),
        _grid_edges(cmap_.load_factor),
        cmap_.kind,
        cmap=ListedColormap(colours),
        norm=BoundaryNorm(np.arange(-1.5, 4.5), 5),
    )
    if annotate_orbits and cmap_.kind.size <= 900:
        for i, n in enumerate(cmap_.load_factor):
            for j, lam in enumerate(cmap_.lam):
                if cmap_.kind[i, j] == 1:
                    ax.text(lam, n, str(int(cmap_.n_orbits[i, j])), ha="center", va="center", fontsize=6, color="white")
    present = sorted(set(int(k) for k in np.unique(cmap_.kind)))
    ax.legend(
        handles=[Patch(color=colours[k + 1], label=labels[k + 1]) for k in present],
        fontsize=8,
        loc="upper right",
        framealpha=0.8,
    )
    ax.set_xlabel(r"dynamic pressure $\lambda$")
    ax.set_ylabel("load factor n")
    ax.set_title(title or "response class (numbers: orbits of periodic responses)", fontsize=10)
    return fig


def plot_basin_map(bmap: BasinMap, *, title: str | None = None, max_attractors: int = 8) -> Figure:
    """Basins of attraction over the 2-D slice of initial states, one colour per attractor
    (legend: its max ``w/h``); grey for the attractors beyond ``max_attractors``."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    names = [f"a{i + 1}" for i in range(bmap.base_state.size // 2)]
    names += [f"adot{i + 1}" for i in range(bmap.base_state.size // 2)]
    k = min(bmap.attractors.shape[0], max_attractors)
    lab = np.where(bmap.label >= k, k, bmap.label)
    colours = ["black"] + [f"C{i}" for i in range(k)] + ["0.6"]
    fig, axes = _figure(figsize=(7.0, 5.5))
    ax = axes[0, 0]
    ax.pcolormesh(
        _grid_edges(bmap.x_values),
        _grid_edges(bmap.y_values),
        lab,
        cmap=ListedColormap(colours),
        norm=BoundaryNorm(np.arange(-1.5, k + 1.5), k + 2),
    )
    total = max(int(bmap.counts.sum()), 1)
    handles = [
        Patch(color=f"C{i}", label=f"max w/h = {bmap.attractors[i, 1]:.3f} ({bmap.counts[i] / total:.0%})")
        for i in range(k)
    ]
    ax.legend(handles=handles, fontsize=8, loc="upper right", framealpha=0.85)
    ax.set_xlabel(f"initial {names[bmap.x_coord]}")
    ax.set_ylabel(f"initial {names[bmap.y_coord]}")
    ax.set_title(title or f"basins of attraction ({bmap.label.size} initial states)", fontsize=10)
    return fig
