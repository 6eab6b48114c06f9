"""Why a pull-up cannot carry the small cycle down to level flight open loop: the small cycle's
Floquet multipliers along the load factor, at the centre and the ends of the landing task's
``lam`` box, and how much a descent at the g-onset limit amplifies a deviation from it.

For each ``lam`` the small cycle of level flight is continued in ``n`` up to its Hopf point
(``flutter_gym.analysis.continue_orbits``). Between its two period doublings the cycle is
unstable with a real multiplier ``mu < -1``. A descent at rate ``r`` (load factor per tau)
spends ``dn / (r T)`` periods in each piece ``dn`` of that range, so a deviation along the
unstable direction grows, to first order, by ``exp(sum log|mu| dn / (r T))``: that factor is
printed for the g-onset limit (the fastest the airplane can fly it) and for slower descents.

    python experiments/landing/descent_floquet.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import continue_orbits, periodic_orbit
from flutter_gym.envs.landing import PanelFlutterPullUpLandingEnv

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "descent_floquet.json"
RX = -3.0 * np.pi**2
SMALL_X0 = np.r_[np.zeros(6), 0.05, np.zeros(5)]  # a small a_1' from rest: the small cycle
LAMS = (147.0, 150.0, 153.0)
RATE_FRACTIONS = (1.0, 0.5, 0.25)


def small_cycle(lam: float):
    """The small cycle of level flight at ``lam``: found at lam 150, continued in lam."""
    base = fg.PanelParams(lam=150.0, rx=RX)
    small = periodic_orbit(base, x0=SMALL_X0)
    if lam == 150.0:
        return base, small
    b = continue_orbits(base, small, "lam", lam, max_points=200, ds_max=0.05)
    if b.stop_reason != "stop":
        raise RuntimeError(f"descent_floquet: the small cycle's branch in lam stopped ({b.stop_reason}) before {lam}")
    return fg.PanelParams(lam=lam, rx=RX), b.orbit(len(b.values) - 1)


def branch_at(lam: float) -> dict[str, object]:
    p, small = small_cycle(lam)
    b = continue_orbits(p, small, "load_factor", 3.0, max_points=400, ds_max=0.05)
    n = np.asarray(b.values, dtype=float)
    mu = np.asarray(b.max_multiplier, dtype=float)
    order = np.argsort(n)
    n, mu, period = n[order], mu[order], np.asarray(b.period, dtype=float)[order]
    return {
        "lam": lam,
        "bifurcations": [(k, round(float(v), 4)) for k, v in b.bifurcations],
        "n": n.tolist(),
        "max_multiplier": mu.tolist(),
        "period": period.tolist(),
        "stop_reason": b.stop_reason,
        "amplitude_at_level_flight": float(small.amplitude),
    }


def amplification(row: dict[str, object], rate: float) -> float:
    """First-order growth of a deviation along the unstable direction over a descent at
    ``rate`` through the whole branch (only pieces with |mu| > 1 count)."""
    n = np.asarray(row["n"])
    mu = np.asarray(row["max_multiplier"])
    period = np.asarray(row["period"])
    dn = np.diff(n)
    mid_log = 0.5 * (np.log(np.maximum(mu[1:], 1.0)) + np.log(np.maximum(mu[:-1], 1.0)))
    mid_t = 0.5 * (period[1:] + period[:-1])
    return float(np.exp(np.sum(mid_log * dn / (rate * mid_t))))


def main() -> None:
    rate = PanelFlutterPullUpLandingEnv().cfg.rate_per_tau
    rows = [branch_at(lam) for lam in LAMS]
    print(f"g-onset limit: {rate:.4f} load factor per tau")
    print(
        "| lam | period doublings (n) | Hopf (n) | largest |mu| (at n) | "
        + " | ".join(f"growth at {f:g} x limit" for f in RATE_FRACTIONS)
        + " |"
    )
    print("|---|---|---|---|" + "---|" * len(RATE_FRACTIONS))
    for row in rows:
        bifs = row["bifurcations"]
        pd = [v for k, v in bifs if k == "period_doubling"]
        hopf = [v for k, v in bifs if k == "hopf"]
        mu = np.asarray(row["max_multiplier"])
        i = int(np.argmax(mu))
        row["growth"] = {str(f): amplification(row, f * rate) for f in RATE_FRACTIONS}
        print(
            f"| {row['lam']:g} | {', '.join(f'{v:.3f}' for v in pd)} | {', '.join(f'{v:.3f}' for v in hopf)} | "
            f"{mu[i]:.2f} ({row['n'][i]:.2f}) | "
            + " | ".join(f"{row['growth'][str(f)]:.1e}" for f in RATE_FRACTIONS)
            + " |"
        )
    OUT.write_text(json.dumps({"rate_per_tau": rate, "branches": rows}, indent=1))
    print(f"saved {OUT}")


if __name__ == "__main__":
    main()
