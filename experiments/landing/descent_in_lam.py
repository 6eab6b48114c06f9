"""How finely a fixed descent's landing depends on ``lam``, once the phase is forgotten.

Every episode flies ``n = 4`` until tau = 14: the panel settles on the buckled equilibrium, so
the state at the start of the descent depends on ``lam`` alone (not on the start's phase).
Then one of 45 descents: down at the g-onset limit to ``n_a``, hold ``t_a``, down to level
flight at ``r_b`` per tau (the coast window then flies level). Each descent is flown at every
``lam`` of a grid over the landing task's box (noise-free sensors, the task's judge), and the
script reports, per grid, the share of ``lam`` with some landing descent and the lengths of the
runs of consecutive grid points on which one descent keeps landing.

    NUMBA_NUM_THREADS=1 python experiments/landing/descent_in_lam.py
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "descent_in_lam.json"
SETTLE_N, SETTLE_T = 4.0, 14.0
DESCENTS = list(itertools.product((2.9, 2.7, 2.5, 2.3, 2.1), (0.0, 2.0, 5.0), (0.365, 0.2, 0.1)))
#: (first lam, last lam, spacing): the whole box, and a tenth of a per cent of it finely.
GRIDS = ((147.0, 153.0, 0.05), (150.0, 150.4, 0.005))


def landed_at(lam: float) -> np.ndarray:
    """Which of the descents land at ``lam`` (P,)."""
    p = len(DESCENTS)
    n_a, t_a, r_b = (np.array(col) for col in zip(*DESCENTS, strict=True))
    env = PanelFlutterPullUpLandingVectorEnv(p, lam_range=[lam, lam], sensor_noise=0.0)
    cfg = env.cfg
    env.reset(seed=0)
    rate = cfg.rate_per_tau
    t_down = SETTLE_T + (SETTLE_N - n_a) / rate
    for k in range(cfg.episode_steps):
        t = k * cfg.control_interval
        n = np.where(
            t < SETTLE_T,
            SETTLE_N,
            np.where(
                t < t_down,
                SETTLE_N - rate * (t - SETTLE_T),
                np.where(t < t_down + t_a, n_a, np.maximum(1.0, n_a - r_b * (t - t_down - t_a))),
            ),
        )
        _, _, term, trunc, info = env.step(cfg.action_of(n).reshape(p, 1).astype(np.float32))
        if (term | trunc).all():
            return np.asarray(info["landed"], dtype=bool)
    raise RuntimeError("descent_in_lam: the episodes did not end")


def run_lengths(x: np.ndarray) -> list[int]:
    """Lengths of the runs of True in ``x``."""
    out, c = [], 0
    for v in x:
        if v:
            c += 1
        elif c:
            out.append(c)
            c = 0
    return out + ([c] if c else [])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help="results file (JSON)")
    args = ap.parse_args()
    rows = []
    for lo, hi, step in GRIDS:
        t0 = time.perf_counter()
        lams = np.round(np.arange(lo, hi + 1e-9, step), 4)
        res = np.array([landed_at(float(lam)) for lam in lams])
        runs = [r for j in range(res.shape[1]) for r in run_lengths(res[:, j])]
        counts = np.bincount(runs).tolist() if runs else []
        row = {
            "lam": [lo, hi, step],
            "points": len(lams),
            "some_descent_lands": float(res.any(axis=1).mean()),
            "best_descent": list(DESCENTS[int(np.argmax(res.mean(axis=0)))]),
            "best_descent_lands": float(res.mean(axis=0).max()),
            "run_length_counts": counts,
            "seconds": time.perf_counter() - t0,
            "landed": res.astype(int).tolist(),
        }
        rows.append(row)
        print(
            f"lam {lo:g}..{hi:g} step {step:g} ({len(lams)} points, {row['seconds']:.0f} s): some descent lands at "
            f"{row['some_descent_lands']:.2f} of them; the best one descent at {row['best_descent_lands']:.2f}; "
            f"runs of consecutive landing points (length: count) "
            + ", ".join(f"{i}: {c}" for i, c in enumerate(counts) if c)
        )
    args.out.write_text(json.dumps({"descents": DESCENTS, "grids": rows}, indent=1))
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
