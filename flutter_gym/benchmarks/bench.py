"""flutter_gym benchmarks: every speed claim of the project, printed as ratios side by side.

    flutter-gym bench                  # full run (a few minutes on 2 cores)
    flutter-gym bench --quick          # smaller sizes, same comparisons
    flutter-gym bench --only core      # (or python -m flutter_gym.benchmarks.bench ...)

Sections: ``core`` (this file: the RK4 integrator against a plain-numpy RK4, scipy's
DOP853 at matched accuracy, and a plain, competent numba RK4 with its targets), then the sections that other
features add in ``flutter_gym/benchmarks/bench_*.py`` (each exposes ``run(quick)``).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.cpu import cpu_description
from flutter_gym.kernels.baselines import plain_numba_rk4, plain_numba_rk4_batch, specialised_numba_rk4
from flutter_gym.maneuvers import encode_maneuvers
from flutter_gym.params import aero_pattern
from flutter_gym.simulate import default_initial_state

CASE = fg.PanelParams(lam=150.0, rx=-3.0 * np.pi**2)   # the paper's base case
MANEUVER = fg.SinusoidalPullUp(load_factor=2.0, t_start=1.0, t_end=6.0)  # breakpoints on the grid


def best_time(fn, repeats: int = 5, min_time: float = 0.2) -> float:
    """Fastest single call of ``fn`` (after a warm-up call) over ``repeats`` rounds of at
    least ``min_time`` each (a round is one call when ``min_time`` is 0). Every comparison
    uses this one estimator, for both sides: on a shared machine, where the speed drifts by
    tens of percent from second to second, the fastest call is the least disturbed one."""
    fn()
    best = math.inf
    for _ in range(repeats):
        t_round = time.perf_counter()
        while True:
            t0 = time.perf_counter()
            fn()
            t1 = time.perf_counter()
            best = min(best, t1 - t0)
            if t1 - t_round >= min_time:
                break
    return best


# ---------------------------------------------------------------- baselines ------------

def numpy_rhs(c: fg.Coefficients, man: fg.Maneuver, scale: float):
    """Eq. 20 as plain vectorised numpy, written as a user would for scipy: the forcing of a
    constant pull-up precomputed, the half-sine pulse with ``math``."""
    G, P, D, V, CU, S2, dl, gm = c.G, c.p, c.d, c.v, c.cubic, c.s2, c.delta, c.gamma
    n = c.n_modes
    if isinstance(man, fg.ConstantPullUp):
        om = float(man.omega(0.0, scale))
        F, W = P + om * V, gm * om * om

        def f(t: float, x: np.ndarray) -> np.ndarray:
            a, v = x[:n], x[n:]
            return np.concatenate((v, F - dl * v - G @ a - (CU * (S2 @ (a * a)) + W) * a))

        return f
    if isinstance(man, fg.SinusoidalPullUp):
        om0 = (man.load_factor - 1.0) * scale
        t1, t2 = man.t_start, man.t_end
        k = math.pi / (t2 - t1)

        def f(t: float, x: np.ndarray) -> np.ndarray:
            a, v = x[:n], x[n:]
            om = omd = 0.0
            if t1 < t < t2:
                om, omd = om0 * math.sin(k * (t - t1)), om0 * k * math.cos(k * (t - t1))
            return np.concatenate((v, P + omd * D + om * V - dl * v - G @ a - (CU * (S2 @ (a * a)) + gm * om * om) * a))

        return f
    raise TypeError(f"no numpy rhs for {man!r}")


def numpy_rk4(f, x0: np.ndarray, t0: float, dt: float, nsteps: int) -> np.ndarray:
    x, t = x0.copy(), t0
    for _ in range(nsteps):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = t0 + (_ + 1) * dt
    return x


# ---------------------------------------------------------------- core section ---------

def matched_dt(final_state, ref: np.ndarray, target: float, t_end: float) -> tuple[float, float]:
    """The largest ``dt = 1/m`` (integer m, so tau = 1, 6, 10 lie on the step grid) whose RK4
    final state is finite and within ``target`` of ``ref``; returns (dt, its error)."""
    def err(m: int) -> float:
        e = float(np.max(np.abs(final_state(1.0 / m) - ref)))
        return e if math.isfinite(e) else math.inf

    lo, hi = 0, 100                     # err(hi) <= target; lo: known to fail (or 0)
    while err(hi) > target:
        lo, hi = hi, 2 * hi
        if hi > 10**8:
            raise RuntimeError(f"RK4 does not reach {target:.1e}")
    while hi - lo > max(1, hi // 200):  # bisect to 0.5 % in dt
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if err(mid) <= target else (mid, hi)
    return 1.0 / hi, err(hi)


#: The scipy baselines: the issue's call as written (scipy's default atol = 1e-6, which then
#: sets the accuracy), and the same rtol with an atol small enough that rtol governs.
DOP853_SETTINGS = (("rtol=1e-9 (default atol=1e-6)", dict(rtol=1e-9)),
                   ("rtol=1e-9, atol=1e-12", dict(rtol=1e-9, atol=1e-12)))


def run_single(name: str, man: fg.Maneuver, quick: bool) -> float:
    """One maneuver: ours vs plain numpy RK4, and vs DOP853 at matched accuracy (RK4 at the
    largest dt that is at least as accurate as DOP853's own final state). Returns ns/step."""
    p, n, t_end = CASE, CASE.n_modes, 10.0
    c = fg.coefficients(p)
    x0 = default_initial_state(n)
    mod = kernels.kernels_for(n)
    coef = kernels.pack(c)
    kind, tab = man.encode(p.ag_over_v0sq)

    def ours(dt: float) -> np.ndarray:
        steps = round(t_end / dt)
        out = np.empty((2, 2 * n))
        mod.integrate_single(coef, kind, tab, x0, 0.0, dt, steps, steps, out)
        return out[1]

    f = numpy_rhs(c, man, p.ag_over_v0sq)
    ref = solve_ivp(f, (0, t_end), x0, method="DOP853", rtol=1e-13, atol=1e-14).y[:, -1]
    print(f"[core] single trajectory, {n} modes, lambda=150, Rx=-3 pi^2, tau 0..{t_end:g}, {name}: {man!r}")
    print("  accuracy = max |error| of the final state against DOP853 rtol=1e-13, atol=1e-14")
    print(f"  {'DOP853 setting':<32}{'rhs calls':>10}{'error':>10}{'time [ms]':>11}   "
          f"{'RK4 dt (steps)':<20}{'error':>10}{'time [ms]':>11}{'ns/step':>9}{'ours faster by':>16}")
    ns_step = math.inf
    for label, kw in DOP853_SETTINGS:
        dop = lambda kw=kw: solve_ivp(f, (0, t_end), x0, method="DOP853", **kw)  # noqa: E731
        sol = dop()
        err_dop = float(np.max(np.abs(sol.y[:, -1] - ref)))
        dt, err_rk4 = matched_dt(ours, ref, err_dop, t_end)
        steps = round(t_end / dt)
        t_ours = best_time(lambda dt=dt: ours(dt))
        t_dop = best_time(dop, repeats=2 if quick else 5, min_time=0.0)
        ns_step = min(ns_step, t_ours / steps * 1e9)
        print(f"  {label:<32}{sol.nfev:>10}{err_dop:10.2e}{t_dop * 1e3:11.1f}   "
              f"{f'{dt:.3g} ({steps})':<20}{err_rk4:10.2e}{t_ours * 1e3:11.3f}{t_ours / steps * 1e9:9.1f}"
              f"{t_dop / t_ours:15.0f}x")
    n_np = 1000 if quick else 5000
    dt = 1e-3
    t_np = best_time(lambda: numpy_rk4(f, x0, 0.0, dt, n_np), repeats=2, min_time=0.0) / n_np
    t_k = best_time(lambda: ours(dt)) / round(t_end / dt)
    print(f"  per RK4 step at dt=1e-3: flutter_gym kernel {t_k * 1e9:.1f} ns, plain-numpy RK4 of the same "
          f"equations {t_np * 1e9:.0f} ns: ours faster by {t_np / t_k:.0f}x")
    return ns_step


def run_core(quick: bool) -> None:
    ns_level = run_single("level flight", fg.ConstantPullUp(1.0), quick)
    ns_pulse = run_single("half-sine pull-up", MANEUVER, quick)

    n = CASE.n_modes
    x0 = default_initial_state(n)
    mod = kernels.kernels_for(n)
    b = 64 if quick else 256
    steps_b = 2000 if quick else 10000
    params = [fg.PanelParams(lam=150.0 + i * 0.1, rx=-3.0 * np.pi**2) for i in range(b)]
    coefs = np.stack([kernels.pack(fg.coefficients(q)) for q in params])
    kinds, tabs = encode_maneuvers([fg.ConstantPullUp(2.0)] * b, [q.ag_over_v0sq for q in params])
    x0s = np.tile(x0, (b, 1))
    out = np.empty((b, 2, 2 * n))
    done = np.empty(b, dtype=np.int64)
    batch = lambda: mod.integrate_batch(coefs, kinds, tabs, x0s, 0.0, 1e-3, steps_b, steps_b, out, done)  # noqa: E731
    t_batch = best_time(batch, repeats=3)
    batch_1 = lambda: mod.integrate_batch_serial(coefs, kinds, tabs, x0s, 0.0, 1e-3, steps_b, steps_b, out, done)  # noqa: E731
    t_batch_1 = best_time(batch_1, repeats=3)
    single_b = lambda: mod.integrate_single(coefs[0], kinds[0], tabs[0], x0, 0.0, 1e-3, steps_b, steps_b, out[0])  # noqa: E731
    t_single_b = best_time(single_b, repeats=3)
    # the plain, competent numba RK4 on the same panels
    cs = [fg.coefficients(q) for q in params]
    om = np.array([float(q.omega(2.0)) for q in params])
    G, P, D, V = (np.stack([getattr(q, name) for q in cs]) for name in ("G", "p", "d", "v"))
    delta, gamma = np.array([q.delta for q in cs]), np.array([q.gamma for q in cs])
    work = np.zeros((b, 6, 2 * n))
    plain_1 = lambda: plain_numba_rk4(G[0], P[0], D[0], V[0], cs[0].cubic, cs[0].s2, delta[0], gamma[0], om[0], x0,  # noqa: E731
                                      1e-3, steps_b, work[0])
    t_plain_direct = best_time(plain_1, repeats=3)
    # the same source as the callee of a prange over one panel: numba compiles it a second
    # time inside the parfor's library, and on some CPUs that copy runs much faster; the
    # baseline is the faster of the two, so that no ratio rests on the slower compile
    plain_in_prange = lambda: plain_numba_rk4_batch(G[:1], P[:1], D[:1], V[:1], cs[0].cubic, cs[0].s2,  # noqa: E731
                                                    delta[:1], gamma[:1], om[:1], x0s[:1], 1e-3, steps_b, work[:1])
    t_plain_prange = best_time(plain_in_prange, repeats=3)
    t_plain_1 = min(t_plain_direct, t_plain_prange)
    plain_b = lambda: plain_numba_rk4_batch(G, P, D, V, cs[0].cubic, cs[0].s2, delta, gamma, om, x0s, 1e-3,  # noqa: E731
                                            steps_b, work)
    t_plain_b = best_time(plain_b, repeats=3)
    spec = specialised_numba_rk4(n)
    c0 = cs[0]
    spec_1 = lambda: spec(c0.lam, np.diag(c0.G) - c0.lam * np.diag(aero_pattern(n)),  # noqa: E731
                          P[0] + om[0] * V[0], delta[0], gamma[0] * om[0] ** 2, c0.kappa, x0, 1e-3, steps_b, work[0])
    t_spec_1 = best_time(spec_1, repeats=3)
    agree_spec = float(np.max(np.abs(spec_1().copy() - plain_1())))
    ref = plain_1().copy()
    mod.integrate_single(coefs[0], kinds[0], tabs[0], x0, 0.0, 1e-3, steps_b, steps_b, out[0])
    agree = float(np.max(np.abs(out[0, 1] - ref)))
    ns_panel = t_batch / (b * steps_b) * 1e9
    ns_panel_1 = t_batch_1 / (b * steps_b) * 1e9
    ns_single, ns_plain_1 = t_single_b / steps_b * 1e9, t_plain_1 / steps_b * 1e9
    ns_plain_b = t_plain_b / (b * steps_b) * 1e9
    print(f"[core] against a plain, competent numba RK4 (bench.plain_numba_rk4: loops over range(N), "
          f"preallocated, no allocation per step), {n} modes, constant pull-up n = 2, {steps_b} steps, "
          f"{numba.get_num_threads()} threads; final states agree to {agree:.1e}")
    print(f"  {'implementation':<52}{'ns/panel-step':>14}{'Mpanel-steps/s':>16}")
    for label, per in (("flutter_gym single kernel (integrate_single)", ns_single),
                       ("plain numba RK4, one trajectory, called directly", t_plain_direct / steps_b * 1e9),
                       ("the same, inside a prange over one panel", t_plain_prange / steps_b * 1e9),
                       (f"flutter_gym batched kernel (integrate_batch), B = {b}", ns_panel),
                       (f"flutter_gym batched kernel, one thread, B = {b}", ns_panel_1),
                       (f"plain numba RK4 over B = {b} panels in a prange", ns_plain_b),
                       ("numba RK4 specialised to N, A, r^2 (reference)", t_spec_1 / steps_b * 1e9)):
        print(f"  {label:<52}{per:14.2f}{1e3 / per:16.1f}")
    r_single, r_batch = ns_single / ns_plain_1, ns_plain_b / ns_panel
    print(f"  single trajectory: ours takes {r_single:.2f}x the plain kernel's time per step, the faster "
          f"of its two compiles "
          f"(target <= 0.3x: {'met' if r_single <= 0.3 else 'NOT met'})")
    print(f"  batch B = {b}: ours runs {r_batch:.1f}x the plain kernel's panel-steps per second "
          f"(target >= 12x: {'met' if r_batch >= 12.0 else 'NOT met'}); "
          f"{ns_plain_1 / ns_panel:.1f}x the plain single-trajectory loop; on one thread each "
          f"(integrate_batch_serial against the plain kernel panel after panel) {ns_plain_1 / ns_panel_1:.1f}x")
    print(f"  reference: against the numba RK4 specialised to N (bench.specialised_numba_rk4, agrees to "
          f"{agree_spec:.1e}) ours single takes {ns_single / (t_spec_1 / steps_b * 1e9):.2f}x its time per step")
    print(f"  summary: {ns_level:.1f} ns per RK4 step (single, level flight), {ns_pulse:.1f} (half-sine pulse); "
          f"{ns_panel:.2f} ns per panel-step (batched)")


SECTIONS = {
    "core": None,
    "flutter": "bench_analysis_flutter.py",
    "sweeps": "bench_analysis_sweeps.py",
    "env": "bench_env.py",
    "randomized": "bench_randomized.py",
    "landing": "bench_landing.py",
    "planning": "bench_planning.py",
    "render": "bench_render.py",
    "continuation": "bench_continuation.py",
    "subnormal": "bench_subnormal.py",
    "threads": "bench_threads_under_load.py",
}
#: Sections run only when named (``--only``): they time other things than the claims' kernels
#: or load the machine on purpose (planning: minutes of MPC episodes).
OPT_IN = ("continuation", "subnormal", "threads", "planning")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (same comparisons)")
    ap.add_argument("--only", choices=sorted(SECTIONS), action="append", help="run only these sections")
    args = ap.parse_args(argv)
    print(f"flutter_gym {fg.__version__} | {cpu_description()} | numpy {np.__version__} | numba {numba.__version__} | "
          f"python {sys.version.split()[0]}")
    t0 = time.perf_counter()
    for name, file in SECTIONS.items():
        if (args.only and name not in args.only) or (not args.only and name in OPT_IN):
            continue
        if file is None:
            run_core(args.quick)
            continue
        importlib.import_module(f"{__package__ or 'flutter_gym.benchmarks'}.{file[:-3]}").run(quick=args.quick)
    print(f"bench done in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
