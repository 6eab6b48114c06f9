"""The README's landing table from the committed test-split results: landing fraction, the
worst 0.5 % bin of delta, turn met, and the paired landing difference to the constant
grid-searched on training episodes and to the phase-timed rule (95 % bootstrap CI over the
same episodes).

    python experiments/landing/headline.py [--results experiments/landing/results/learned_test.json]

It also draws ``figures/landing_test_vs_delta.png``: the landing fraction per 0.5 % bin of
delta of the table's main rows, with Wilson 95 % intervals.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from summarize import wilson

from flutter_gym.evaluation.landing_learned import bin_fractions, paired_difference

HERE = Path(__file__).resolve().parent
#: The table's rows (then every constant), best first.
ORDER = (
    "oracle_mpc",
    "adaptive_mpc",
    "robust_mpc",
    "sensor_mpc",
    "learned:landing_residual_ft1",
    "learned:landing_dagger",
    "delayed_feedback",
    "phase_timed",
)
#: Rows of the figure: the table's deployable and reference rows without the oracle and the
#: phase-timed rule, and the best constant.
FIGURE = tuple(k for k in ORDER if k not in ("oracle_mpc", "phase_timed")) + ("constant(n 2.5)",)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(HERE / "results" / "learned_test.json"))
    args = ap.parse_args()
    d = json.loads(Path(args.results).read_text())
    rows = d["rows"]
    grid = f"constant(n {float(d['grid_best_constant']):g})"
    base = rows[f"test:{grid}"]
    timed = rows["test:phase_timed"]
    keys = [f"test:{k}" for k in ORDER] + [f"test:{grid}"]
    keys += [k for k in rows if k.startswith("test:constant") and k not in keys]
    print(f"{d['task']}: {len(base['landed'])} test episodes; scripted row grid-searched on training episodes: {grid}")
    print(
        "| row | kind | observes | landed | worst 0.5 % bin | minus grid constant [95 % CI] "
        "| minus phase-timed | turn met |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for k in keys:
        r = rows[k]
        landed = np.asarray(r["landed"], dtype=float)
        worst = min(b["landing_fraction"] for b in bin_fractions(np.asarray(r["lam"]), landed) if b["episodes"])
        cells = []
        for ref in (base, timed):
            if ref is r:
                cells.append("-")
            else:
                p = paired_difference(landed, np.asarray(ref["landed"], dtype=float))
                cells.append(f"{p['mean']:+.3f} [{p['low']:+.3f}, {p['high']:+.3f}]")
        print(
            f"| {r['name']} | {r['kind']} | {r['observes']} | {landed.mean():.3f} | {worst:.2f} | {cells[0]} | "
            f"{cells[1]} | {np.mean(r['turn_met']):.3f} |"
        )
    figure(rows, HERE / "figures" / "landing_test_vs_delta.png")


def figure(rows: dict[str, dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.2), constrained_layout=True)
    for j, key in enumerate(FIGURE):
        r = rows[f"test:{key}"]
        landed = np.asarray(r["landed"], dtype=float)
        bins = [b for b in bin_fractions(np.asarray(r["lam"]), landed) if b["episodes"]]
        x = np.array([50 * (b["lo"] + b["hi"]) for b in bins]) + 0.03 * (j - len(FIGURE) / 2)
        y = np.array([b["landing_fraction"] for b in bins])
        ci = np.array([wilson(round(b["landing_fraction"] * b["episodes"]), b["episodes"]) for b in bins])
        err = [np.maximum(y - ci[:, 0], 0.0), np.maximum(ci[:, 1] - y, 0.0)]
        ax.errorbar(x, y, yerr=err, marker="o", capsize=2, label=f"{r['name']} ({r['kind']})")
    ax.set_xlabel("delta = lam / 150 - 1 (%), bins of 0.5 %")
    ax.set_ylabel("landing fraction (256 test episodes)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=7)
    ax.set_title("PanelFlutterPullUpLanding-v0: landing against delta")
    out.parent.mkdir(exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(out)


if __name__ == "__main__":
    main()
