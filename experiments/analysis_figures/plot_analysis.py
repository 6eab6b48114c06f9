"""Draw every figure of the dynamics-diagnostics and sweep toolkit as PNG under
``experiments/analysis_figures/figures/analysis_*.png`` and print the numbers behind them.

    python experiments/analysis_figures/plot_analysis.py           # all figures (a few minutes on 2 cores)
    python experiments/analysis_figures/plot_analysis.py --quick   # coarser grids

Cases: the paper's base case lam = 150, Rx = -3 pi^2 in level flight (three-orbit snap-through
cycle) and a chaotic pull-up (lam = 140, Rx = -3 pi^2, n = 1.2); bifurcation diagrams (flat
plate n = 1 and 3 as the paper's Fig. 5; Rx = -3 pi^2, n = 1); class and Lyapunov maps over
(lam, n) at Rx = -3 pi^2 and -4 pi^2; a basin map over (a_1, a_1') at the base case.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import flutter_gym as fg
from flutter_gym import plotting
from flutter_gym.analysis import (
    LyapunovMap,
    basin_map,
    bifurcation,
    class_map,
    classify,
    peak_map,
    poincare_section,
    power_spectrum,
)

OUT = Path(__file__).resolve().parent / "figures"
BASE = fg.PanelParams(lam=150.0, rx=-3.0 * np.pi**2)
CHAOS = (fg.PanelParams(lam=140.0, rx=-3.0 * np.pi**2), fg.ConstantPullUp(1.2))


def _save(fig, name: str) -> None:
    path = OUT / f"analysis_{name}.png"
    fig.savefig(path, dpi=110)
    print(f"  wrote {path.relative_to(OUT.parent.parent)}")


def single_cases() -> None:
    for tag, params, man in (("base", BASE, fg.ConstantPullUp(1.0)), ("chaotic", *CHAOS)):
        r = classify(params, man)
        print(
            f"[{tag}] lam={params.lam:g} Rx={params.rx / np.pi**2:g}pi^2 n={man.load_factor:g}: {r.kind}, "
            f"lle={r.lle:.4f}, w in [{r.w_min:.4f}, {r.w_max:.4f}], orbits={r.n_orbits}, period={r.period}"
        )
        traj = fg.simulate(params, man, 400.0, record_dt=0.005)
        sec = poincare_section(traj, t_min=300.0)
        pm = peak_map(traj, t_min=300.0)
        spec = power_spectrum(traj, t_min=300.0, nperseg=8192)
        print(f"  dominant frequencies (cycles/tau): {np.round(spec.dominant, 3).tolist()}")
        _save(plotting.plot_response(traj, title=f"{tag}: {r.kind}"), f"time_history_{tag}")
        _save(
            plotting.plot_phase_plane(
                traj,
                "a1",
                "adot1",
                t_min=300.0,
                section=sec,
                title=f"{tag}: phase plane, Poincare points at a1' = 0 (up)",
            ),
            f"phase_plane_{tag}",
        )
        _save(plotting.plot_power_spectrum(spec, f_max=15.0, title=f"{tag}: power spectrum of w/h"), f"spectrum_{tag}")
        _save(
            plotting.plot_poincare(sec, peaks=pm, x="a1", y="a2", title=f"{tag}: Poincare section"), f"poincare_{tag}"
        )


def bifurcations(quick: bool) -> None:
    num = 21 if quick else 61
    for tag, params, n, lam in (
        ("flat_n1", fg.PanelParams(), 1.0, np.linspace(250, 450, num)),
        ("flat_n3", fg.PanelParams(), 3.0, np.linspace(250, 450, num)),
        ("rx3_n1", BASE, 1.0, np.linspace(60, 260, num)),
    ):
        res = bifurcation(params, lam=lam, load_factor=n, t_transient=300.0, t_measure=50.0)
        amp = res.w_max - res.w_min
        onset = res.lam[np.argmax(amp > 1e-3)] if np.any(amp > 1e-3) else np.nan
        print(f"[bifurcation {tag}] first lam on the grid with a cycle (range > 1e-3): {onset:g}")
        _save(plotting.plot_bifurcation(res), f"bifurcation_{tag}")


def maps(quick: bool) -> None:
    grids = {
        "rx3": (-3.0, np.arange(120.0, 181.0, 10.0 if quick else 5.0), np.arange(1.0, 1.61, 0.1 if quick else 0.05)),
        "rx4": (-4.0, np.arange(120.0, 221.0, 20.0 if quick else 10.0), np.arange(1.0, 2.01, 0.2 if quick else 0.1)),
    }
    for tag, (rx, lam, n) in grids.items():
        params = fg.PanelParams(rx=rx * np.pi**2)
        cm = class_map(params, lam=lam, load_factor=n, t_transient=300.0, t_measure=300.0)
        names = np.array(["diverged", *cm.kinds])[cm.kind + 1]
        counts = {k: int(np.sum(names == k)) for k in ("diverged", *cm.kinds)}
        i, j = np.unravel_index(np.nanargmax(cm.lle), cm.lle.shape)
        print(
            f"[class map Rx={rx:g}pi^2] {cm.kind.size} points: {counts}; max lle {cm.lle[i, j]:.3f} at "
            f"lam={cm.lam[j]:g}, n={cm.load_factor[i]:g}"
        )
        chaotic = [(float(cm.lam[b]), round(float(cm.load_factor[a]), 3)) for a, b in zip(*np.nonzero(cm.kind == 3))]
        print(f"  chaotic (lam, n): {chaotic}")
        _save(plotting.plot_class_map(cm, title=f"response class, Rx = {rx:g} pi^2 (x0: a1' = 1)"), f"class_map_{tag}")
        lm = LyapunovMap(cm.lam, cm.load_factor, cm.lle, params, cm.t_transient, cm.t_measure, cm.run)
        _save(plotting.plot_lyapunov_map(lm, title=f"largest Lyapunov exponent, Rx = {rx:g} pi^2"), f"lle_map_{tag}")


def basins(quick: bool) -> None:
    side = 40 if quick else 100
    bm = basin_map(BASE, None, "a1", "adot1", np.linspace(-1.5, 1.5, side), np.linspace(-3.0, 3.0, side))
    total = bm.counts.sum()
    print(
        f"[basin map {side}x{side}] attractors (w_min, w_max, share): "
        + "; ".join(f"({a[0]:.3f}, {a[1]:.3f}, {c / total:.1%})" for a, c in zip(bm.attractors, bm.counts))
    )
    _save(plotting.plot_basin_map(bm, title="basins at lam = 150, Rx = -3 pi^2, n = 1 (slice a1, a1')"), "basin")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=("single", "bifurcation", "maps", "basin"), action="append")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    steps = {
        "single": single_cases,
        "bifurcation": lambda: bifurcations(args.quick),
        "maps": lambda: maps(args.quick),
        "basin": lambda: basins(args.quick),
    }
    for name, fn in steps.items():
        if not args.only or name in args.only:
            fn()


if __name__ == "__main__":
    main()
