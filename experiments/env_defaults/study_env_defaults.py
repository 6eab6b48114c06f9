"""Study behind the defaults of PanelFlutterPullUp-v0 (numbers quoted in
docs/environments.md and the env docstring).

1. Time scale of the assumed panel and the g-onset limit in tau units.
2. The two coexisting limit cycles at lam = 150, Rx = -3 pi^2 (amplitudes, periods,
   mean (w/h)^2, observation ranges).
3. Open-loop half-sine pulses (fg.SinusoidalPullUp, no rate limit) from 64 equally spaced
   phases of the large cycle: the fraction that ends on the small cycle, for a grid of
   amplitudes and durations (marking those the default g-onset limit allows).
4. Open-loop policies in the default env (64 seeds each): return, turn met, small-cycle
   fraction, largest |w/h| (for the structural limit), turn impulse achievable; and how
   much the timing of the return to level flight matters (8 switch times).
5. The online chaos estimate (EMA of the shadow-trajectory FTLE) on periodic, chaotic and
   fixed-point responses for three averaging windows, and the reference largest Lyapunov
   exponent of fg.lyapunov_exponent.
6. Rendered frames saved as experiments/env_defaults/figures/env_frame_{default,chaotic}.png.

    python experiments/env_defaults/study_env_defaults.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flutter_gym as fg
from flutter_gym.envs import PRESETS, PanelFlutterPullUpEnv, PanelFlutterPullUpVectorEnv
from flutter_gym.envs.config import ALUMINIUM, G0, EnvConfig, panel_time_scale
from flutter_gym.envs.core import attractor_samples

SMALL_THRESHOLD = 0.5  # max |w/h| over the final window below this: the small cycle


def final_cycle_amplitude(
    params: fg.PanelParams, x: np.ndarray, n_end: np.ndarray, rate: float, t_level: float = 30.0
) -> np.ndarray:
    """max |w/h| over the last 3 tau after ramping n back to 1 at ``rate`` and flying level."""
    mans = []
    for n in n_end:
        tr = abs(n - 1.0) / rate
        mans.append(fg.ScheduledPullUp((0.0, max(tr, 1e-6)), (float(n), 1.0)))
    traj = fg.simulate([params] * len(mans), mans, t_level, dt=1e-3, x0=x, record_dt=1e-2)
    return np.abs(traj.w[:, -300:]).max(axis=1)


def section_scale(cfg: EnvConfig) -> None:
    print("== 1. time scale and g-onset limit ==")
    p = cfg.params
    a = ALUMINIUM["a"]
    v0 = np.sqrt(a * G0 / p.ag_over_v0sq)
    print(
        f"aluminium panel E = {ALUMINIUM['E']:.3g} Pa, rho_m = {ALUMINIUM['rho_m']:.0f} kg/m^3, a = {a} m, "
        f"h = {a * p.h_over_a * 1e3:.2f} mm: tau = {panel_time_scale(p.h_over_a, p.nu):.4f} s"
    )
    print(
        f"a g/v0^2 = {p.ag_over_v0sq:g} with a = {a} m -> v0 = {v0:.0f} m/s (M = {p.mach} at a sound speed of "
        f"{v0 / p.mach:.0f} m/s)"
    )
    print(
        f"g-onset limit {cfg.onset_rate_limit:g} g/s = {cfg.rate_per_tau:.4f} per tau; episode "
        f"{cfg.maneuver_window:g} + {cfg.coast_window:g} tau = "
        f"{(cfg.maneuver_window + cfg.coast_window) * cfg.tau_seconds:.3f} s"
    )
    w = cfg.maneuver_window
    r = cfg.rate_per_tau
    t_up = (cfg.n_max - 1.0) / r
    j_max = 0.5 * r * w**2 if t_up >= w else 0.5 * r * t_up**2 + (cfg.n_max - 1.0) * (w - t_up)
    print(
        f"largest turn impulse inside the window (full command from n = 1): J_max = {j_max:.1f}; required "
        f"J_req = {cfg.required_turn:g} = {cfg.required_turn / j_max:.0%} of it; flight-path change "
        f"(g/v0) J tau_s = {np.degrees(G0 / v0 * cfg.required_turn * cfg.tau_seconds):.3f} deg"
    )


def section_cycles(cfg: EnvConfig) -> None:
    print("== 2. the two limit cycles (n = 1) ==")
    p = cfg.params
    s = fg.coefficients(p).sensor
    n = p.n_modes
    r2 = np.arange(1, n + 1) ** 2
    for name in ("large_lco", "small_lco"):
        orb = attractor_samples(p, cfg.dt, name)
        w = orb[:, :n] @ s
        obs_pos = np.abs(orb[:, :n] * r2 / 0.5).max()
        obs_rate = np.abs(orb[:, n:] * r2 / 10.0).max()
        print(
            f"{name:10s} max|w/h| = {np.abs(w).max():.3f}  period = {orb.shape[0] * cfg.dt:.3f} tau  "
            f"mean (w/h)^2 = {np.mean(w**2):.4f}  max |obs| positions {obs_pos:.2f}, rates {obs_rate:.2f}"
        )


def section_pulses(cfg: EnvConfig, quick: bool) -> None:
    print("== 3. open-loop half-sine pulses from 64 phases of the large cycle (then 30 tau level) ==")
    p = cfg.params
    orb = attractor_samples(p, cfg.dt, "large_lco")
    m = 64
    x0 = orb[(np.arange(m) * orb.shape[0]) // m]
    amps = (1.5, 2.0, 3.0, 4.0, 6.0)
    durs = (2.0, 5.0, 10.0, 20.0) if quick else (1.0, 2.0, 5.0, 10.0, 20.0)
    print("fraction ending on the small cycle; * = peak dn/dtau within the default g-onset limit")
    print("  n_amp \\ duration " + "".join(f"{d:>9g}" for d in durs))
    fractions = []
    for amp in amps:
        row = []
        for d in durs:
            man = fg.SinusoidalPullUp(load_factor=amp, t_start=0.0, t_end=d)
            traj = fg.simulate([p] * m, [man] * m, d + 30.0, dt=cfg.dt, x0=x0, record_dt=1e-2)
            frac = float(np.mean(np.abs(traj.w[:, -300:]).max(axis=1) < SMALL_THRESHOLD))
            ok = np.pi * (amp - 1.0) / d <= cfg.rate_per_tau
            row.append(f"{frac:8.2f}{'*' if ok else ' '}")
            fractions.append(frac)
        print(f"  {amp:5g}            " + "".join(row))
    print(f"over the grid: median {np.median(fractions):.2f}, max {np.max(fractions):.2f}")


def _policy_rollout(cfg_kw: dict, policy, seeds: int) -> dict[str, float]:
    venv = PanelFlutterPullUpVectorEnv(num_envs=seeds, **cfg_kw)
    cfg = venv.cfg
    venv.reset(seed=1000)
    ret = np.zeros(seeds)
    wmax = np.zeros(seeds)
    progress_at_window = np.zeros(seeds)
    alive = np.ones(seeds, dtype=bool)
    terminated = np.zeros(seeds, dtype=bool)
    for k in range(cfg.episode_steps):
        t = k * cfg.control_interval
        a = np.full((seeds, 1), policy(t, cfg), dtype=np.float32)
        _, r, te, tr, info = venv.step(a)
        ret += np.where(alive, r, 0.0)
        wmax = np.maximum(wmax, np.where(alive, np.maximum(-info["w_min"], info["w_max"]), 0.0))
        if k + 1 == cfg.maneuver_steps:
            progress_at_window = np.where(alive, info["turn_progress"], progress_at_window)
        terminated |= te & alive
        alive &= ~(te | tr)
        if k + 1 == cfg.episode_steps:
            x_end = info["panel_state"].copy()
            n_end = info["load_factor"].copy()
    ok = ~terminated
    amp = np.full(seeds, np.nan)
    if ok.any():
        amp[ok] = final_cycle_amplitude(cfg.params, x_end[ok], n_end[ok], cfg.rate_per_tau)
    return {
        "small_per_seed": amp < SMALL_THRESHOLD,
        "return": float(ret.mean()),
        "turn_met": float(np.mean(progress_at_window >= 1.0)),
        "small": float(np.mean(amp < SMALL_THRESHOLD)),
        "terminated": float(terminated.mean()),
        "wmax": float(wmax.max()),
        "progress": float(progress_at_window.mean()),
    }


def section_policies(cfg: EnvConfig, quick: bool) -> None:
    print("== 4. open-loop policies in the default env (64 seeds each) ==")
    seeds = 32 if quick else 64
    to_action = cfg.action_of

    w = cfg.maneuver_window
    amp = cfg.required_turn * np.pi / (2.0 * w)  # half-sine over the window with J = J_req
    n_const = 1.0 + cfg.required_turn / w * 1.25  # constant command, margin for the ramp
    policies = {
        "level flight (n = 1)": lambda t, c: -1.0,
        f"half-sine, J = J_req (n_peak {1 + amp:.2f})": lambda t, c: to_action(1.0 + amp * np.sin(np.pi * t / w)),
        f"constant n = {n_const:.2f}": lambda t, c: to_action(n_const),
        "constant n = 3": lambda t, c: to_action(3.0),
        "full command (n = 6)": lambda t, c: 1.0,
    }
    print(
        f"{'policy':34s} {'return':>9s} {'turn met':>9s} {'J/J_req':>8s} {'small LCO':>10s} "
        f"{'terminated':>10s} {'max|w/h|':>9s}"
    )
    for name, pol in policies.items():
        res = _policy_rollout({}, pol, seeds)
        print(
            f"{name:34s} {res['return']:9.1f} {res['turn_met']:9.2f} {res['progress']:8.2f} {res['small']:10.2f} "
            f"{res['terminated']:10.2f} {res['wmax']:9.3f}"
        )
    # Timing matters: n = 3, then level-flight command from t_d; 8 values of t_d one
    # control step apart (0.8 tau, more than the large cycle's period).
    delays = 14.0 + 0.1 * np.arange(8)
    hits = []
    for td in delays:
        res = _policy_rollout({}, lambda t, c, td=td: to_action(3.0) if t < td - 1e-9 else -1.0, seeds)
        hits.append(res["small_per_seed"])
    hits = np.array(hits)
    print(
        f"n = 3 until t_d, then n = 1: small-cycle fraction per t_d in {delays[0]:g}..{delays[-1]:g} tau: "
        + " ".join(f"{h:.2f}" for h in hits.mean(axis=1))
    )
    print(
        f"  best single t_d {hits.mean(axis=1).max():.2f}; choosing t_d per episode (an oracle that knows the "
        f"phase) {hits.any(axis=0).mean():.2f} of the seeds"
    )


def section_chaos(quick: bool) -> None:
    print("== 5. online chaos estimate (EMA of the shadow FTLE, 1/tau), constant n, 100 tau ==")
    cases = {
        "large LCO (lam 150, Rx -3pi^2, n 1)": ({}, 1.0),
        "small LCO (same, start small_lco)": ({"start": "small_lco"}, 1.0),
        "chaotic preset (lam 200, Rx -4pi^2, n 1)": (PRESETS["chaotic"], 1.0),
        "lam 140, Rx -3pi^2, n 1.2": ({"params": fg.PanelParams(lam=140.0, rx=-3 * np.pi**2), "start": "paper"}, 1.2),
        "fixed point (P 60, lam 355, n 1)": (PRESETS["maneuver_induced_flutter"], 1.0),
    }
    windows = (2.0, 5.0, 10.0)
    steps = 600 if quick else 1000
    print(f"{'case':42s} {'LLE ref':>8s} " + "".join(f"   EMA {w:g} tau: mean [min, max]" for w in windows))
    for name, (kw, n) in cases.items():
        cols = []
        for cw in windows:
            env = PanelFlutterPullUpEnv(maneuver_window=steps * 0.1, coast_window=0.0, chaos_window=cw, **kw)
            env.reset(seed=0)
            a = np.array([env.cfg.action_of(n)], np.float32)
            vals = []
            for _ in range(steps):
                _, _, te, _, info = env.step(a)
                vals.append(info["chaos"])
                if te:
                    break
            v = np.array(vals[200:])
            cols.append(f"   {v.mean():+7.3f} [{v.min():+6.3f}, {v.max():+6.3f}]     ")
            x_end = info["panel_state"]
        params = env.params
        lle = fg.lyapunov_exponent(
            params,
            fg.ConstantPullUp(n),
            t_transient=20.0 if quick else 50.0,
            t_measure=100.0 if quick else 300.0,
            x0=x_end,
        )
        print(f"{name:42s} {lle:+8.3f} " + "".join(cols))


def save_frames() -> None:
    """Rendered frames of the default env (3 tau into a constant n = 3 pull-up) and of the
    chaotic preset, as experiments/env_defaults/figures/env_frame_*.png."""
    from pathlib import Path

    import matplotlib.image as mpimg

    out = Path(__file__).resolve().parent / "figures"
    out.mkdir(exist_ok=True)
    print("== 6. rendered frames ==")
    for name, kw, n in (("default", {}, 3.0), ("chaotic", PRESETS["chaotic"], 1.0)):
        env = PanelFlutterPullUpEnv(render_mode="rgb_array", **kw)
        env.reset(seed=0)
        a = np.array([env.cfg.action_of(n)], np.float32)
        for _ in range(30):
            env.step(a)
        frame = env.render()
        path = out / f"env_frame_{name}.png"
        mpimg.imsave(path, frame)
        print(f"{path.relative_to(out.parent.parent)}: {frame.shape} {frame.dtype}")
        env.close()


def main(quick: bool = False) -> None:
    t0 = time.time()
    cfg = EnvConfig()
    section_scale(cfg)
    section_cycles(cfg)
    section_pulses(cfg, quick)
    section_policies(cfg, quick)
    section_chaos(quick)
    save_frames()
    print(f"(study took {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="coarser grids, fewer seeds")
    main(parser.parse_args().quick)
