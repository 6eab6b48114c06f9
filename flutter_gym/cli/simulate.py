"""``flutter-gym simulate``: integrate one trajectory of Eq. 20 and summarise it."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..params import PanelParams
from ..plotting import plot_response
from ..simulate import SimulationDiverged, Trajectory, simulate
from ..validation import InputError, positive
from .common import (
    add_maneuver_arguments,
    add_params_arguments,
    json_safe,
    maneuver_from_args,
    params_from_args,
    save_figure,
)

__all__ = ["add_parser", "run", "summarize"]


def _x0_from_arg(text: str | None, n: int) -> np.ndarray | None:
    if text is None or text == "paper":
        return None
    vals = np.array([float(v) for v in text.split(",")])
    if vals.size != 2 * n:
        raise InputError(f"--x0 needs {2 * n} comma-separated numbers (a_1..a_N, a_1'..a_N'), got {vals.size}")
    return vals


def summarize(traj: Trajectory, tail: float) -> dict[str, Any]:
    """Summary of a single trajectory over the last ``tail`` fraction of its records."""
    keep = traj.t >= traj.t[0] + (1.0 - tail) * (traj.t[-1] - traj.t[0])
    w = traj.w[keep]
    return {
        "t_end": float(traj.t[-1]),
        "records": int(traj.t.size),
        "tail_from": float(traj.t[keep][0]),
        "w_min": float(np.min(w)),
        "w_max": float(np.max(w)),
        "w_rms": float(np.sqrt(np.mean(w**2))),
        "final_state": [float(v) for v in traj.x[-1]],
        "diverged": bool(traj.diverged),
    }


def run(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym simulate``."""
    positive("--dt", args.dt)
    params = params_from_args(args)
    man = maneuver_from_args(args)
    x0 = _x0_from_arg(args.x0, params.n_modes)
    record_dt = args.record_dt if args.record_dt is not None else args.dt * max(1, round(0.002 / args.dt))
    t0 = time.perf_counter()
    try:
        traj = simulate(params, man, args.t_end, dt=args.dt, x0=x0, record_dt=record_dt)
    except SimulationDiverged as err:
        traj = err.trajectory
        print(f"flutter-gym simulate: {err}", file=sys.stderr)
    elapsed = time.perf_counter() - t0
    summary = {
        "params": asdict(params),
        "maneuver": repr(man),
        "dt": args.dt,
        "elapsed_s": elapsed,
        **summarize(traj, args.tail),
    }
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        np.savez(
            args.out,
            t=traj.t,
            a=traj.a,
            adot=traj.adot,
            w=traj.w,
            load_factor=traj.load_factor,
            summary=json.dumps(json_safe(summary), allow_nan=False),
        )
        summary["out"] = str(args.out)
    if args.plot:
        fig = plot_response(traj, title=f"{_short(params)}, {man!r}", tail=args.tail)
        summary["plot"] = save_figure(fig, args.plot)
    if args.json:
        print(json.dumps(json_safe(summary), indent=2, allow_nan=False))
    else:
        print(f"{_short(params)} | {man!r}")
        print(f"  tau 0..{summary['t_end']:g} with dt={args.dt:g} in {elapsed:.3f} s")
        print(
            f"  w/h at z/a={params.sensor_z:g} over tau >= {summary['tail_from']:.4g}: "
            f"min {summary['w_min']:+.4f}, max {summary['w_max']:+.4f}, rms {summary['w_rms']:.4f}"
        )
        for key in ("out", "plot"):
            if key in summary:
                print(f"  saved {summary[key]}")
    return 1 if traj.diverged else 0


def _short(p: PanelParams) -> str:
    return f"lam={p.lam:g}, Rx={p.rx / math.pi**2:g} pi^2, P={p.pressure:g}, N={p.n_modes}"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``flutter-gym simulate``."""
    sim = subparsers.add_parser("simulate", help="integrate one trajectory of Eq. 20 and summarise it")
    add_params_arguments(sim)
    add_maneuver_arguments(sim)
    g = sim.add_argument_group("integration and output")
    g.add_argument("--t-end", type=float, default=50.0, help="final tau (default %(default)s)")
    g.add_argument("--dt", type=float, default=1e-3, help="RK4 step (default %(default)s)")
    g.add_argument("--record-dt", type=float, default=None, help="record spacing, a multiple of dt (default ~0.002)")
    g.add_argument("--x0", type=str, default="paper", help="'paper' (a_1' = 1) or 2N comma-separated numbers")
    g.add_argument("--tail", type=float, default=0.25, help="fraction of the run summarised (default %(default)s)")
    g.add_argument("--json", action="store_true", help="print the summary as JSON")
    g.add_argument("--plot", type=str, default=None, help="save time history + phase plane to this PNG")
    g.add_argument("--out", type=str, default=None, help="save the trajectory to this .npz")
    sim.set_defaults(func=run)
