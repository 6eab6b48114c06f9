"""Save the equilibrium / linear-flutter figures under ``experiments/analysis_figures/figures/flutter_*.png``.

- ``flutter_eigenvalues_6mode.png``: frequency coalescence of the flat plate (6 modes).
- ``flutter_eigenvalues_2mode.png``: the same with 2 modes (closed form in the tests).
- ``flutter_equilibria_rx1p5.png``: equilibria vs lam at Rx = -1.5 pi^2, n = 1 and 2 (paper Fig. 9).
- ``flutter_equilibria_rx3.png``: equilibria vs lam at Rx = -3 pi^2, n = 1 and 3 (paper Sec. III.B).
- ``flutter_boundary_vs_n.png``: lam_c vs load factor with the paper's values.

Run ``python experiments/analysis_figures/plot_flutter.py [--quick]`` (``--quick``: coarser lam / n grids).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

import flutter_gym as fg
from flutter_gym import plotting
from flutter_gym.analysis import equilibria, linear_eigenvalues

OUT = Path(__file__).resolve().parent / "figures"
PI = math.pi


def main(quick: bool = False) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    step = 4.0 if quick else 1.0

    for n_modes in (6, 2):
        params = fg.PanelParams(n_modes=n_modes)
        lam = np.arange(0.0, 450.0 + step, step)
        lam_c = fg.flutter_boundary(params)
        fig = plotting.plot_flutter_eigenvalues(
            lam,
            linear_eigenvalues(params, lam),
            lam_c=lam_c,
            title=f"Flat plate, {n_modes} modes, P = 0, Rx = 0, n = 1: eigenvalues vs $\\lambda$",
        )
        path = OUT / f"flutter_eigenvalues_{n_modes}mode.png"
        fig.savefig(path, dpi=120)
        print(f"{path.name}: lam_c = {lam_c:.4f}")

    for tag, rx, lam_stop, loads in (
        ("rx1p5", -1.5 * PI**2, 300.0, (1.0, 2.0)),
        ("rx3", -3.0 * PI**2, 220.0, (1.0, 3.0)),
    ):
        lam = np.arange(2.0, lam_stop + 1e-9, 4.0 * step)
        for n in loads:
            params = fg.PanelParams(rx=rx)
            eqs = [equilibria(replace(params, lam=float(x)), n) for x in lam]
            lam_c = fg.flutter_boundary(params, n)
            fig = plotting.plot_equilibria(
                lam, eqs, lam_c=lam_c, title=f"Static equilibria, Rx = {rx / PI**2:.1f} $\\pi^2$, P = 0, n = {n:g}"
            )
            path = OUT / f"flutter_equilibria_{tag}_n{n:g}.png"
            fig.savefig(path, dpi=120)
            print(f"{path.name}: lam_c = {lam_c:.4f}, up to {max(len(e) for e in eqs)} equilibria per lam")

    loads = np.linspace(1.0, 3.0, 5 if quick else 9)
    cases = {
        "P = 0": fg.PanelParams(),
        "P = 30": fg.PanelParams(pressure=30.0),
        "P = 60": fg.PanelParams(pressure=60.0),
        "Rx = -1.5 pi^2": fg.PanelParams(rx=-1.5 * PI**2),
    }
    curves = {k: (loads, [fg.flutter_boundary(p, float(n)) for n in loads]) for k, p in cases.items()}
    reference = {
        "P = 0": ([1.0, 3.0], [342.2, 359.5]),
        "P = 30": ([3.0], [346.0]),
        "P = 60": ([1.0, 2.0, 3.0], [361.0, 353.0, 341.7]),
        "Rx = -1.5 pi^2": ([1.0, 2.0, 3.0], [228.0, 230.0, 233.0]),
    }
    fig = plotting.plot_flutter_boundary(
        curves, reference=reference, title="Flutter boundary vs load factor (6 modes); x: paper"
    )
    path = OUT / "flutter_boundary_vs_n.png"
    fig.savefig(path, dpi=120)
    for k, (n, lam) in curves.items():
        print(f"{path.name}: {k}: " + ", ".join(f"n={a:g}: {b:.2f}" for a, b in zip(n, lam)))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    main(quick=ap.parse_args().quick)
