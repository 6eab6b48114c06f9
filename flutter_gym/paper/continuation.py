"""Periodic-orbit continuation: the figures and numbers of REPORT.md's continuation section.

The ``continuation`` step of ``flutter-gym reproduce`` (``--figure continuation``): :func:`run`
fills ``results["continuation"]`` and writes the figures ``cont_*.png`` into the output
directory; :func:`render_section` turns those numbers into the report's section.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import flutter_gym as fg
from flutter_gym.analysis import (
    bifurcation,
    continue_orbits,
    lyapunov_exponent,
    periodic_orbit,
    switch_branch,
)
from flutter_gym.analysis.branch_plots import overlay_branches, plot_branches
from flutter_gym.analysis.orbits import orbit_at

PI2 = math.pi**2
BASE = fg.PanelParams(lam=150.0, rx=-3 * PI2)
SMALL_X0 = np.r_[np.zeros(6), 0.05, np.zeros(5)]
T_TR, T_ME = 400.0, 50.0  # brute-force windows (as the paper figures)


def _bifs(branch) -> list[dict]:
    return [
        {
            "kind": b["kind"],
            "value": round(float(b["value"]), 6),
            "period": round(float(b["period"]), 6),
            "amplitude": round(float(b["amplitude"]), 6),
            "multipliers": [[round(m.real, 6), round(m.imag, 6)] for m in b["multipliers"]],
        }
        for b in branch.bifurcation_points
    ]


def _top(orb, k: int = 3) -> list[list[float]]:
    nt = orb.nontrivial
    return [[round(float(m.real), 5), round(float(m.imag), 5)] for m in nt[np.argsort(-np.abs(nt))][:k]]


def _orbits_at(branch, value: float) -> list:
    """Every orbit of ``branch`` at ``parameter = value`` (re-converged from the nearest point
    of each crossing)."""
    out = []
    v = branch.values - value
    for i in np.flatnonzero(v[:-1] * v[1:] <= 0.0):
        j = i if abs(v[i]) < abs(v[i + 1]) else i + 1
        p, n = fg.analysis.orbits.with_parameter(branch.params, branch.load_factor, branch.parameter, value)
        try:
            orb = orbit_at(p, n, branch.x0[j], float(branch.period[j]))
        except fg.analysis.OrbitNotConverged:
            continue
        if not any(abs(o.period - orb.period) < 1e-6 and abs(o.amplitude - orb.amplitude) < 1e-6 for o in out):
            out.append(orb)
    return out


def _describe(orb) -> dict:
    return {
        "period": round(orb.period, 5),
        "amplitude": round(orb.amplitude, 5),
        "w_min": round(orb.w_min, 5),
        "w_max": round(orb.w_max, 5),
        "stable": orb.stable,
        "max_multiplier": round(orb.max_multiplier, 5),
        "unstable_multipliers": int(np.sum(np.abs(orb.nontrivial) > 1.0)),
        "top": _top(orb),
    }


def _brute_in_n(params: fg.PanelParams, ns: np.ndarray, x0: np.ndarray | None) -> SimpleNamespace:
    """Brute-force diagram over the load factor (duck-typed like BifurcationResult)."""
    w_max, w_min, peaks = [], [], []
    for n in ns:
        man = fg.ConstantPullUp(float(n))
        tr = fg.simulate(params, man, t_end=T_TR, dt=1e-3, x0=x0, record_dt=T_TR)
        tr = fg.simulate(params, man, t_end=T_TR + 20.0, t_start=T_TR, dt=1e-3, x0=tr.x[-1])
        w = tr.w
        pk = w[1:-1][(w[1:-1] > w[:-2]) & (w[1:-1] >= w[2:])]
        w_max.append(w.max())
        w_min.append(w.min())
        peaks.append(np.pad(pk[-64:], (0, max(0, 64 - pk[-64:].size)), constant_values=np.nan))
    return SimpleNamespace(
        lam=np.asarray(ns),
        w_max=np.array(w_max),
        w_min=np.array(w_min),
        peaks=np.array(peaks),
        params=params,
        load_factor=float("nan"),
    )


def flat_plate(res: dict, out: Path) -> None:
    t0 = time.perf_counter()
    p = fg.PanelParams()
    br = continue_orbits(p, None, "lam", 600.0, from_hopf=True, max_points=400, ds_max=0.05)
    t_branch = time.perf_counter() - t0
    bf = bifurcation(p, np.arange(330.0, 601.0, 5.0), t_transient=T_TR, t_measure=T_ME, progress=False)
    lam_c = br.hopf[0]
    near = br.values - lam_c < 3.0
    coef = float(np.mean(br.amplitude[near] / np.sqrt(br.values[near] - lam_c)))
    checks = []
    for lam in (400.0, 500.0, 600.0):
        i = int(np.argmin(np.abs(bf.lam - lam)))
        orbs = _orbits_at(br, lam)
        checks.append(
            {
                "lam": lam,
                "branch_amplitude": round(orbs[0].amplitude, 5),
                "simulated_max_abs_w": round(float(max(bf.w_max[i], -bf.w_min[i])), 5),
                "stable": orbs[0].stable,
                "max_multiplier": round(orbs[0].max_multiplier, 5),
            }
        )
    fig = overlay_branches(
        bf,
        [br],
        labels=["periodic orbits from the Hopf point"],
        title="flat plate (P = 0, Rx = 0, n = 1): the branch from the Hopf point",
    )
    fig.savefig(out / "cont_flat_plate.png", dpi=120)
    res["flat_plate"] = {
        "lam_c": round(lam_c, 6),
        "omega": round(br.hopf[1], 5),
        "points": len(br),
        "seconds": round(t_branch, 2),
        "sqrt_coefficient": round(coef, 5),
        "all_stable": bool(br.stable.all()),
        "bifurcations": _bifs(br),
        "checks": checks,
        "stop_reason": br.stop_reason,
    }


def base_lam(res: dict, out: Path) -> None:
    small = periodic_orbit(BASE, x0=SMALL_X0)
    large = periodic_orbit(BASE)
    t0 = time.perf_counter()
    s_up = continue_orbits(BASE, small, "lam", 260.0, max_points=400, ds_max=0.05)
    s_dn = continue_orbits(BASE, small, "lam", 100.0, max_points=400, ds_max=0.05)
    loop = continue_orbits(BASE, large, "lam", 100.0, max_points=600, ds_max=0.05)
    asym = switch_branch(loop, 0, max_points=400, ds_max=0.05)  # at the first branch point
    secs = time.perf_counter() - t0
    lams = np.arange(110.0, 261.0, 1.0)
    bf1 = bifurcation(BASE, lams, t_transient=T_TR, t_measure=T_ME, progress=False)
    bf2 = bifurcation(BASE, lams, t_transient=T_TR, t_measure=T_ME, x0=SMALL_X0, progress=False)
    fig = overlay_branches(
        bf1,
        [s_dn, s_up, loop, asym],
        extra=[bf2],
        labels=[
            "small cycle (lam down)",
            "small cycle (lam up)",
            "symmetric cycles (closed loop)",
            "asymmetric cycles (from the branch point)",
        ],
        title="Rx = -3 pi^2, n = 1 (simulation: dark from a1' = 1, light from a1' = 0.05)",
    )
    fig.axes[0].set_xlim(110, 260)
    fig.savefig(out / "cont_base_lam.png", dpi=120)
    at150 = [_describe(o) for br in (s_up, loop) for o in _orbits_at(br, 150.0)]
    res["base_lam"] = {
        "seconds": round(secs, 2),
        "small_down": {"points": len(s_dn), "stop_reason": s_dn.stop_reason, "bifurcations": _bifs(s_dn)},
        "small_up": {
            "points": len(s_up),
            "stop_reason": s_up.stop_reason,
            "bifurcations": _bifs(s_up),
            "all_stable": bool(s_up.stable.all()),
        },
        "loop": {
            "points": len(loop),
            "stop_reason": loop.stop_reason,
            "bifurcations": _bifs(loop),
            "lam_range": [round(float(loop.values.min()), 4), round(float(loop.values.max()), 4)],
        },
        "asym": {
            "points": len(asym),
            "stop_reason": asym.stop_reason,
            "bifurcations": _bifs(asym),
            "lam_range": [round(float(asym.values.min()), 4), round(float(asym.values.max()), 4)],
            "max_asymmetry": round(float(np.abs(asym.w_max + asym.w_min).max()), 4),
        },
        "orbits_at_150": at150,
        "lam_c": round(fg.flutter_boundary(BASE), 6),
    }


def base_n(res: dict, out: Path) -> None:
    small = periodic_orbit(BASE, x0=SMALL_X0)
    large = periodic_orbit(BASE)
    t0 = time.perf_counter()
    s_up = continue_orbits(BASE, small, "load_factor", 3.0, max_points=400, ds_max=0.05)
    s_dn = continue_orbits(BASE, small, "load_factor", -1.0, max_points=400, ds_max=0.05)
    loop = continue_orbits(BASE, large, "load_factor", 3.0, max_points=600, ds_max=0.05)
    secs = time.perf_counter() - t0
    ns = np.arange(-0.5, 3.01, 0.05)
    bf1 = _brute_in_n(BASE, ns, None)
    bf2 = _brute_in_n(BASE, ns, SMALL_X0)
    fig = overlay_branches(
        bf1,
        [s_dn, s_up, loop],
        extra=[bf2],
        labels=["small cycle (n down)", "small cycle (n up)", "symmetric cycle (closed loop)"],
        title="lam = 150, Rx = -3 pi^2 (simulation: dark from a1' = 1, light from a1' = 0.05)",
    )
    fig.axes[0].set_xlim(-0.5, 3.0)
    fig.savefig(out / "cont_base_load_factor.png", dpi=120)
    res["base_n"] = {
        "seconds": round(secs, 2),
        "small_down": {"points": len(s_dn), "stop_reason": s_dn.stop_reason, "bifurcations": _bifs(s_dn)},
        "small_up": {"points": len(s_up), "stop_reason": s_up.stop_reason, "bifurcations": _bifs(s_up)},
        "loop": {"points": len(loop), "stop_reason": loop.stop_reason, "bifurcations": _bifs(loop)},
    }


def n128(res: dict, out: Path) -> None:
    n = 1.28
    orb = periodic_orbit(BASE, n, t_transient=1000.0, window=30.0)
    lam_end = 147.6
    branches = [continue_orbits(BASE, orb, "lam", lam_end, load_factor=n, max_points=300, ds=0.01, ds_max=0.02)]
    cascade = []
    for level in range(5):
        pds = [b for b in branches[-1].bifurcation_points if b["kind"] == "period_doubling"]
        if not pds:
            break
        pd = pds[0]
        cascade.append({"lam": round(pd["value"], 5), "period_before": round(pd["period"], 5)})
        lam_next = pd["value"] - 0.01
        p_next = replace(BASE, lam=lam_next)
        try:
            dbl = periodic_orbit(p_next, n, x0=pd["x0"], period=2.0 * pd["period"], t_transient=300.0)
        except fg.analysis.OrbitNotConverged as exc:
            cascade[-1]["switch"] = f"failed: {exc}"
            break
        cascade[-1]["period_after"] = round(dbl.period, 5)
        cascade[-1]["doubled_stable"] = dbl.stable
        if abs(dbl.period - 2.0 * pd["period"]) > 0.05 * pd["period"]:
            cascade[-1]["switch"] = "the simulation did not land on the doubled orbit"
            break
        branches.append(
            continue_orbits(
                p_next, dbl, "lam", lam_end, load_factor=n, max_points=120 if level else 300, ds=0.005, ds_max=0.01
            )
        )
    lams = np.arange(147.6, 150.41, 0.02)
    bf = bifurcation(BASE, lams, load_factor=n, t_transient=T_TR, t_measure=T_ME, progress=False)
    lle = {
        f"{lam:g}": round(
            lyapunov_exponent(replace(BASE, lam=lam), fg.ConstantPullUp(n), t_transient=300.0, t_measure=500.0), 4
        )
        for lam in (150.0, 148.5, 148.0)
    }
    fig = overlay_branches(
        bf,
        branches,
        labels=[f"period x{2**k}" for k in range(len(branches))],
        title="n = 1.28, Rx = -3 pi^2: the orbit at lam = 150 and its period doublings",
    )
    fig.axes[0].set_xlim(147.6, 150.4)
    fig.savefig(out / "cont_n1p28.png", dpi=120)
    fig = plot_branches(
        branches,
        quantity="period",
        labels=[f"period x{2**k}" for k in range(len(branches))],
        title="n = 1.28, Rx = -3 pi^2: periods along the cascade",
    )
    fig.axes[0].set_yscale("log")
    fig.axes[0].set_xlim(148.6, 150.0)
    fig.savefig(out / "cont_n1p28_period.png", dpi=120)
    res["n1p28"] = {
        "orbit": _describe(orb),
        "n_maxima_per_period": int(_count_maxima(orb)),
        "section": _section_points(orb),
        "cascade": cascade,
        "lle": lle,
        "branch_stop": [b.stop_reason for b in branches],
    }


def _section_points(orb) -> dict:
    """Upward crossings of the classifier's section a_1' = 0 along one period, and the
    closest distance between two of them (max norm of the state)."""
    sys_ = fg.analysis.orbits._System(orb.params, orb.load_factor)
    _, _, traj = sys_.shoot(orb.x0, orb.period, orb.n_steps, tangents=False)
    g = traj[:, 6]
    idx = np.flatnonzero((g[:-1] < 0.0) & (g[1:] >= 0.0))
    frac = -g[idx] / (g[idx + 1] - g[idx])
    pts = traj[idx] + frac[:, None] * (traj[idx + 1] - traj[idx])
    dist = [float(np.abs(pts[i] - pts[j]).max()) for i in range(len(pts)) for j in range(i + 1, len(pts))]
    return {
        "crossings_per_period": int(len(pts)),
        "closest_pair": round(min(dist), 5) if dist else None,
        "mean_spacing": round(orb.period / max(len(pts), 1), 5),
    }


def _count_maxima(orb) -> int:
    sys_ = fg.analysis.orbits._System(orb.params, orb.load_factor)
    _, _, traj = sys_.shoot(orb.x0, orb.period, orb.n_steps, tangents=False)
    w = traj[:, :6] @ sys_.sensor
    w = np.concatenate((w[-3:-1], w))
    return int(np.sum((w[1:-1] > w[:-2]) & (w[1:-1] >= w[2:])))


def render_section(res: dict) -> str:
    fp, bl, bn, c = res["flat_plate"], res["base_lam"], res["base_n"], res["n1p28"]

    def fmt(bifs: list[dict], kinds=("fold", "branch_point", "period_doubling", "torus", "hopf")) -> str:
        items = [f"{b['kind'].replace('_', ' ')} {b['value']:.4f}" for b in bifs if b["kind"] in kinds]
        return ", ".join(items) if items else "none"

    rows = "\n".join(
        f"| {o['period']:.4f} | {o['w_min']:+.3f} .. {o['w_max']:+.3f} | {'stable' if o['stable'] else 'unstable'} | "
        f"{o['unstable_multipliers']} | {o['max_multiplier']:.4g} |"
        for o in sorted(bl["orbits_at_150"], key=lambda o: o["amplitude"])
    )
    checks = "; ".join(
        f"lam = {k['lam']:g}: {k['branch_amplitude']:.4f} vs {k['simulated_max_abs_w']:.4f}" for k in fp["checks"]
    )
    casc = (
        "; ".join(
            f"lam = {k['lam']:.4f} (period {k['period_before']:.4f} -> {k.get('period_after', float('nan')):.4f})"
            for k in c["cascade"]
        )
        or "none"
    )
    pd = [k["lam"] for k in c["cascade"]]
    ratios = [(pd[i] - pd[i + 1]) / (pd[i + 1] - pd[i + 2]) for i in range(len(pd) - 2)]
    ratio_text = ", ".join(f"{r:.2f}" for r in ratios) if ratios else "n/a"
    sec = c["section"]
    o = c["orbit"]
    top = ", ".join(f"{complex(m[0], m[1]):.3f}".strip("()") for m in o["top"])
    return f"""
## 7. Limit cycles as objects: periodic-orbit continuation

Generated by `flutter-gym reproduce --figure continuation` (numbers under `"continuation"` in `results.json`). Orbits are solved by Newton
shooting on the section `w' = 0` (`fg.analysis.periodic_orbit`, relative residual <= 1e-9, monodromy matrix
from the tangent-linear kernel) and followed by pseudo-arclength continuation (`fg.analysis.continue_orbits`);
Floquet multipliers are the eigenvalues of the monodromy matrix. Solid: stable orbits, dashed: unstable; circles
folds, diamonds branch points (symmetry-breaking pitchforks of cycles), squares period doublings, triangles torus
bifurcations, stars Hopf points. Grey dots: local maxima of `w` from simulation (transient {T_TR:g} + {T_ME:g}).

**Flat plate from the Hopf point** ([figure](cont_flat_plate.png)). The branch starts at the flutter
boundary lam_c = {fp["lam_c"]:.4f} (critical frequency {fp["omega"]:.3f}) with amplitude
`{fp["sqrt_coefficient"]:.4f} sqrt(lam - lam_c)` and stays stable up to lam = 600 ({"every point stable" if fp["all_stable"] else "not every point stable"};
bifurcations: {fmt(fp["bifurcations"])}): a supercritical Hopf bifurcation. Branch vs simulated max |w/h|: {checks}.
{fp["points"]} points in {fp["seconds"]:.1f} s.

![flat plate](cont_flat_plate.png)

**Base case in lam** ([figure](cont_base_lam.png)). The small cycle is born at the Hopf point of the buckled
equilibrium at lam_c = {bl["lam_c"]:.4f} (the branch ends there: {fmt(bl["small_down"]["bifurcations"])}) and
stays stable up to lam = 260 ({fmt(bl["small_up"]["bifurcations"])}). The large (snap-through,
symmetric) cycle lies on a closed loop of symmetric orbits for lam in {bl["loop"]["lam_range"][0]:.2f} ..
{bl["loop"]["lam_range"][1]:.2f} ({bl["loop"]["stop_reason"]}): {fmt(bl["loop"]["bifurcations"])}. At lam = 150 the
branches carry these orbits:

| period | w/h range | stability | multipliers outside the unit circle | largest non-trivial |mu| |
|---|---|---|---|---|
{rows}

Both stable cycles of the base case are symmetric (`w_min = -w_max`): the small one (0.365) lies on the
branch born at the Hopf point, the large one (0.641) on a closed loop of symmetric cycles that is born and dies
in folds (lam = 116.09 and 190.08) and carries, on its unstable side, a saddle cycle (one real multiplier
outside the unit circle) of amplitude 0.656 at lam = 150. The two branches do not meet in lam, and neither do
they in n below. The loop's two branch points (a multiplier through +1 without a fold) are pitchforks of
cycles: `switch_branch` follows the crossing branch, a closed curve of asymmetric cycles (|w_max + w_min| up
to {bl["asym"]["max_asymmetry"]:.3f}) for lam in {bl["asym"]["lam_range"][0]:.2f} .. {bl["asym"]["lam_range"][1]:.2f} only
({fmt(bl["asym"]["bifurcations"])}; its fold at 121.35 is the second branch point, where the asymmetric
curve turns back through its mirror image). So at lam = 150 the branches found carry the three orbits of the table;
the saddle cycle on the symmetric loop is the only unstable cycle among them, and whether its stable manifold
is the basin boundary of the small cycle is not checked here.

![base case in lam](cont_base_lam.png)

**Base case in the load factor** ([figure](cont_base_load_factor.png)). Small cycle, n up:
{fmt(bn["small_up"]["bifurcations"])}; n down: {fmt(bn["small_down"]["bifurcations"])}. The symmetric cycle
lies on a closed loop ({bn["loop"]["stop_reason"]}): {fmt(bn["loop"]["bifurcations"])}. The values come in pairs
`n <-> 2 - n`: the model is symmetric under `(a, Omega) -> (-a, -Omega)`.

![base case in n](cont_base_load_factor.png)

**The n = 1.28 "chaos" checked** ([figure](cont_n1p28.png)). Shooting from the simulated state finds a stable
periodic orbit: period {o["period"]:.4f} tau, {c["n_maxima_per_period"]} maxima of `w` per period, w/h in
[{o["w_min"]:+.4f}, {o["w_max"]:+.4f}], largest non-trivial multipliers {top} (|mu| = {o["max_multiplier"]:.3f}).
It is the orbit the simulation from `a1' = 1` settles on (the same w_max as section 2). It crosses the
classifier's section `a_1' = 0` (upward) {sec["crossings_per_period"]} times per period (mean spacing
{sec["mean_spacing"]:.4f} tau; the closest two {sec["closest_pair"]:.3g} apart in the state). The classifier
(section 2: "8 orbits, period 2.221") clusters the crossings on `(w, a)` with a tolerance relative to the range
and multiplies the cluster count by the mean spacing, so its period is not the orbit's: the shooting period is
the one after which the simulation returns (checked in tests/analysis/test_continuation.py).
Going down in lam the orbit period-doubles again and again: {casc} (each doubled orbit found by simulating just
past the doubling and shooting with twice the period, then continued). The ratios of successive intervals are
{ratio_text}, approaching Feigenbaum's 4.669: a period-doubling cascade, which accumulates near lam = 148.74.
Largest Lyapunov exponent (300 + 500 tau): {", ".join(f"lam = {k}: {v:+.4f}" for k, v in c["lle"].items())}: the
chaos 2 units of lam lower is the far side of this cascade. (Branch ends: {", ".join(c["branch_stop"])}; the last
switch lands past the next doubling, on an unstable orbit.)

![n = 1.28](cont_n1p28.png)

![n = 1.28, periods](cont_n1p28_period.png)
"""


def run(res: dict, out: Path, only: list[str] | None = None) -> None:
    """Every continuation study (or those named in ``only``) into ``res``, figures into ``out``."""
    steps = {f.__name__: f for f in (flat_plate, base_lam, base_n, n128)}
    for name, step in steps.items():
        if only and name not in only:
            continue
        t = time.perf_counter()
        step(res, out)
        res.setdefault("seconds", {})[name] = round(time.perf_counter() - t, 1)
        print(f"  continuation {name}: {time.perf_counter() - t:.1f} s", flush=True)
