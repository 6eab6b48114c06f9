"""Pseudo-arclength continuation of periodic orbits, with Floquet stability and the
bifurcations of the branch (as AUTO / MatCont report them).

The unknowns are ``y = (x0, T, p / scale)``: a state on the section ``w' = 0``, the period
and the parameter (``lam``, ``rx``, ``pressure`` or ``load_factor``). Each point solves the
shooting equations of :mod:`flutter_gym.analysis.orbits` plus the arclength condition
``t . (y - y_pred) = 0`` by Newton (the parameter column of the Jacobian by a forward
difference of the shot), so folds are passed without stopping. Along the branch three test
functions are watched; a sign change between two points is located by bracketing
(``scipy.optimize.brentq``) on the arclength, each evaluation a corrected point:

- ``fold``: the parameter component of the branch tangent;
- ``branch_point``: ``det [[M - I, f], [s^T, 0]]`` (a non-trivial multiplier through +1)
  where the tangent does not turn (a pitchfork of cycles, e.g. symmetry breaking);
- ``period_doubling``: ``det(M + I)`` (a real multiplier through -1);
- ``torus``: ``prod (|mu|^2 - 1)`` over the complex pairs (a pair through the unit circle;
  only where the number of complex pairs is the same at both ends).

``from_hopf=True`` starts the branch at the Hopf point of the equilibrium branch at the
flutter boundary (``parameter="lam"``): a small orbit along the critical eigenvector, fixed
by its amplitude, then continued.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg
import scipy.optimize

from ..params import PanelParams, coefficients
from ..validation import InputError, finite, integer, positive
from ._common import arclength_tangent
from .equilibria import _check_load_factor, _check_params, equilibria
from .flutter import flutter_boundary
from .orbits import RESIDUAL_TOL, Orbit, OrbitNotConverged, _make_orbit, _steps, _System, orbit_at, with_parameter

__all__ = ["OrbitBranch", "PARAMETERS", "continue_many", "continue_orbits", "hopf_point", "switch_branch"]

#: Continuation parameters and their scale in the arclength metric.
PARAMETERS = {"lam": 100.0, "rx": 10.0, "pressure": 10.0, "load_factor": 1.0}
#: Bifurcation kinds reported in :attr:`OrbitBranch.bifurcations`.
BIFURCATION_KINDS = ("fold", "branch_point", "period_doubling", "torus")


@dataclass(frozen=True, eq=False)
class OrbitBranch:
    """A branch of periodic orbits through one parameter.

    Attributes (arrays have one entry per point, in the order of the continuation):
        parameter: the name of the continuation parameter.
        params, load_factor: the system at the start (the parameter varies along the branch).
        values: the parameter.
        x0: (P, 2N) a state per point, on the section ``w' = 0``.
        period, amplitude, w_min, w_max: as in :class:`~flutter_gym.analysis.Orbit`.
        stable: (P,) bool. floquet: (P, 2N) complex multipliers, by decreasing modulus.
        max_multiplier: (P,) largest modulus of a non-trivial multiplier.
        bifurcations: ``(kind, value)`` with ``kind`` in ``"fold"``, ``"period_doubling"``,
            ``"torus"``, ``"branch_point"`` (and ``"hopf"`` where the branch ends on an
            equilibrium), in the order met.
        bifurcation_points: per bifurcation a dict with ``kind, value, index`` (the point
            before it), ``period, amplitude, x0`` and the critical multiplier(s).
        hopf: ``(value, omega)`` of the Hopf point the branch started from, else None.
        stop_reason: why the continuation ended.
    """

    parameter: str
    params: PanelParams
    load_factor: float
    values: np.ndarray
    x0: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    w_min: np.ndarray
    w_max: np.ndarray
    stable: np.ndarray
    floquet: np.ndarray
    bifurcations: list[tuple[str, float]]
    bifurcation_points: list[dict] = field(default_factory=list)
    hopf: tuple[float, float] | None = None
    stop_reason: str = ""

    def __len__(self) -> int:
        return int(self.values.size)

    @property
    def max_multiplier(self) -> np.ndarray:
        triv = np.argmin(np.abs(self.floquet - 1.0), axis=1)
        mod = np.abs(self.floquet).copy()
        mod[np.arange(len(self)), triv] = -np.inf
        return mod.max(axis=1)

    def system_at(self, i: int) -> tuple[PanelParams, float]:
        """``(params, load_factor)`` of point ``i``."""
        return with_parameter(self.params, self.load_factor, self.parameter, float(self.values[i]))

    def orbit(self, i: int, dt: float = 1e-3) -> Orbit:
        """Point ``i`` as an :class:`Orbit` (re-converged from the stored state)."""
        p, n = self.system_at(i)
        return orbit_at(p, n, self.x0[i], float(self.period[i]), dt=dt)

    def to_dict(self) -> dict:
        """JSON-ready summary (arrays as lists, multipliers as moduli)."""
        return {
            "parameter": self.parameter,
            "points": len(self),
            "values": self.values.tolist(),
            "period": self.period.tolist(),
            "amplitude": self.amplitude.tolist(),
            "w_min": self.w_min.tolist(),
            "w_max": self.w_max.tolist(),
            "stable": self.stable.tolist(),
            "max_multiplier": self.max_multiplier.tolist(),
            "bifurcations": [{"kind": k, "value": v} for k, v in self.bifurcations],
            "hopf": None if self.hopf is None else {"value": self.hopf[0], "omega": self.hopf[1]},
            "stop_reason": self.stop_reason,
        }


# --------------------------------------------------------------------------------------
# The extended system
# --------------------------------------------------------------------------------------


@dataclass
class _Point:
    y: np.ndarray  # (x0, T, theta)
    m: int  # RK4 steps per period
    jac: np.ndarray  # (nx + 1, nx + 2) at y
    mono: np.ndarray
    traj: np.ndarray
    iterations: int
    tangent: np.ndarray | None = None


def _tangent_of(pt: _Point) -> np.ndarray:
    """The tangent of a point on the branch (every point gets one when it joins)."""
    if pt.tangent is None:
        raise RuntimeError("continuation: a point on the branch has no tangent")
    return pt.tangent


class _Problem:
    def __init__(self, params: PanelParams, load_factor: float, parameter: str, dt: float) -> None:
        self.params = params
        self.load_factor = load_factor
        self.parameter = parameter
        self.scale = PARAMETERS[parameter]
        self.dt = dt
        self.nx = 2 * params.n_modes
        self._systems: dict[tuple[float, bool], _System] = {}

    def value(self, y: np.ndarray) -> float:
        return float(y[-1] * self.scale)

    def system(self, value: float, check_dt: bool = True) -> _System:
        key = (value, check_dt)
        sys_ = self._systems.get(key)
        if sys_ is None:
            p, n = with_parameter(self.params, self.load_factor, self.parameter, value)
            if len(self._systems) > 64:
                self._systems.clear()
            sys_ = self._systems[key] = _System(p, n, check_dt)
        return sys_

    def evaluate(self, y: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(F (nx + 1), J (nx + 1, nx + 2), M, trajectory)`` at ``y``."""
        nx = self.nx
        x, period, value = y[:nx], float(y[nx]), self.value(y)
        sys_ = self.system(value)
        xt, mono, traj = sys_.shoot(x, period, m)
        eps = 1e-6 * max(1.0, abs(value)) if self.parameter != "load_factor" else 1e-6
        xt2, _, _ = self.system(value + eps, check_dt=False).shoot(x, period, m, tangents=False)
        f = np.append(xt - x, sys_.section @ x)
        jac = np.zeros((nx + 1, nx + 2))
        jac[:nx, :nx] = mono - np.eye(nx)
        jac[:nx, nx] = sys_.rhs(xt)
        jac[:nx, nx + 1] = (xt2 - xt) / eps * self.scale
        jac[nx, :nx] = sys_.section
        return f, jac, mono, traj

    def residual(self, y: np.ndarray, m: int) -> np.ndarray:
        """``F(y)`` alone (one shot without tangents)."""
        nx = self.nx
        sys_ = self.system(self.value(y), check_dt=False)
        xt, _, _ = sys_.shoot(y[:nx], float(y[nx]), m, tangents=False)
        return np.append(xt - y[:nx], sys_.section @ y[:nx])

    def _converged(self, f: np.ndarray, y: np.ndarray) -> bool:
        scale = max(1.0, float(np.linalg.norm(y[: self.nx])))
        return float(np.linalg.norm(f[: self.nx])) <= RESIDUAL_TOL * scale and abs(f[self.nx]) <= 1e-12 * scale

    def correct(
        self, y_pred: np.ndarray, t: np.ndarray, m: int, max_iter: int = 10, jac: np.ndarray | None = None
    ) -> _Point | None:
        """Solve ``F(y) = 0, t . (y - y_pred) = 0``; None when it does not converge.

        With ``jac`` (the Jacobian at a nearby point) chord iterations come first (one
        shot without tangents each); Newton with the monodromy matrix follows if they stall.
        """
        if jac is not None:
            y, k = self._chord(y_pred, t, m, jac)
            if y is not None:
                try:
                    f, jac_y, mono, traj = self.evaluate(y, m)
                except (OrbitNotConverged, ValueError):
                    return None
                return _Point(y, m, jac_y, mono, traj, k)
        return self._newton(y_pred, t, m, max_iter)

    def _chord(
        self, y_pred: np.ndarray, t: np.ndarray, m: int, jac: np.ndarray, max_iter: int = 12
    ) -> tuple[np.ndarray | None, int]:
        try:
            lu = scipy.linalg.lu_factor(np.vstack((jac, t[None, :])))
        except (ValueError, np.linalg.LinAlgError):
            return None, 0
        y = y_pred.copy()
        prev = math.inf
        for k in range(max_iter):
            try:
                f = self.residual(y, m)
            except (OrbitNotConverged, ValueError):
                return None, 0
            if self._converged(f, y):
                return y, k
            nrm = float(np.linalg.norm(f))
            if not math.isfinite(nrm) or nrm > 0.5 * prev:
                return None, 0
            prev = nrm
            y = y + scipy.linalg.lu_solve(lu, -np.append(f, t @ (y - y_pred)))
            if not (y[self.nx] > 0.0 and np.all(np.isfinite(y))):
                return None, 0
        return None, 0

    def _newton(self, y_pred: np.ndarray, t: np.ndarray, m: int, max_iter: int) -> _Point | None:
        nx = self.nx
        y = y_pred.copy()
        for it in range(max_iter + 1):
            try:
                f, jac, mono, traj = self.evaluate(y, m)
            except (OrbitNotConverged, ValueError):
                return None
            res = float(np.linalg.norm(f[:nx]) / max(1.0, float(np.linalg.norm(y[:nx]))))
            if res <= RESIDUAL_TOL and abs(f[nx]) <= 1e-12 * max(1.0, float(np.linalg.norm(y[:nx]))):
                return _Point(y, m, jac, mono, traj, it)
            if it == max_iter or not math.isfinite(res) or res > 1.0:
                return None
            a = np.vstack((jac, t[None, :]))
            try:
                d = np.linalg.solve(a, -np.append(f, t @ (y - y_pred)))
            except np.linalg.LinAlgError:
                return None
            y = y + d
            if not (y[nx] > 0.0 and np.all(np.isfinite(y))):
                return None
        return None

    def tangent(self, pt: _Point, t_prev: np.ndarray) -> np.ndarray:
        return arclength_tangent(pt.jac, t_prev)

    def orbit(self, pt: _Point) -> Orbit:
        sys_ = self.system(self.value(pt.y))
        x, period = pt.y[: self.nx], float(pt.y[self.nx])
        return _make_orbit(sys_, x, period, pt.m, pt.mono, pt.traj, pt.iterations, 0.0)


# --------------------------------------------------------------------------------------
# Test functions
# --------------------------------------------------------------------------------------


def _complex_pairs(mult: np.ndarray) -> np.ndarray:
    """Multipliers with Im > 0 (one of each complex pair)."""
    return mult[mult.imag > 1e-7 * (1.0 + np.abs(mult))]


def _test_values(pt: _Point, mult: np.ndarray) -> dict[str, float]:
    assert pt.tangent is not None
    pairs = _complex_pairs(mult)
    return {
        "fold": float(pt.tangent[-1]),
        "branch_point": float(np.linalg.det(pt.jac[:, :-1])),
        "period_doubling": float(np.real(np.prod(mult + 1.0))),
        "torus": float(np.prod(np.abs(pairs) ** 2 - 1.0)) if pairs.size else 1.0,
        "n_pairs": float(pairs.size),
    }


def _critical(kind: str, mult: np.ndarray) -> list[complex]:
    if kind == "period_doubling":
        return [complex(mult[np.argmin(np.abs(mult + 1.0))])]
    if kind == "torus":
        pairs = _complex_pairs(mult)
        return [complex(pairs[np.argmin(np.abs(np.abs(pairs) - 1.0))])] if pairs.size else []
    return [complex(mult[i]) for i in np.argsort(np.abs(mult - 1.0))[:2]]


# --------------------------------------------------------------------------------------
# Hopf start
# --------------------------------------------------------------------------------------


def hopf_point(params: PanelParams, load_factor: float = 1.0) -> tuple[float, np.ndarray, float, np.ndarray]:
    """The Hopf point of the equilibrium branch at the flutter boundary.

    Returns:
        ``(lam_c, x_eq, omega, v)``: the boundary, the equilibrium state there (2N,), the
        frequency of the critical pair and its (complex) eigenvector.

    Raises:
        ValueError: the boundary is not a Hopf point (a fold, or no finite boundary).
    """
    lam_c = flutter_boundary(params, load_factor)
    if not (math.isfinite(lam_c) and lam_c > 0.0):
        raise InputError(f"hopf_point: no finite flutter boundary for {params!r} (lam_c = {lam_c})")
    p = replace(params, lam=lam_c)
    eqs = equilibria(p, load_factor)
    if not eqs:
        raise InputError(f"hopf_point: no equilibrium found at lam_c = {lam_c:.6g}")
    eq = min(eqs, key=lambda e: abs(e.max_real))
    n = params.n_modes
    sys_ = _System(p, load_factor)
    x_eq = np.concatenate((eq.a, np.zeros(n)))
    jac = np.empty((2 * n, 2 * n))
    sys_.mod.jacobian(sys_.coef, sys_.omega, x_eq, jac)
    eig, vec = np.linalg.eig(jac)
    i = int(np.argmax(eig.real - 1e3 * (eig.imag <= 0.0)))
    lam_i = eig[i]
    if lam_i.imag <= 0.0 or abs(lam_i.real) > 1e-6 * abs(lam_i):
        raise InputError(
            f"hopf_point: the stability loss at lam_c = {lam_c:.6g} is not a Hopf point "
            f"(critical eigenvalue {lam_i:.4g}): a fold of the equilibrium branch"
        )
    return float(lam_c), x_eq, float(lam_i.imag), vec[:, i]


def _hopf_start(problem: _Problem, amplitude: float) -> tuple[_Point, np.ndarray, tuple[float, float]]:
    if problem.parameter != "lam":
        raise InputError(
            f"continue_orbits: from_hopf=True needs parameter='lam' (the flutter boundary), got {problem.parameter!r}"
        )
    lam_c, x_eq, omega, v = hopf_point(problem.params, problem.load_factor)
    n = problem.nx // 2
    sensor = coefficients(problem.params).sensor
    sv = sensor @ v[:n]
    u = np.real(v / sv)  # w(0) = 1 per unit amplitude, w'(0) = 0
    period = 2.0 * math.pi / omega
    y_pred = np.concatenate((x_eq + amplitude * u, [period, lam_c / problem.scale]))
    c = np.concatenate((u / np.linalg.norm(u), [0.0, 0.0]))
    m = _steps(period, problem.dt)
    pt = problem.correct(y_pred, c, m, max_iter=20)
    if pt is None:
        raise OrbitNotConverged(
            f"continue_orbits: no small orbit of amplitude {amplitude:g} found at the Hopf point lam_c = {lam_c:.6g}"
        )
    return pt, c, (lam_c, omega)


# --------------------------------------------------------------------------------------
# Continuation
# --------------------------------------------------------------------------------------


def continue_orbits(
    params: PanelParams,
    orbit: Orbit | None = None,
    parameter: str = "lam",
    stop: float | None = None,
    *,
    load_factor: float = 1.0,
    ds: float = 0.02,
    ds_max: float = 0.2,
    ds_min: float = 1e-6,
    max_points: int = 200,
    from_hopf: bool = False,
    hopf_amplitude: float = 1e-3,
    direction: int | None = None,
    dt: float = 1e-3,
    locate: bool = True,
) -> OrbitBranch:
    """Continue a branch of periodic orbits in ``parameter`` (pseudo-arclength).

    Args:
        params: the panel (with the parameter's start value; ``load_factor`` likewise).
        orbit: the start, from :func:`~flutter_gym.analysis.periodic_orbit` at ``params``
            and ``load_factor``; None with ``from_hopf=True``.
        parameter: ``"lam"``, ``"rx"``, ``"pressure"`` or ``"load_factor"``.
        stop: the parameter value where the branch ends (the last point lies on it); None:
            only ``max_points`` and the other stops end it.
        load_factor: the steady load factor ``n``.
        ds, ds_max, ds_min: initial, largest and smallest arclength step (scaled metric:
            states, period and ``parameter / scale`` with scale 100 for lam, 10 for rx and
            pressure, 1 for load_factor).
        max_points: points on the branch, >= 2.
        from_hopf: start at the Hopf point of the equilibrium branch (the flutter
            boundary; ``parameter="lam"`` only) with an orbit of sensor amplitude
            ``hopf_amplitude``.
        direction: +1 / -1 to start towards increasing / decreasing parameter; default
            towards ``stop`` (increasing without one; away from the Hopf point along the
            amplitude with ``from_hopf``).
        dt: target RK4 step (``T / round(T / dt)`` per point).
        locate: locate the bifurcations (else only the points are computed).

    Returns:
        An :class:`OrbitBranch`; ``stop_reason`` tells why it ended (``"stop"``,
        ``"max_points"``, ``"step size underflow"``, ``"hopf"`` (the orbit shrank onto an
        equilibrium), ``"closed loop"`` (back at the start), ``"period diverged"``).
    """
    owner = "continue_orbits"
    params = _check_params(params)
    load_factor = _check_load_factor(load_factor)
    if parameter not in PARAMETERS:
        raise InputError(f"{owner}: parameter must be one of {tuple(PARAMETERS)}, got {parameter!r}")
    ds = positive(f"{owner}: ds", ds)
    ds_max = max(positive(f"{owner}: ds_max", ds_max), ds)
    ds_min = positive(f"{owner}: ds_min", ds_min)
    dt = positive(f"{owner}: dt", dt)
    if stop is not None:
        stop = finite(f"{owner}: stop", stop)
    max_points = integer(f"{owner}: max_points", max_points, minimum=2)
    if direction not in (None, 1, -1):
        raise InputError(f"{owner}: direction must be +1, -1 or None, got {direction!r}")
    problem = _Problem(params, load_factor, parameter, dt)
    nx = problem.nx
    start = getattr(params, parameter) if parameter != "load_factor" else load_factor
    hopf = None
    if from_hopf:
        if orbit is not None:
            raise InputError(f"{owner}: pass orbit=None with from_hopf=True")
        pt, t, hopf = _hopf_start(problem, positive(f"{owner}: hopf_amplitude", hopf_amplitude))
    else:
        if not isinstance(orbit, Orbit):
            raise TypeError(f"{owner}: orbit must be an Orbit (from periodic_orbit), got {type(orbit).__name__}")
        if orbit.params.n_modes != params.n_modes:
            raise InputError(f"{owner}: the orbit has {orbit.params.n_modes} modes, params {params.n_modes}")
        y0 = np.concatenate((orbit.x0, [orbit.period, start / problem.scale]))
        e = np.zeros(nx + 2)
        e[-1] = 1.0
        first = problem.correct(y0, e, _steps(orbit.period, dt))
        if first is None:
            raise OrbitNotConverged(f"{owner}: the start orbit does not converge at {parameter} = {start:g}")
        pt, t = first, e
    t = problem.tangent(pt, t)
    if not from_hopf or direction is not None:
        want = direction if direction is not None else (1 if stop is None or stop >= start else -1)
        if t[-1] * want < 0:
            t = -t
    pt.tangent = t
    return _run_branch(
        problem, pt, stop, ds=ds, ds_max=ds_max, ds_min=ds_min, max_points=max_points, locate=locate, hopf=hopf
    )


def _run_branch(
    problem: _Problem,
    pt: _Point,
    stop: float | None,
    *,
    ds: float,
    ds_max: float,
    ds_min: float,
    max_points: int,
    locate: bool,
    hopf: tuple[float, float] | None,
) -> OrbitBranch:
    """The continuation loop from the corrected point ``pt`` along ``pt.tangent``."""
    nx, dt = problem.nx, problem.dt
    params, load_factor, parameter = problem.params, problem.load_factor, problem.parameter
    points = [pt]
    orbits = [problem.orbit(pt)]
    tests = [_test_values(pt, orbits[0].floquet)]
    bifs: list[tuple[str, float]] = []
    info: list[dict] = []
    h = ds
    reason = "max_points"
    period0 = float(pt.y[nx])
    t_first = _tangent_of(pt)
    while len(points) < max_points:
        prev = points[-1]
        t_prev = _tangent_of(prev)
        y_pred = prev.y + h * t_prev
        new = problem.correct(y_pred, t_prev, _steps(float(prev.y[nx]), dt), jac=prev.jac)
        if new is not None:
            t_new = new.tangent = problem.tangent(new, t_prev)
            if not (np.linalg.norm(new.y - prev.y) <= 2.0 * h and t_new @ t_prev > 0.8):
                new = None
        if new is None:
            h *= 0.5
            if h < ds_min:
                reason = "step size underflow"
                break
            continue
        value_prev, value_new = problem.value(prev.y), problem.value(new.y)
        if stop is not None and (value_prev - stop) * (value_new - stop) < 0.0:
            frac = (stop - value_prev) / (value_new - value_prev)
            e = np.zeros(nx + 2)
            e[-1] = 1.0
            y_s = prev.y + frac * (new.y - prev.y)
            y_s[-1] = stop / problem.scale
            end = problem.correct(y_s, e, new.m, jac=new.jac)
            if end is not None:
                t_new = end.tangent = problem.tangent(end, t_prev)
                new = end
                reason = "stop"
        orb = problem.orbit(new)
        dev_prev = prev.y[:nx] - prev.traj[:-1].mean(axis=0)
        dev_new = new.y[:nx] - new.traj[:-1].mean(axis=0)
        if dev_prev @ dev_new < 0.0:
            # through zero amplitude: the orbit shrank onto an equilibrium (a Hopf point)
            a0, a1 = (orbits[-1].w_max - orbits[-1].w_min) ** 2, (orb.w_max - orb.w_min) ** 2
            bifs.append(("hopf", float((value_prev * a1 - value_new * a0) / (a1 - a0))))
            info.append(
                {
                    "kind": "hopf",
                    "value": bifs[-1][1],
                    "index": len(points) - 1,
                    "period": float(new.y[nx]),
                    "amplitude": 0.0,
                    "x0": new.traj[:-1].mean(axis=0),
                    "multipliers": [],
                }
            )
            reason = "hopf"
            break
        tv = _test_values(new, orb.floquet)
        if locate:
            found = _locate(problem, prev, tests[-1], tv, h)
            for kind, pt_b, mult in found:
                val = problem.value(pt_b.y)
                bifs.append((kind, val))
                info.append(
                    {
                        "kind": kind,
                        "value": val,
                        "index": len(points) - 1,
                        "period": float(pt_b.y[nx]),
                        "amplitude": problem.orbit(pt_b).amplitude,
                        "x0": pt_b.y[:nx].copy(),
                        "multipliers": _critical(kind, mult),
                    }
                )
        points.append(new)
        orbits.append(orb)
        tests.append(tv)
        if reason == "stop":
            break
        if len(points) > 10 and np.linalg.norm(new.y - points[0].y) < h and t_new @ t_first > 0:
            reason = "closed loop"  # back at the start: the branch is a closed curve
            break
        if orb.period > 50.0 * period0:
            reason = "period diverged"
            break
        h = min(h * 1.5, ds_max) if new.iterations <= 4 else (max(h * 0.7, ds_min) if new.iterations >= 8 else h)
    return OrbitBranch(
        parameter=parameter,
        params=params,
        load_factor=load_factor,
        values=np.array([problem.value(p.y) for p in points]),
        x0=np.array([p.y[:nx] for p in points]),
        period=np.array([o.period for o in orbits]),
        amplitude=np.array([o.amplitude for o in orbits]),
        w_min=np.array([o.w_min for o in orbits]),
        w_max=np.array([o.w_max for o in orbits]),
        stable=np.array([o.stable for o in orbits]),
        floquet=np.array([o.floquet for o in orbits]),
        bifurcations=bifs,
        bifurcation_points=info,
        hopf=hopf,
        stop_reason=reason,
    )


def _locate(
    problem: _Problem, prev: _Point, tv0: dict[str, float], tv1: dict[str, float], h: float
) -> list[tuple[str, _Point, np.ndarray]]:
    """Bifurcations between ``prev`` and the next point (test functions ``tv0``, ``tv1``),
    each located by bracketing on the arclength from ``prev`` along its tangent."""
    kinds = [k for k in BIFURCATION_KINDS if tv0[k] * tv1[k] < 0.0]
    if "fold" in kinds and "branch_point" in kinds:
        kinds.remove("branch_point")
    if "torus" in kinds and tv0["n_pairs"] != tv1["n_pairs"]:
        kinds.remove("torus")
    out = []
    assert prev.tangent is not None
    t0 = prev.tangent
    m = prev.m
    cache: dict[float, tuple[_Point, np.ndarray]] = {}  # corrected points do not depend on the kind

    def at(sigma: float) -> tuple[_Point, np.ndarray] | None:
        if sigma not in cache:
            pt = problem.correct(prev.y + sigma * t0, t0, m, jac=prev.jac)
            if pt is None:
                return None
            pt.tangent = problem.tangent(pt, t0)
            cache[sigma] = (pt, problem.orbit(pt).floquet)
        return cache[sigma]

    def g(sigma: float, kind: str) -> float:
        r = at(sigma)
        if r is None:
            raise OrbitNotConverged("no corrected point while locating")
        return _test_values(r[0], r[1])[kind]

    for kind in kinds:
        try:
            g0, g1 = g(0.0, kind), g(h, kind)
            if g0 * g1 >= 0.0:
                continue
            sigma = scipy.optimize.brentq(g, 0.0, h, args=(kind,), xtol=1e-9 * max(h, 1e-12), rtol=1e-10, maxiter=60)
        except (OrbitNotConverged, ValueError, RuntimeError):
            continue
        r = at(sigma)
        if r is not None:
            out.append((kind, r[0], r[1]))
    return out


def _continue_task(kwargs: dict) -> OrbitBranch:
    """One branch (top-level, picklable for process and Dask executors)."""
    return continue_orbits(**kwargs)


def continue_many(tasks: Sequence[dict], executor: cf.Executor | None = None) -> list[OrbitBranch]:
    """Several branches, each ``continue_orbits(**task)``, on ``executor`` (any
    ``concurrent.futures.Executor``: threads, processes, Dask's ``client.get_executor()``);
    None runs them here in turn. Results in the order of ``tasks``."""
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(
            f"continue_many: executor must be a concurrent.futures.Executor or None, got {type(executor).__name__}"
        )
    tasks = [dict(t) for t in tasks]
    if executor is None:
        return [_continue_task(t) for t in tasks]
    futures = [executor.submit(_continue_task, t) for t in tasks]
    return [f.result() for f in futures]


def switch_branch(
    branch: OrbitBranch,
    which: int = 0,
    *,
    side: int = 1,
    stop: float | None = None,
    ds: float = 0.02,
    ds_max: float = 0.2,
    max_points: int = 200,
    dt: float = 1e-3,
    locate: bool = True,
    step: float = 0.02,
) -> OrbitBranch:
    """Continue the other branch through a branch point of ``branch``.

    Args:
        branch: a branch from :func:`continue_orbits`.
        which: index among its ``"branch_point"`` entries of ``bifurcation_points``.
        side: +1 / -1: which half of the crossing branch to follow.
        stop, ds, ds_max, max_points, dt, locate: as in :func:`continue_orbits`.
        step: first step from the branch point along the crossing direction.

    The crossing direction is the part of the two-dimensional null space of the shooting
    Jacobian at the branch point orthogonal to the branch's own tangent.
    """
    owner = "switch_branch"
    bps = [b for b in branch.bifurcation_points if b["kind"] == "branch_point"]
    which = integer(
        f"{owner}: which",
        which,
        minimum=0,
        maximum=len(bps) - 1,
        allowed=f"the index of one of the {len(bps)} branch points",
    )
    if side not in (1, -1):
        raise InputError(f"{owner}: side must be +1 or -1, got {side!r}")
    bp = bps[which]
    problem = _Problem(branch.params, branch.load_factor, branch.parameter, dt)
    y = np.concatenate((bp["x0"], [bp["period"], bp["value"] / problem.scale]))
    m = _steps(bp["period"], dt)
    _, jac, _, _ = problem.evaluate(y, m)
    null = np.linalg.svd(jac)[2][-2:]
    i = int(bp["index"])
    j = min(i + 1, len(branch) - 1)
    tb = np.concatenate(
        (
            branch.x0[j] - branch.x0[i],
            [branch.period[j] - branch.period[i], (branch.values[j] - branch.values[i]) / problem.scale],
        )
    )
    c = null @ (tb / np.linalg.norm(tb))
    other = null.T @ np.array([-c[1], c[0]])
    other *= side / np.linalg.norm(other)
    pt = problem.correct(y + step * other, other, m, max_iter=20)
    if pt is None:
        raise OrbitNotConverged(
            f"{owner}: no orbit found {step:g} along the crossing branch at {branch.parameter} = {bp['value']:.8g}"
        )
    pt.tangent = problem.tangent(pt, other)
    return _run_branch(
        problem, pt, stop, ds=ds, ds_max=max(ds_max, ds), ds_min=1e-6, max_points=max_points, locate=locate, hopf=None
    )
