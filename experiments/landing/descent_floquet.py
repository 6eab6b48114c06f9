"""Why a pull-up cannot carry the small cycle down to level flight open loop: the small cycle's
Floquet multipliers along the load factor, at the centre and the ends of the landing task's
``lam`` box, and how much a descent at the g-onset limit amplifies a deviation from it.

For each ``lam`` the small cycle of level flight is continued in ``n`` up to its Hopf point
(``flutter_gym.analysis.continue_orbits``). Between its two period doublings the cycle is
unstable with a real multiplier ``mu < -1``. A descent at rate ``r`` (load factor per tau)
spends ``dn / (r T)`` periods in each piece ``dn`` of that range, so a deviation along the
unstable direction grows, to first order, by ``exp(sum log|mu| dn / (r T))``: that factor is
printed for the g-onset limit (the fastest the airplane can fly it) and for slower descents.

Then, at ``lam = 150``, the authority a feedback would have to hold the cycle there: with ``u``
the left eigenvector of the unstable multiplier ``mu`` (monodromy ``M``) and ``B`` the change
of the state after one period per unit of load factor held over it (central differences), a
load-factor pulse ``dn`` over a period moves the unstable coordinate by ``s dn``,
``s = u.B / u.v`` (``v`` the unit right eigenvector). The g-onset limit allows a triangular
pulse of mean height ``r T / 4`` within one period, so one period of control cancels a
deviation of at most ``|s| r T / (4 |mu|)`` along ``v`` (first order).

    python experiments/landing/descent_floquet.py
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import continue_orbits, periodic_orbit
from flutter_gym.envs.landing import PanelFlutterPullUpLandingEnv
from flutter_gym.maneuvers import ConstantPullUp
from flutter_gym.simulate import simulate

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


def load_factor_branch(lam: float):
    """``(params, small cycle at n = 1, its branch in the load factor up to the Hopf point)``."""
    p, small = small_cycle(lam)
    return p, small, continue_orbits(p, small, "load_factor", 3.0, max_points=400, ds_max=0.05)


def branch_row(lam: float, small, b) -> dict[str, object]:
    """The branch's bifurcations and multipliers, ordered by load factor."""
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


AUTHORITY_N = (1.3, 1.6, 2.0, 2.3)


def authority(p: fg.PanelParams, b, rate: float) -> list[dict[str, float]]:
    """Sensitivity of the unstable coordinate to the load factor at ``AUTHORITY_N`` along the
    branch ``b`` (of the condition ``p``)."""
    values = np.asarray(b.values, dtype=float)
    out = []
    for target in AUTHORITY_N:
        i = int(np.argmin(np.abs(values - target)))
        orbit, n = b.orbit(i), float(values[i])
        w, right = np.linalg.eig(orbit.monodromy)
        j = int(np.argmax(np.abs(w)))
        mu = float(w[j].real)
        wl, left = np.linalg.eig(orbit.monodromy.T)
        u = left[:, int(np.argmin(np.abs(wl - mu)))].real
        v = right[:, j].real / np.linalg.norm(right[:, j].real)

        def after(load: float, x0: np.ndarray = orbit.x0, period: float = orbit.period) -> np.ndarray:
            tr = simulate(p, ConstantPullUp(load), t_end=period, dt=1e-3, x0=x0)
            return np.r_[tr.a[-1], tr.adot[-1]]

        eps = 1e-4
        sens = float(u @ ((after(n + eps) - after(n - eps)) / (2 * eps)) / (u @ v))
        cancel = abs(sens) * rate * orbit.period / (4.0 * abs(mu))
        out.append({"n": n, "period": orbit.period, "mu": mu, "sensitivity": sens, "cancel": cancel})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help="results file (JSON)")
    args = ap.parse_args()
    rate = PanelFlutterPullUpLandingEnv().cfg.rate_per_tau
    branches = {lam: load_factor_branch(lam) for lam in LAMS}
    rows = [branch_row(lam, small, b) for lam, (_, small, b) in branches.items()]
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
    p150, _, b150 = branches[150.0]
    auth = authority(p150, b150, rate)
    print("\nlam 150: | n | period | mu | s (per unit n over a period) | largest deviation one period cancels |")
    for a in auth:
        print(f"| {a['n']:.3f} | {a['period']:.3f} | {a['mu']:.2f} | {a['sensitivity']:+.2f} | {a['cancel']:.3f} |")
    args.out.write_text(json.dumps({"rate_per_tau": rate, "branches": rows, "authority": auth}, indent=1))
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
