"""Response-class map of the randomized task's context box (experiments/randomized/figures/context_map.png).

Draws contexts uniformly from the default box of PanelFlutterPullUpRandomized-v0, flies each
in level flight (n = 1) from the env's random start distribution (200 tau transient, 100 tau
measured) and prints the fraction of each class; the figure shows the classes in the
(lam, rx/pi^2) and (lam, P) planes. The task requires every class to cover >= 10 %.

    python experiments/randomized/context_map.py [--draws 1024] [--seed 0] [--out figures/context_map.png]
        [--lam-range 120 220 --rx-over-pi2-range -4 -2 --pressure-range 0 20]   # another box
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from class_map import MAP_CLASSES, response_class_map

from flutter_gym.envs.context import ContextBox


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=1024)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--load-factor", type=float, default=1.0)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "figures" / "context_map.png"))
    for name in ("lam", "rx_over_pi2", "pressure"):
        ap.add_argument(
            f"--{name.replace('_', '-')}-range",
            type=float,
            nargs=2,
            default=None,
            help=f"{name} bounds of the box (default the task's)",
        )
    args = ap.parse_args()
    box = ContextBox.from_ranges("context_map", args.lam_range, args.rx_over_pi2_range, args.pressure_range)
    t0 = time.perf_counter()
    res = response_class_map(box.low, box.high, args.draws, args.seed, args.load_factor)
    frac = res.fractions()
    print(
        json.dumps(
            {
                "box": {"lam": box.lam, "rx_over_pi2": box.rx_over_pi2, "pressure": box.pressure},
                "draws": args.draws,
                "load_factor": args.load_factor,
                "fractions": frac,
                "seconds": round(time.perf_counter() - t0, 1),
            },
            indent=1,
        )
    )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {0: "tab:green", 1: "tab:blue", 2: "tab:orange", 3: "tab:red", -1: "k"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    c = res.contexts
    for code in (0, 1, 2, 3, -1):
        m = res.codes == code
        if not np.any(m):
            continue
        label = (MAP_CLASSES[code] if code >= 0 else "diverged") + f" ({100 * np.mean(m):.0f} %)"
        axes[0].scatter(c[m, 0], c[m, 1], s=10, color=colors[code], label=label)
        axes[1].scatter(c[m, 0], c[m, 2], s=10, color=colors[code], label=label)
    axes[0].set(xlabel="lambda", ylabel="Rx / pi^2")
    axes[1].set(xlabel="lambda", ylabel="P")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"Response at n = {args.load_factor:g} from a random start, {args.draws} contexts drawn "
        "uniformly from the randomized task's box"
    )
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
