"""Phase plane of one landing: the adaptive sensor MPC (or a shipped learned policy,
``--policy NAME``) walks the panel from the large limit cycle onto the small one
(figures/landing_phase_plane.png).

The episode is flown in the landing task's vector env (one lane, test seed ``--seed``); the
load-factor history it flew (the rate-limited ramps between control steps, rebuilt from the
commands) is then simulated again with ``fg.simulate`` from the state after the first
control step, recorded finely, with 30 tau of level flight after the episode. The large
level-flight cycle at the episode's ``lam`` is drawn behind it.

    python experiments/landing/phase_plane.py [--seed 3000000] [--out figures/landing_phase_plane.png]
    python experiments/landing/phase_plane.py --policy residual_landing \
        --out experiments/landing/figures/landing_phase_plane_residual.png
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import flutter_gym as fg  # noqa: E402
from flutter_gym.controllers.landing_mpc import adaptive_mpc  # noqa: E402
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv  # noqa: E402

HERE = Path(__file__).resolve().parent


def controller(name: str | None, cfg) -> tuple[object, str]:
    """The adaptive MPC, or the shipped learned policy ``name`` flown as the harness flies it."""
    if name is None:
        return adaptive_mpc(cfg), "adaptive sensor MPC"
    from flutter_gym.evaluation.landing_learned import LearnedLandingController
    from flutter_gym.evaluation.learned import load_manifest

    shipped = {p.name: p for p in load_manifest()}
    if name not in shipped:
        raise SystemExit(f"phase_plane.py: no shipped policy {name!r}; shipped: {sorted(shipped)}")
    return LearnedLandingController(shipped[name]), f"learned policy {name}"


def fly(seed: int, name: str | None = None) -> dict:
    """The episode's states, commands and load factors per control step."""
    venv = PanelFlutterPullUpLandingVectorEnv(1)
    cfg = venv.cfg
    ctrl, title = controller(name, cfg)
    obs, info = venv.reset(seed=[seed])
    lam = float(np.asarray(info["context"]["lam"])[0])
    ctrl.reset(venv)
    states, loads, cmds, landed = [], [], [], None
    for k in range(cfg.episode_steps):
        a = np.asarray(ctrl.act(obs, k, k * cfg.control_interval), dtype=np.float32).reshape(1, 1)
        obs, _, term, trunc, info = venv.step(a)
        states.append(np.asarray(info["panel_state"])[0].copy())
        loads.append(float(np.asarray(info["load_factor"])[0]))
        cmds.append(float(cfg.load_factor_of(float(np.clip(a[0, 0], -1, 1)))))
        if "landed" in info:
            landed = bool(np.asarray(info["landed"])[0])
        if term[0] or trunc[0]:
            break
    return {
        "cfg": cfg,
        "lam": lam,
        "states": np.array(states),
        "loads": np.array(loads),
        "cmds": cmds,
        "landed": landed,
        "title": title,
    }


def schedule(cfg, loads: np.ndarray, cmds: list[float]) -> fg.ScheduledPullUp:
    """The flown n(tau) from the state after step 0: a ramp at the g-onset limit towards each
    step's command, held once reached (the env's rate limiter)."""
    T, rate = cfg.control_interval, cfg.rate_per_tau
    times, values = [T], [loads[0]]
    for k in range(1, len(loads)):
        t0, n0, cmd = k * T, loads[k - 1], cmds[k] if k < cfg.maneuver_steps else 1.0
        reach = abs(cmd - n0) / rate
        if 1e-12 < reach < T - 1e-12:
            times.append(t0 + reach)
            values.append(cmd)
        times.append(t0 + T)
        values.append(loads[k])
    return fg.ScheduledPullUp(tuple(times), tuple(values))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=3_000_000, help="test seed of the episode (default %(default)s)")
    ap.add_argument("--out", type=str, default=str(HERE / "figures" / "landing_phase_plane.png"))
    ap.add_argument("--policy", default=None, help="a shipped learned landing policy (default: the adaptive MPC)")
    args = ap.parse_args()
    ep = fly(args.seed, args.policy)
    cfg = ep["cfg"]
    params = dataclasses.replace(cfg.params, lam=ep["lam"])
    man = schedule(cfg, ep["loads"], ep["cmds"])
    t_episode = cfg.control_interval * len(ep["loads"])
    tr = fg.simulate(
        params,
        man,
        t_end=t_episode + 30.0,
        dt=cfg.dt,
        x0=ep["states"][0],
        record_dt=0.005,
        t_start=cfg.control_interval,
    )
    phi = np.sin(np.arange(1, params.n_modes + 1) * np.pi * params.sensor_z)
    wdot = tr.adot @ phi
    big = fg.simulate(params, None, t_end=60.0, x0=ep["states"][0], record_dt=0.005)
    fig, (ax, axn) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.3, 1]})
    m = big.t > 40.0
    ax.plot(big.w[m], (big.adot @ phi)[m], color="0.6", lw=2.5, label="large cycle (level flight)", zorder=1)
    win = cfg.maneuver_window
    for sel, colour, label in (
        (tr.t <= win, "tab:red", f"pull-up window (0-{win:g} tau)"),
        (tr.t > win, "tab:blue", "level flight after it"),
    ):
        ax.plot(tr.w[sel], wdot[sel], color=colour, lw=0.6, alpha=0.8, label=label, zorder=2)
    last = tr.t > tr.t[-1] - 5.0
    ax.plot(tr.w[last], wdot[last], color="k", lw=1.2, label="last 5 tau: the small cycle", zorder=3)
    ax.set_xlabel("w/h at z/a = 0.75")
    ax.set_ylabel("(w/h)' at z/a = 0.75")
    ax.set_title(f"{ep['title']}, lam = {ep['lam']:.2f} (hidden), landed: {ep['landed']}")
    ax.legend(loc="upper right", fontsize=8)
    axn.plot(tr.t, tr.w, lw=0.4, color="tab:gray", label="w/h")
    axn2 = axn.twinx()
    axn2.plot(tr.t, tr.load_factor, color="tab:red", label="load factor n")
    axn.axvline(win, color="k", ls=":")
    axn.set_xlabel("tau")
    axn.set_ylabel("w/h")
    axn2.set_ylabel("load factor n")
    axn.set_title("time history (dotted: end of the window)")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    amp = float(np.max(np.abs(tr.w[last])))
    print(
        f"seed {args.seed}: lam {ep['lam']:.3f}, env landed {ep['landed']}; re-simulated last-5-tau max |w/h| "
        f"{amp:.3f} ({'small' if amp < 0.5 else 'large'} cycle); saved {args.out}"
    )


if __name__ == "__main__":
    main()
