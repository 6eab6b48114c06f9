"""Figures of the randomized evaluation: performance profiles and how a policy's command
adapts to the hidden context (matplotlib, Agg; never steps an env)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .randomized import ContextEpisodes

__all__ = ["performance_profile", "save_randomized_plots"]


def performance_profile(returns: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """Fraction of episodes whose task return exceeds each threshold (rliable's score
    distribution, over the episodes of one or several runs)."""
    r = np.asarray(returns, dtype=float).ravel()
    return np.array([np.mean(r > t) for t in taus])


def save_randomized_plots(
    rows: list[dict[str, Any]], eps: dict[str, ContextEpisodes], out_dir: str | Path
) -> list[str]:
    """``randomized_profiles.png`` (performance profiles of every row) and
    ``randomized_adaptation.png`` (mean commanded n over the maneuver window against lam,
    Rx/pi^2 and P, per episode, for the learned policies and the nominal-model MPC). Returns
    the paths."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    allr = np.concatenate([e.returns for e in eps.values()])
    taus = np.linspace(np.percentile(allr, 1), np.percentile(allr, 99.5), 200)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for r in rows:
        ax.plot(
            taus,
            performance_profile(eps[r["name"]].returns, taus),
            label=r["name"],
            ls="--" if r["kind"] == "scripted" else "-",
        )
    ax.set(
        xlabel="task return threshold",
        ylabel="fraction of episodes with return > threshold",
        title=f"Performance profiles, randomized task ({rows[0]['episodes']} held-out episodes)",
    )
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = out / "randomized_profiles.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(str(p))
    # the closed-loop rows: every learned policy (no family; a nominal-task one is a reference
    # here) and the nominal-model MPC; scripted profiles and the phase-timed rule carry a family
    adaptive = [r for r in rows if r.get("family") in (None, "mpc")]
    if adaptive:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
        for r in adaptive:
            e = eps[r["name"]]
            steps = e.commands.shape[1] * 2 // 3  # the maneuver window (20 of 30 tau by default)
            mean_cmd = np.nanmean(e.commands[:, :steps], axis=1)
            for j, lab in enumerate(("lambda", "Rx / pi^2", "P")):
                axes[j].scatter(e.contexts[:, j], mean_cmd, s=12, label=r["name"])
                axes[j].set_xlabel(lab)
        axes[0].set_ylabel("mean commanded n over the maneuver window")
        axes[0].legend(fontsize=7)
        fig.suptitle("How the command adapts to the hidden flight condition (one point per held-out episode)")
        fig.tight_layout()
        p = out / "randomized_adaptation.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(str(p))
    return paths
