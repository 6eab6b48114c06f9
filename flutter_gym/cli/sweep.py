"""``flutter-gym sweep``: bifurcation diagrams, Lyapunov / class maps, basin maps and continuation.

Examples::

    flutter-gym sweep bifurcation --lam-min 300 --lam-max 450 --lam-num 31 --json
    flutter-gym sweep lle-map --rx-over-pi2 -3 --lam-min 120 --lam-max 180 --lam-num 13 \\
        --n-min 1 --n-max 1.6 --n-num 7 --out lle.npz --plot lle.png
    flutter-gym sweep class-map --rx-over-pi2 -3 ... --checkpoint-dir ck/
    flutter-gym sweep basin --lam 150 --rx-over-pi2 -3 --x-num 100 --y-num 100 --plot basin.png
    flutter-gym sweep continuation --lam 150 --rx-over-pi2 -3 --stop 250 --plot branch.png --json
    flutter-gym sweep continuation --from-hopf --stop 600 --plot flat.png
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import plotting
from ..analysis.branch_plots import overlay_branches, plot_branches
from ..analysis.continuation import continue_orbits
from ..analysis.orbits import periodic_orbit
from ..analysis.sweeps import (
    BasinMap,
    BifurcationResult,
    ClassMap,
    LyapunovMap,
    basin_map,
    bifurcation,
    class_map,
    lle_map,
)
from ..maneuvers import ConstantPullUp
from ..params import PanelParams
from ..validation import InputError
from .common import add_params_arguments, json_safe, params_from_args, save_figure

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["add_parser", "run_continuation", "run_sweep"]


def _common(p: argparse.ArgumentParser) -> None:
    add_params_arguments(p)
    g = p.add_argument_group("integration, execution and output")
    g.add_argument("--t-transient", type=float, default=None, help="discarded time (default per sweep)")
    g.add_argument("--t-measure", type=float, default=None, help="measured window (default per sweep)")
    g.add_argument("--dt", type=float, default=1e-3, help="RK4 step (default %(default)s)")
    g.add_argument("--chunk-size", type=int, default=None, help="points per task (default per sweep)")
    g.add_argument(
        "--checkpoint-dir",
        type=str,
        default=None,
        help="save each finished chunk here; rerun with the same inputs to resume",
    )
    g.add_argument(
        "--dask-scheduler",
        type=str,
        default=None,
        help="run the chunks on this Dask scheduler (address), via client.get_executor()",
    )
    g.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
    g.add_argument("--json", action="store_true", help="print a machine-readable summary")
    g.add_argument("--out", type=str, default=None, help="save the result arrays to this .npz")
    g.add_argument("--plot", type=str, default=None, help="save the figure to this .png")


def _lam_range(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("lam grid")
    g.add_argument("--lam-min", type=float, required=True)
    g.add_argument("--lam-max", type=float, required=True)
    g.add_argument("--lam-num", type=int, default=31)


def _n_range(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("load-factor grid")
    g.add_argument("--n-min", type=float, default=1.0)
    g.add_argument("--n-max", type=float, default=2.0)
    g.add_argument("--n-num", type=int, default=11)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``flutter-gym sweep {bifurcation,lle-map,class-map,basin,continuation}``."""
    sweep = subparsers.add_parser("sweep", help="bifurcation diagrams, Lyapunov/class maps, basin maps")
    kinds = sweep.add_subparsers(dest="sweep", required=True)
    b = kinds.add_parser("bifurcation", help="max/min w/h vs lam (paper Figs. 2, 5-7, 9)")
    _common(b)
    _lam_range(b)
    b.add_argument("--load-factor", type=float, default=1.0)
    for name, hlp in (
        ("lle-map", "largest Lyapunov exponent over (lam, n)"),
        ("class-map", "response class over (lam, n)"),
    ):
        m = kinds.add_parser(name, help=hlp)
        _common(m)
        _lam_range(m)
        _n_range(m)
    bs = kinds.add_parser("basin", help="basins of attraction over a 2-D slice of initial states")
    _common(bs)
    bs.add_argument("--load-factor", type=float, default=1.0)
    g = bs.add_argument_group("initial-state slice")
    g.add_argument("--x-coord", default="a1", help="'a1'..'aN' or 'adot1'..'adotN' (default %(default)s)")
    g.add_argument("--y-coord", default="adot1")
    g.add_argument("--x-min", type=float, default=-1.5)
    g.add_argument("--x-max", type=float, default=1.5)
    g.add_argument("--x-num", type=int, default=41)
    g.add_argument("--y-min", type=float, default=-3.0)
    g.add_argument("--y-max", type=float, default=3.0)
    g.add_argument("--y-num", type=int, default=41)
    g.add_argument("--attractor-tol", type=float, default=0.02)
    for p in (b, *kinds.choices.values()):
        p.set_defaults(func=run_sweep)
    _add_continuation_parser(kinds)


def _grid(lo: float, hi: float, num: int, what: str) -> np.ndarray:
    if num < 1:
        raise InputError(f"--{what}-num must be >= 1, got {num}")
    return np.linspace(lo, hi, num)


@dataclass
class _Result:
    """One sweep's result, its summary, the arrays saved by ``--out`` and its figure."""

    res: BifurcationResult | LyapunovMap | ClassMap | BasinMap
    summary: dict[str, Any]
    arrays: dict[str, Any]
    plot: Callable[[], Figure]


def _bifurcation(params: PanelParams, args: argparse.Namespace, kw: dict[str, Any]) -> _Result:
    res = bifurcation(
        params, lam=_grid(args.lam_min, args.lam_max, args.lam_num, "lam"), load_factor=args.load_factor, **kw
    )
    summary = dict(lam=res.lam, w_max=res.w_max, w_min=res.w_min, load_factor=res.load_factor)
    arrays = dict(
        lam=res.lam,
        w_max=res.w_max,
        w_min=res.w_min,
        w_mean=res.w_mean,
        peaks=res.peaks,
        section_w=res.section_w,
        x_final=res.x_final,
        diverged=res.diverged,
    )
    return _Result(res, summary, arrays, lambda: plotting.plot_bifurcation(res))


def _lle_map(params: PanelParams, args: argparse.Namespace, kw: dict[str, Any]) -> _Result:
    res = lle_map(
        params,
        lam=_grid(args.lam_min, args.lam_max, args.lam_num, "lam"),
        load_factor=_grid(args.n_min, args.n_max, args.n_num, "n"),
        **kw,
    )
    summary = dict(lam=res.lam, load_factor=res.load_factor, lle=res.lle, lle_max=float(np.nanmax(res.lle)))
    arrays = dict(lam=res.lam, load_factor=res.load_factor, lle=res.lle)
    return _Result(res, summary, arrays, lambda: plotting.plot_lyapunov_map(res))


def _class_map(params: PanelParams, args: argparse.Namespace, kw: dict[str, Any]) -> _Result:
    res = class_map(
        params,
        lam=_grid(args.lam_min, args.lam_max, args.lam_num, "lam"),
        load_factor=_grid(args.n_min, args.n_max, args.n_num, "n"),
        **kw,
    )
    names = np.array(["diverged", *res.kinds])[res.kind + 1]
    summary = dict(
        lam=res.lam,
        load_factor=res.load_factor,
        kind=names,
        n_orbits=res.n_orbits,
        lle=res.lle,
        counts={k: int(np.sum(names == k)) for k in ("diverged", *res.kinds)},
    )
    arrays = dict(
        lam=res.lam,
        load_factor=res.load_factor,
        kind=res.kind,
        lle=res.lle,
        n_orbits=res.n_orbits,
        period=res.period,
        w_max=res.w_max,
        w_min=res.w_min,
    )
    return _Result(res, summary, arrays, lambda: plotting.plot_class_map(res))


def _basin(params: PanelParams, args: argparse.Namespace, kw: dict[str, Any]) -> _Result:
    res = basin_map(
        params,
        ConstantPullUp(args.load_factor),
        args.x_coord,
        args.y_coord,
        _grid(args.x_min, args.x_max, args.x_num, "x"),
        _grid(args.y_min, args.y_max, args.y_num, "y"),
        attractor_tol=args.attractor_tol,
        **kw,
    )
    total = max(int(res.counts.sum()), 1)
    summary = dict(
        points=int(res.label.size),
        attractors=[
            dict(w_min=a[0], w_max=a[1], w_mean=a[2], fraction=c / total) for a, c in zip(res.attractors, res.counts)
        ],
        diverged=int(np.sum(res.label < 0)),
    )
    arrays = dict(
        x_values=res.x_values,
        y_values=res.y_values,
        label=res.label,
        attractors=res.attractors,
        counts=res.counts,
        w_min=res.w_min,
        w_max=res.w_max,
        w_mean=res.w_mean,
    )
    return _Result(res, summary, arrays, lambda: plotting.plot_basin_map(res))


_SWEEPS = {"bifurcation": _bifurcation, "lle-map": _lle_map, "class-map": _class_map, "basin": _basin}


def run_sweep(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym sweep ...``."""
    params = params_from_args(args)
    kw: dict[str, Any] = dict(
        dt=args.dt, checkpoint_dir=args.checkpoint_dir, progress=False if args.no_progress else None
    )
    for name in ("t_transient", "t_measure", "chunk_size"):
        if getattr(args, name) is not None:
            kw[name] = getattr(args, name)
    client = None
    if args.dask_scheduler:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover
            raise InputError("--dask-scheduler needs the 'dask' extra: pip install 'flutter_gym[dask]'") from exc
        client = Client(args.dask_scheduler)
        kw["executor"] = client.get_executor()
    try:
        result = _SWEEPS[args.sweep](params, args, kw)
    finally:
        if client is not None:
            client.close()
    res, arrays = result.res, result.arrays
    summary = dict(
        sweep=args.sweep,
        params=asdict(params),
        t_transient=res.t_transient,
        t_measure=res.t_measure,
        chunks=dict(total=res.run.n_chunks, computed=len(res.run.computed), loaded=len(res.run.loaded)),
        **result.summary,
    )
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        np.savez(
            args.out,
            **arrays,
            params=np.array(json.dumps(asdict(params))),
            settings=np.array(
                json.dumps(json_safe({k: v for k, v in summary.items() if k in ("sweep", "t_transient", "t_measure")}))
            ),
        )
        summary["out"] = args.out
    if args.plot:
        summary["plot"] = save_figure(result.plot(), args.plot)
    if args.json:
        json.dump(json_safe(summary), sys.stdout)
        print()
    else:
        print(
            f"sweep {args.sweep}: {res.run.n_chunks} chunks ({len(res.run.computed)} computed, "
            f"{len(res.run.loaded)} loaded from the checkpoint)"
        )
        for k, v in summary.items():
            if k in ("sweep", "params", "chunks"):
                continue
            text = np.array2string(np.asarray(v), precision=4, threshold=40) if isinstance(v, np.ndarray) else str(v)
            print(f"  {k}: {text}")
    return 0


# ----------------------------------------------------------------------------------------
# sweep continuation
# ----------------------------------------------------------------------------------------


def _add_continuation_parser(kinds: argparse._SubParsersAction) -> None:
    c = kinds.add_parser(
        "continuation",
        help="a branch of periodic orbits (Floquet stability, folds, period doublings, torus bifurcations)",
    )
    add_params_arguments(c)
    g = c.add_argument_group("continuation")
    g.add_argument(
        "--parameter",
        choices=("lam", "rx", "pressure", "load_factor"),
        default="lam",
        help="continuation parameter (default %(default)s); the start value is the params' own",
    )
    g.add_argument("--stop", type=float, default=None, help="parameter value where the branch ends")
    g.add_argument("--load-factor", type=float, default=1.0, help="steady load factor n (default %(default)s)")
    g.add_argument(
        "--from-hopf",
        action="store_true",
        help="start at the Hopf point of the equilibrium branch (the flutter boundary; lam only)",
    )
    g.add_argument(
        "--adot1",
        type=float,
        default=1.0,
        help="a_1' of the initial state simulated for the first orbit (default %(default)s: the paper's)",
    )
    g.add_argument("--period", type=float, default=None, help="period guess of the first orbit")
    g.add_argument("--t-transient", type=float, default=200.0, help="simulated before the first orbit's guess")
    g.add_argument("--ds", type=float, default=0.02, help="initial arclength step (default %(default)s)")
    g.add_argument("--ds-max", type=float, default=0.2, help="largest arclength step (default %(default)s)")
    g.add_argument("--max-points", type=int, default=200, help="points on the branch (default %(default)s)")
    g.add_argument("--dt", type=float, default=1e-3, help="target RK4 step (default %(default)s)")
    g.add_argument(
        "--overlay-num",
        type=int,
        default=41,
        help="--plot with --parameter lam: brute-force diagram points under the branch (0: none)",
    )
    g.add_argument("--json", action="store_true", help="print a machine-readable summary")
    g.add_argument("--out", type=str, default=None, help="save the branch arrays to this .npz")
    g.add_argument("--plot", type=str, default=None, help="save the figure to this .png")
    c.set_defaults(func=run_continuation)


def run_continuation(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym sweep continuation``."""
    params = params_from_args(args)
    if args.from_hopf:
        orbit = None
    else:
        x0 = np.zeros(2 * params.n_modes)
        x0[params.n_modes] = args.adot1
        orbit = periodic_orbit(
            params, args.load_factor, x0=x0, period=args.period, t_transient=args.t_transient, dt=args.dt
        )
    branch = continue_orbits(
        params,
        orbit,
        args.parameter,
        args.stop,
        load_factor=args.load_factor,
        ds=args.ds,
        ds_max=args.ds_max,
        max_points=args.max_points,
        from_hopf=args.from_hopf,
        dt=args.dt,
    )
    summary = dict(sweep="continuation", params=asdict(params), load_factor=args.load_factor, **branch.to_dict())
    if args.out:
        np.savez(
            args.out,
            values=branch.values,
            x0=branch.x0,
            period=branch.period,
            amplitude=branch.amplitude,
            w_min=branch.w_min,
            w_max=branch.w_max,
            stable=branch.stable,
            floquet=branch.floquet,
            params=np.array(json.dumps(asdict(params))),
            bifurcations=np.array(json.dumps(json_safe([list(b) for b in branch.bifurcations]))),
        )
        summary["out"] = args.out
    if args.plot:
        if args.parameter == "lam" and args.overlay_num > 0:
            lo, hi = float(branch.values.min()), float(branch.values.max())
            res = bifurcation(
                params,
                lam=np.linspace(lo, hi, args.overlay_num),
                load_factor=args.load_factor,
                x0=None if orbit is None else orbit.x0,
                progress=False,
            )
            fig = overlay_branches(res, [branch])
        else:
            fig = plot_branches([branch])
        summary["plot"] = save_figure(fig, args.plot)
    if args.json:
        json.dump(json_safe(summary), sys.stdout)
        print()
    else:
        print(
            f"sweep continuation in {args.parameter}: {len(branch)} points, "
            f"{branch.values.min():.6g} .. {branch.values.max():.6g}, stopped: {branch.stop_reason}"
        )
        for kind, value in branch.bifurcations:
            print(f"  {kind}: {args.parameter} = {value:.8g}")
    return 0
