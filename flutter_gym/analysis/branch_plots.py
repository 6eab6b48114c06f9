"""Plots of periodic-orbit branches, alone or over a brute-force bifurcation diagram.

Stable orbits are drawn solid, unstable ones dashed; bifurcations are marked (fold: circle,
branch point: diamond, period doubling: square, torus: triangle, Hopf: star).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..params import coefficients
from ..validation import InputError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .continuation import OrbitBranch
    from .sweeps import BifurcationResult

__all__ = ["plot_branch", "plot_branches", "overlay_branches"]

_MARKERS = {"fold": "o", "branch_point": "D", "period_doubling": "s", "torus": "^", "hopf": "*"}
_LABELS = {
    "lam": r"dynamic pressure $\lambda$",
    "rx": r"in-plane load $R_x$",
    "pressure": "static pressure P",
    "load_factor": "load factor n",
}


def _split(branch: OrbitBranch, y: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """Pieces ``(x, y, stable)`` of a branch, cut where the stability changes: at the located
    bifurcation between the two points when there is one, else half-way."""
    x, st = branch.values, branch.stable
    at = {int(b["index"]): float(b["value"]) for b in branch.bifurcation_points if b["kind"] != "hopf"}
    pieces, start = [], 0
    xs, ys = [x[0]], [y[0]]
    for i in range(1, x.size):
        if st[i] != st[i - 1]:
            xc = at.get(i - 1, 0.5 * (x[i - 1] + x[i]))
            frac = 0.5 if x[i] == x[i - 1] else min(max((xc - x[i - 1]) / (x[i] - x[i - 1]), 0.0), 1.0)
            yc = y[i - 1] + frac * (y[i] - y[i - 1])
            pieces.append((np.array(xs + [xc]), np.array(ys + [yc]), bool(st[start])))
            xs, ys, start = [xc], [yc], i
        xs.append(x[i])
        ys.append(y[i])
    pieces.append((np.array(xs), np.array(ys), bool(st[start])))
    return pieces


def plot_branch(
    ax: Axes,
    branch: OrbitBranch,
    *,
    quantity: str = "w_max",
    color: str = "k",
    label: str | None = None,
    both: bool = True,
    lw: float = 1.4,
) -> None:
    """Draw one branch on ``ax``: ``quantity`` (``"w_max"``, ``"amplitude"``, ``"period"``)
    against the parameter; with ``both`` and ``quantity="w_max"`` also ``w_min``."""
    if quantity not in ("w_max", "amplitude", "period"):
        raise InputError(f"plot_branch: quantity must be 'w_max', 'amplitude' or 'period', got {quantity!r}")
    ys = [getattr(branch, quantity)]
    if quantity == "w_max" and both:
        ys.append(branch.w_min)
    first = True
    for y in ys:
        for px, py, st in _split(branch, y):
            ax.plot(px, py, color=color, lw=lw, ls="-" if st else "--", label=(label if first else None))
            first = False
    sensor = coefficients(branch.params).sensor
    n = branch.params.n_modes
    for info in branch.bifurcation_points:
        if quantity == "period":
            yy = [info["period"]]
        elif quantity == "amplitude":
            yy = [info["amplitude"]]
        elif info["kind"] == "hopf":
            yy = [float(sensor @ np.asarray(info["x0"])[:n])]  # the equilibrium's w
        else:
            yy = _extremes_near(branch, info, both)
        for y in yy:
            ax.plot(
                [info["value"]],
                [y],
                ls="none",
                marker=_MARKERS.get(info["kind"], "x"),
                ms=6,
                mfc="none",
                mec=color,
                mew=1.3,
            )
    if branch.hopf is not None and quantity != "period":
        w_eq = 0.5 * (branch.w_max[0] + branch.w_min[0]) if quantity == "w_max" else 0.0
        ax.plot([branch.hopf[0]], [w_eq], ls="none", marker="*", ms=8, mfc="none", mec=color)


def _extremes_near(branch: OrbitBranch, info: dict, both: bool) -> list[float]:
    i = min(int(info["index"]), len(branch) - 1)
    j = min(i + 1, len(branch) - 1)
    w_max = 0.5 * (branch.w_max[i] + branch.w_max[j])
    w_min = 0.5 * (branch.w_min[i] + branch.w_min[j])
    return [w_max, w_min] if both else [w_max]


def _legend_kinds(ax: Axes, branches: Sequence[OrbitBranch]) -> None:
    kinds = sorted({b["kind"] for br in branches for b in br.bifurcation_points})
    for k in kinds:
        ax.plot([], [], ls="none", marker=_MARKERS.get(k, "x"), mfc="none", mec="k", label=k.replace("_", " "))
    ax.plot([], [], color="k", ls="-", label="stable orbit")
    ax.plot([], [], color="k", ls="--", label="unstable orbit")


def plot_branches(
    branches: Sequence[OrbitBranch],
    *,
    quantity: str = "w_max",
    labels: Sequence[str] | None = None,
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Several branches in one figure (colours C0, C1, ...)."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    else:
        root = ax.get_figure(root=True)
        if root is None:
            raise InputError("plot_branches: ax must belong to a figure")
        fig = root
    for i, br in enumerate(branches):
        plot_branch(ax, br, quantity=quantity, color=f"C{i}", label=None if labels is None else labels[i])
    _legend_kinds(ax, branches)
    if branches:
        ax.set_xlabel(_LABELS.get(branches[0].parameter, branches[0].parameter))
    ylabels = {"w_max": r"max / min $w/h$ at sensor", "amplitude": r"max $|w/h|$", "period": r"period ($\tau$)"}
    ax.set_ylabel(ylabels[quantity])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def overlay_branches(
    result: BifurcationResult,
    branches: Sequence[OrbitBranch],
    *,
    labels: Sequence[str] | None = None,
    title: str | None = None,
    extra: Sequence[BifurcationResult] = (),
) -> Figure:
    """A brute-force bifurcation diagram (``flutter_gym.analysis.bifurcation``: local maxima
    of ``w`` as grey dots, max/min as thin lines) with ``lam`` branches drawn over it.
    ``extra`` diagrams (e.g. from other initial states) are drawn in lighter grey."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 5.0), constrained_layout=True)
    for k, res in enumerate([result, *extra]):
        grey = "0.55" if k == 0 else "0.75"
        lam = np.repeat(res.lam[:, None], res.peaks.shape[1], axis=1)
        ax.plot(
            lam.ravel(),
            res.peaks.ravel(),
            ls="none",
            marker=".",
            ms=1.5,
            color=grey,
            label="simulation: local maxima of w" if k == 0 else None,
        )
        ax.plot(res.lam, res.w_max, color=grey, lw=0.6)
        ax.plot(res.lam, res.w_min, color=grey, lw=0.6)
    plot_branches(branches, labels=labels, ax=ax)
    p = result.params
    ax.set_title(
        title or f"n = {result.load_factor:g}, Rx = {p.rx / np.pi**2:.3g} pi^2, P = {p.pressure:g}", fontsize=10
    )
    return fig
