"""Figure of ``results/robustness.json``: landing fraction against delta and against the
sensor noise, one line per policy (rows that read the true state have no noise line).
Writes ``figures/robustness.png``.

    python experiments/landing/plot_robustness.py
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    rows = json.loads((HERE / "results" / "robustness.json").read_text())["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2), constrained_layout=True)
    panels = ((axes[0], "delta", "delta = lam / 150 - 1 (%)"), (axes[1], "noise", "sensor noise (obs. units)"))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    colors = plt.get_cmap("tab10")
    for ax, param, label in panels:
        for i, name in enumerate(names):
            mine = [r for r in rows if r["policy"] == name and r["param"] == param]
            if not mine:  # a row that reads the true state has no noise sweep
                continue
            x, y = zip(*sorted((r["scale"], r["landing_fraction"]) for r in mine), strict=True)
            eps = sorted({r["episodes"] for r in mine})
            ax.plot(
                [100 * v for v in x] if param == "delta" else x,
                y,
                "o-",
                color=colors(i % 10),
                label=f"{name} ({'/'.join(map(str, eps))} episodes)",
            )
        if param == "delta":
            ax.axvspan(-2, 2, color="0.9", zorder=0, label="training range")
        ax.set_xlabel(label)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("landing fraction")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8)
    out = HERE / "figures" / "robustness.png"
    out.parent.mkdir(exist_ok=True)
    fig.savefig(out, dpi=120)
    print(out)


if __name__ == "__main__":
    main()
