"""The README's landing table from the committed test-split results: landing fraction, the
worst 0.5 % bin of delta, turn met, and the paired landing difference to the constant
grid-searched on training episodes and to the phase-timed rule (95 % bootstrap CI over the
same episodes). The time-delayed feedback row comes from ``results/sensor_rules.json``
(``sensor_rules.py``, the same test episodes).

    python experiments/landing/headline.py [--results experiments/landing/results/learned_test.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from flutter_gym.evaluation.landing_learned import bin_fractions, paired_difference

HERE = Path(__file__).resolve().parent
ORDER = (
    "oracle_mpc",
    "adaptive_mpc",
    "robust_mpc",
    "sensor_mpc",
    "learned:landing_dagger",
    "delayed_feedback",
    "phase_timed",
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(HERE / "results" / "learned_test.json"))
    ap.add_argument("--sensor-rules", default=str(HERE / "results" / "sensor_rules.json"))
    args = ap.parse_args()
    d = json.loads(Path(args.results).read_text())
    rows = dict(d["rows"])
    feedback = json.loads(Path(args.sensor_rules).read_text())["test"]["delayed_feedback"]
    if feedback["seeds"] != rows["test:phase_timed"]["seeds"]:
        raise SystemExit("headline.py: the sensor rules flew other episodes than the learned rows")
    rows["test:delayed_feedback"] = feedback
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


if __name__ == "__main__":
    main()
