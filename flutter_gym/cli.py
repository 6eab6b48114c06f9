"""The ``flutter-gym`` command: simulate, sweep and bench (``--json`` for machine output)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .maneuvers import ConstantPullUp, Maneuver, ScheduledPullUp, SinusoidalPullUp
from .params import DAMPING_CONVENTIONS, PanelParams
from .simulate import SimulationDiverged, Trajectory, simulate

__all__ = ["add_params_arguments", "main", "maneuver_from_args", "params_from_args"]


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
    rx = args.rx if args.rx is not None else (args.rx_over_pi2 or 0.0) * math.pi**2
    return PanelParams(
        n_modes=args.n_modes, lam=args.lam, rx=rx, pressure=args.pressure, mach=args.mach,
        mu_over_mach=args.mu_over_mach, alpha=args.alpha, nu=args.nu, h_over_a=args.h_over_a,
        ag_over_v0sq=args.ag_over_v0sq, sensor_z=args.sensor_z, damping=args.damping,
    )


def _add_maneuver_arguments(ap: argparse.ArgumentParser) -> None:
    g = ap.add_argument_group("maneuver")
    g.add_argument("--maneuver", choices=("constant", "sinusoidal", "scheduled"), default="constant")
    g.add_argument("--load-factor", type=float, default=1.0,
                   help="constant: n; sinusoidal: amplitude n of the half-sine (default %(default)s)")
    g.add_argument("--pull-start", type=float, default=0.0, help="sinusoidal: start time t1")
    g.add_argument("--pull-end", type=float, default=10.0, help="sinusoidal: end time t2")
    g.add_argument("--schedule", type=str, default=None,
                   help="scheduled: 't:n,t:n,...' knots of a piecewise-linear n(tau), e.g. '0:1,2:3,5:1'")


def maneuver_from_args(args: argparse.Namespace) -> Maneuver:
    if args.maneuver == "constant":
        return ConstantPullUp(args.load_factor)
    if args.maneuver == "sinusoidal":
        return SinusoidalPullUp(args.load_factor, args.pull_start, args.pull_end)
    if not args.schedule:
        raise ValueError("--maneuver scheduled needs --schedule 't:n,t:n,...'")
    try:
        knots = [tuple(float(v) for v in item.split(":")) for item in args.schedule.split(",")]
        times, loads = zip(*knots)
    except ValueError:
        raise ValueError("--schedule must look like '0:1,2:3,5:1' (time:load_factor pairs), got "
                         f"{args.schedule!r}") from None
    return ScheduledPullUp(times, loads)


def _x0_from_arg(text: str | None, n: int) -> np.ndarray | None:
    if text is None or text == "paper":
        return None
    vals = np.array([float(v) for v in text.split(",")])
    if vals.size != 2 * n:
        raise ValueError(f"--x0 needs {2 * n} comma-separated numbers (a_1..a_N, a_1'..a_N'), got {vals.size}")
    return vals


def summarize(traj: Trajectory, tail: float) -> dict:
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


def json_safe(obj: object) -> object:
    """``obj`` with every non-finite float replaced by None (JSON has no NaN/inf)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def _cmd_simulate(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.dt) and args.dt > 0.0):
        raise ValueError(f"--dt must be a finite number > 0, got {args.dt!r}")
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
    summary = {"params": _params_dict(params), "maneuver": repr(man), "dt": args.dt,
               "elapsed_s": elapsed, **summarize(traj, args.tail)}
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        np.savez(args.out, t=traj.t, a=traj.a, adot=traj.adot, w=traj.w, load_factor=traj.load_factor,
                 summary=json.dumps(json_safe(summary), allow_nan=False))
        summary["out"] = str(args.out)
    if args.plot:
        from .plotting import plot_response

        fig = plot_response(traj, title=f"{_short(params)}, {man!r}", tail=args.tail)
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=120)
        summary["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(json_safe(summary), indent=2, allow_nan=False))
    else:
        print(f"{_short(params)} | {man!r}")
        print(f"  tau 0..{summary['t_end']:g} with dt={args.dt:g} in {elapsed:.3f} s")
        print(f"  w/h at z/a={params.sensor_z:g} over tau >= {summary['tail_from']:.4g}: "
              f"min {summary['w_min']:+.4f}, max {summary['w_max']:+.4f}, rms {summary['w_rms']:.4f}")
        for key in ("out", "plot"):
            if key in summary:
                print(f"  saved {summary[key]}")
    return 1 if traj.diverged else 0


def _params_dict(p: PanelParams) -> dict:
    from dataclasses import asdict

    return asdict(p)


def _short(p: PanelParams) -> str:
    return f"lam={p.lam:g}, Rx={p.rx / math.pi**2:g} pi^2, P={p.pressure:g}, N={p.n_modes}"


class _Tee(io.TextIOBase):
    """A text stream that forwards to ``stream`` and keeps a copy of the text."""

    def __init__(self, stream: io.TextIOBase) -> None:
        self.stream, self.parts = stream, []

    def write(self, text: str) -> int:
        self.parts.append(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


def _cmd_bench(args: argparse.Namespace) -> int:
    from .benchmarks.bench import main as bench_main

    argv = (["--quick"] if args.quick else []) + sum((["--only", s] for s in args.only or []), [])
    if not args.json:
        return int(bench_main(argv) or 0)
    tee = _Tee(sys.stderr)  # the tables go to stderr as they are printed, and into the document
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(tee):
        rc = int(bench_main(argv) or 0)
    print(json.dumps({"returncode": rc, "quick": bool(args.quick), "sections": args.only or "all",
                      "seconds": time.perf_counter() - t0, "output": "".join(tee.parts).splitlines()}, indent=2))
    return rc


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    ap = argparse.ArgumentParser(prog="flutter-gym", description=__doc__)
    ap.add_argument("--version", action="version", version=f"flutter-gym {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="integrate one trajectory of Eq. 20 and summarise it")
    add_params_arguments(sim)
    _add_maneuver_arguments(sim)
    g = sim.add_argument_group("integration and output")
    g.add_argument("--t-end", type=float, default=50.0, help="final tau (default %(default)s)")
    g.add_argument("--dt", type=float, default=1e-3, help="RK4 step (default %(default)s)")
    g.add_argument("--record-dt", type=float, default=None, help="record spacing, a multiple of dt (default ~0.002)")
    g.add_argument("--x0", type=str, default="paper", help="'paper' (a_1' = 1) or 2N comma-separated numbers")
    g.add_argument("--tail", type=float, default=0.25, help="fraction of the run summarised (default %(default)s)")
    g.add_argument("--json", action="store_true", help="print the summary as JSON")
    g.add_argument("--plot", type=str, default=None, help="save time history + phase plane to this PNG")
    g.add_argument("--out", type=str, default=None, help="save the trajectory to this .npz")
    sim.set_defaults(func=_cmd_simulate)

    try:
        from .analysis.cli import add_sweep_parser
    except ImportError:  # pragma: no cover - analysis CLI not present
        add_sweep_parser = None
    if add_sweep_parser is not None:
        add_sweep_parser(sub)

    from .paper_cli import add_reproduce_parser

    add_reproduce_parser(sub)

    from .evaluation.cli import add_evaluate_parser, add_train_parser

    add_evaluate_parser(sub)
    add_train_parser(sub)

    bench = sub.add_parser("bench", help="every speed claim as ratios side by side (flutter_gym/benchmarks)")
    bench.add_argument("--quick", action="store_true")
    bench.add_argument("--only", action="append", help="section name (core, flutter, sweeps, env)")
    bench.add_argument("--json", action="store_true",
                       help="print one JSON document holding the printed tables (shown on stderr as they run)")
    bench.set_defaults(func=_cmd_bench)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        tail = getattr(args, "tail", None)
        if tail is not None and not 0.0 < tail <= 1.0:
            raise ValueError(f"--tail must be in (0, 1], got {tail!r}")
        return int(args.func(args) or 0)
    except (ValueError, TypeError) as err:
        print(f"flutter-gym {args.command}: {err}", file=sys.stderr)
        if getattr(args, "json", False):  # the caller still gets one document
            print(json.dumps({"error": str(err)}))
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
