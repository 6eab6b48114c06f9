"""Options and conversions shared by the ``flutter-gym`` commands."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..maneuvers import ConstantPullUp, Maneuver, ScheduledPullUp, SinusoidalPullUp
from ..params import DAMPING_CONVENTIONS, PanelParams
from ..validation import InputError

__all__ = [
    "add_maneuver_arguments",
    "add_params_arguments",
    "json_safe",
    "maneuver_from_args",
    "params_from_args",
    "save_figure",
]


def add_params_arguments(ap: argparse.ArgumentParser) -> None:
    """Flags for every :class:`PanelParams` field (defaults: the paper's base values)."""
    d = PanelParams()
    g = ap.add_argument_group("panel parameters (docs/model.md)")
    g.add_argument("--n-modes", type=int, default=d.n_modes, help="Galerkin modes (default %(default)s)")
    g.add_argument("--lam", type=float, default=d.lam, help="dynamic pressure lambda (default %(default)s)")
    rx = g.add_mutually_exclusive_group()
    rx.add_argument("--rx", type=float, default=None, help="in-plane load Rx (< 0: compression)")
    rx.add_argument("--rx-over-pi2", type=float, default=None, help="in-plane load in units of pi^2, e.g. -3")
    g.add_argument("--pressure", type=float, default=d.pressure, help="static pressure P")
    g.add_argument("--mach", type=float, default=d.mach)
    g.add_argument("--mu-over-mach", type=float, default=d.mu_over_mach)
    g.add_argument("--alpha", type=float, default=d.alpha, help="support-stiffness factor")
    g.add_argument("--nu", type=float, default=d.nu, help="Poisson's ratio")
    g.add_argument("--h-over-a", type=float, default=d.h_over_a)
    g.add_argument("--ag-over-v0sq", type=float, default=d.ag_over_v0sq)
    g.add_argument("--sensor-z", type=float, default=d.sensor_z)
    g.add_argument("--damping", choices=DAMPING_CONVENTIONS, default=d.damping)


def params_from_args(args: argparse.Namespace) -> PanelParams:
    """The :class:`PanelParams` of the flags of :func:`add_params_arguments`."""
    rx = args.rx if args.rx is not None else (args.rx_over_pi2 or 0.0) * math.pi**2
    return PanelParams(
        n_modes=args.n_modes,
        lam=args.lam,
        rx=rx,
        pressure=args.pressure,
        mach=args.mach,
        mu_over_mach=args.mu_over_mach,
        alpha=args.alpha,
        nu=args.nu,
        h_over_a=args.h_over_a,
        ag_over_v0sq=args.ag_over_v0sq,
        sensor_z=args.sensor_z,
        damping=args.damping,
    )


def add_maneuver_arguments(ap: argparse.ArgumentParser) -> None:
    """Flags of a load-factor history: constant, the paper's half-sine, or scheduled knots."""
    g = ap.add_argument_group("maneuver")
    g.add_argument("--maneuver", choices=("constant", "sinusoidal", "scheduled"), default="constant")
    g.add_argument(
        "--load-factor",
        type=float,
        default=1.0,
        help="constant: n; sinusoidal: amplitude n of the half-sine (default %(default)s)",
    )
    g.add_argument("--pull-start", type=float, default=0.0, help="sinusoidal: start time t1")
    g.add_argument("--pull-end", type=float, default=10.0, help="sinusoidal: end time t2")
    g.add_argument(
        "--schedule",
        type=str,
        default=None,
        help="scheduled: 't:n,t:n,...' knots of a piecewise-linear n(tau), e.g. '0:1,2:3,5:1'",
    )


def maneuver_from_args(args: argparse.Namespace) -> Maneuver:
    """The :class:`Maneuver` of the flags of :func:`add_maneuver_arguments`."""
    if args.maneuver == "constant":
        return ConstantPullUp(args.load_factor)
    if args.maneuver == "sinusoidal":
        return SinusoidalPullUp(args.load_factor, args.pull_start, args.pull_end)
    if not args.schedule:
        raise InputError("--maneuver scheduled needs --schedule 't:n,t:n,...'")
    try:
        knots = [tuple(float(v) for v in item.split(":")) for item in args.schedule.split(",")]
        times, loads = zip(*knots)
    except ValueError:
        raise InputError(
            f"--schedule must look like '0:1,2:3,5:1' (time:load_factor pairs), got {args.schedule!r}"
        ) from None
    return ScheduledPullUp(times, loads)


def json_safe(obj: Any) -> Any:
    """``obj`` as plain JSON values: arrays and tuples as lists, numpy scalars as Python
    numbers, every non-finite float as None (JSON has no NaN/inf)."""
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def save_figure(fig: Any, path: str | Path) -> str:
    """Save a matplotlib figure at 120 dpi, creating the parent folders; returns the path."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return str(path)
