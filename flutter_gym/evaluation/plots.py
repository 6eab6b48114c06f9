"""PNG figures of ``flutter-gym evaluate`` (matplotlib, Agg; never steps an env)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .episodes import SMALL_LCO_THRESHOLD, EpisodeBatch

__all__ = ["save_evaluation_plots", "typical_lane"]


def typical_lane(batch: EpisodeBatch) -> int:
    """The lane whose return is closest to the median return."""
    r = batch.returns
    return int(np.argmin(np.abs(r - np.median(r))))


def save_evaluation_plots(
    rows: list[dict[str, Any]], batches: dict[str, EpisodeBatch], out_dir: str | Path
) -> list[str]:
    """``profiles.png`` (load factor and w/h side by side, one row per policy, the typical
    seed of the first learned policy, else of the first policy) and ``returns.png``
    (return distributions and small-LCO fractions). Returns the paths."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [r["name"] for r in rows]
    if not names:
        return []
    ref = next((r["name"] for r in rows if r["kind"] == "learned"), names[0])
    lane = typical_lane(batches[ref])
    seed = batches[ref].seeds[lane]
    paths = []

    fig, axes = plt.subplots(
        len(names), 2, figsize=(13, 2.3 * len(names) + 0.6), squeeze=False, gridspec_kw={"width_ratios": [1, 2.2]}
    )
    for i, name in enumerate(names):
        b = batches[name]
        ax_n, ax_w = axes[i]
        ax_n.plot(np.concatenate(([0.0], b.t_step)), np.concatenate(([1.0], b.load_factor[lane])), color="C0")
        ax_n.set_ylabel("load factor n")
        ax_n.set_ylim(0.8, max(2.0, np.nanmax(b.load_factor[lane]) + 0.3))
        ax_n.axvspan(b.t_step[-1] - 10.0, b.t_step[-1], color="0.92", zorder=0)
        ax_n.set_title(name, fontsize=9, loc="left")
        ax_w.plot(b.t_w, b.w[lane], lw=0.6, color="C3")
        for y in (0.365, -0.365):
            ax_w.axhline(y, color="C2", lw=0.8, ls="--")
        for y in (0.641, -0.641):
            ax_w.axhline(y, color="0.5", lw=0.8, ls=":")
        ax_w.axvspan(b.t_step[-1] - 10.0, b.t_step[-1], color="0.92", zorder=0)
        ax_w.set_ylabel("w/h at z/a = 0.75")
        amp = b.small_amplitude[lane]
        verdict = "small LCO" if amp < SMALL_LCO_THRESHOLD else "large LCO / other"
        ax_w.set_title(
            f"return {b.returns[lane]:.1f}; after 30 tau level: amplitude {amp:.3f} ({verdict})", fontsize=9, loc="left"
        )
    for ax in axes[-1]:
        ax.set_xlabel("tau (grey: coast window, n -> 1)")
    fig.suptitle(
        f"Typical episode (seed {seed}); dashed: small-cycle amplitude 0.365, dotted: large 0.641", fontsize=10
    )
    fig.tight_layout()
    p = out / "profiles.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(str(p))

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 0.5 * len(names) + 2.5), gridspec_kw={"width_ratios": [2, 1]})
    ys = np.arange(len(names))[::-1]
    for y, name in zip(ys, names):
        r = batches[name].returns
        jitter = (np.random.default_rng(0).random(r.size) - 0.5) * 0.3
        small = batches[name].small_amplitude < SMALL_LCO_THRESHOLD
        ax1.scatter(r[small], y + jitter[small], s=12, color="C2", label="ended on small LCO" if y == ys[0] else None)
        ax1.scatter(
            r[~small],
            y + jitter[~small],
            s=12,
            color="C3",
            marker="x",
            label="not on small LCO" if y == ys[0] else None,
        )
        try:
            ax1.boxplot([r], positions=[y], orientation="horizontal", widths=0.5, showfliers=False)
        except TypeError:  # matplotlib < 3.10
            ax1.boxplot([r], positions=[y], vert=False, widths=0.5, showfliers=False)
    ax1.set_yticks(ys, [n if len(n) < 48 else n[:45] + "..." for n in names], fontsize=8)
    ax1.set_xlabel("episode return")
    ax1.legend(fontsize=8, loc="lower left")
    fr = [r["small_lco_fraction"] for r in rows]
    tm = [r["turn_met_fraction"] for r in rows]
    ax2.barh(ys + 0.18, fr, height=0.35, color="C2", label="small LCO")
    ax2.barh(ys - 0.18, tm, height=0.35, color="C0", label="turn met")
    ax2.set_yticks(ys, [""] * len(ys))
    ax2.set_xlim(0, 1)
    ax2.axvline(0.8, color="C2", ls=":", lw=0.8)
    ax2.set_xlabel("fraction of episodes")
    ax2.legend(fontsize=8, loc="lower right")
    k = len(batches[names[0]].seeds)
    fig.suptitle(f"Returns on {k} held-out seeds", fontsize=10)
    fig.tight_layout()
    p = out / "returns.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(str(p))
    return paths
