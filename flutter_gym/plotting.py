"""Matplotlib figures from analysis results (never steps an env, never simulates).

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no GUI
backend needed; save with ``fig.savefig(path)``). Matplotlib is imported inside the
functions, so importing this module is cheap and the physics never imports matplotlib.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .analysis.equilibria import Equilibrium
    from .simulate import Trajectory


def _figure(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (7.0, 5.0),
            sharex: bool = False):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    return fig, axes


# --- a single response -----------------------------------------------------------------


def plot_response(traj: "Trajectory", *, title: str | None = None, tail: float = 0.25) -> "Figure":
    """Time history of the sensor deflection ``w/h`` (with the load factor) and the phase
    plane ``(w, dw/dtau)`` of the last ``tail`` fraction of the run (a single trajectory)."""
    if traj.batched:
        raise ValueError("plot_response needs a single trajectory, got a batch")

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


def plot_equilibria(lam_values: Sequence[float], equilibria: Sequence[Sequence["Equilibrium"]], *,
                    lam_c: float | None = None, title: str | None = None) -> "Figure":
    """Static equilibria vs ``lam``: sensor deflection ``w/h`` (top) and the largest real
    part of the eigenvalues (bottom); stable filled, unstable open.

    Args:
        lam_values: the ``lam`` of each entry of ``equilibria``.
        equilibria: per ``lam``, the list returned by :func:`flutter_gym.analysis.equilibria`.
        lam_c: a flutter boundary to mark (:func:`flutter_gym.flutter_boundary`).
        title: figure title.
    """
    if len(lam_values) != len(equilibria):
        raise ValueError(f"lam_values and equilibria must have the same length, got "
                         f"{len(lam_values)} and {len(equilibria)}")
    fig, axes = _figure(2, 1, figsize=(7.0, 6.0), sharex=True)
    ax_w, ax_m = axes[0, 0], axes[1, 0]
    for stable, style in ((True, dict(color="C0", marker="o", s=14, label="stable")),
                          (False, dict(facecolors="none", edgecolors="C3", marker="o", s=14, label="unstable"))):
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


def plot_flutter_eigenvalues(lam_values: Sequence[float], eigenvalues: np.ndarray, *,
                             lam_c: float | None = None, title: str | None = None) -> "Figure":
    """Frequency coalescence: ``Im(s) > 0`` (top) and ``Re(s)`` (bottom) of the linearised
    system vs ``lam`` (rows of :func:`flutter_gym.analysis.linear_eigenvalues`)."""
    eig = np.asarray(eigenvalues)
    lam = np.asarray(lam_values, dtype=float)
    if eig.ndim != 2 or eig.shape[0] != lam.size:
        raise ValueError(f"eigenvalues must be (len(lam_values), 2N), got shape {eig.shape} for {lam.size} lam values")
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


def plot_flutter_boundary(curves: Mapping[str, tuple[Sequence[float], Sequence[float]]], *,
                          reference: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
                          title: str | None = None) -> "Figure":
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
