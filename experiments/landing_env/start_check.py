"""Does PanelFlutterPullUpLanding-v0 start on the large limit cycle of the drawn condition, at
a uniformly random phase?

For each lam range, K episodes of the native vector env are reset (seeded), then flown 5 tau
in level flight: the amplitude max |w/h| at the sensor over those 5 tau must lie in the large
cycle's band (the small cycle's is about 0.37; the judge's threshold is 0.5). The phase: the
state's first return (0.6-0.76 tau after the start, recorded every 1e-3 tau) gives the period;
the time to that period's largest w, over the period, is uniform on [0, 1) for a uniform
phase (Kolmogorov-Smirnov p-value).

    python experiments/landing_env/start_check.py [--episodes 512] [--seed 1000]
Writes experiments/landing_env/results/start_check.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.stats import kstest

import flutter_gym as fg

RANGES = ([147.0, 153.0], [144.0, 147.0], [153.0, 156.0], [140.0, 144.0], [156.0, 160.0])
OUT = Path(__file__).resolve().parent / "results" / "start_check.json"


def check(lam_range: list[float], k: int, seed: int) -> dict:
    venv = gym.make_vec(
        "PanelFlutterPullUpLanding-v0", num_envs=k, lam_range=lam_range, sensor_noise=0.0, window=5.0, coast_window=0.0
    )
    _, info0 = venv.reset(seed=seed)
    lam, x0 = info0["context"]["lam"], info0["panel_state"]
    hi, lo = np.full(k, -np.inf), np.full(k, np.inf)
    for _ in range(50):
        _, _, _, _, info = venv.step(np.full((k, 1), -1.0, np.float32))
        hi, lo = np.maximum(hi, info["w_max"]), np.minimum(lo, info["w_min"])
    amp = np.maximum(hi, -lo)
    tr = fg.simulate([fg.PanelParams(lam=v, rx=-3 * np.pi**2) for v in lam], None, 0.8, dt=1e-3, x0=x0)
    x = np.concatenate((tr.a, tr.adot), axis=-1)
    back = np.max(np.abs(x[:, 600:760] - x0[:, None]) / np.max(np.abs(x), axis=(0, 1)), axis=2)
    period = tr.t[600 + back.argmin(axis=1)]
    phase = np.array([tr.t[np.argmax(tr.w[i, tr.t < period[i]])] / period[i] for i in range(k)])
    below = amp < 0.5
    return {
        "lam_range": lam_range,
        "episodes": k,
        "seed": seed,
        "amplitude_min": float(amp.min()),
        "amplitude_max": float(amp.max()),
        "below_0.5": int(below.sum()),
        "lam_of_those_below": [float(v) for v in lam[below]],
        "first_return_distance_max": float(back.min(axis=1).max()),
        "period_min": float(period.min()),
        "period_max": float(period.max()),
        "phase_ks_pvalue": float(kstest(phase, "uniform").pvalue),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=512)
    ap.add_argument("--seed", type=int, default=1000)
    args = ap.parse_args()
    rows = []
    for r in RANGES:
        t0 = time.perf_counter()
        row = check(r, args.episodes, args.seed)
        row["seconds"] = round(time.perf_counter() - t0, 1)
        rows.append(row)
        print(
            f"lam {r}: amplitude {row['amplitude_min']:.4f} .. {row['amplitude_max']:.4f}, below 0.5: "
            f"{row['below_0.5']} / {args.episodes} {row['lam_of_those_below']}, period "
            f"{row['period_min']:.3f} .. {row['period_max']:.3f}, phase KS p = {row['phase_ks_pvalue']:.2f}"
        )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({"command": "python experiments/landing_env/start_check.py", "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
