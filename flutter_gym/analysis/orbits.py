"""Periodic orbits (limit cycles) of a steady pull-up by Newton shooting, with Floquet
multipliers.

The unknowns are a state ``x0`` on the Poincare section ``w'(x0) = 0`` (the sensor velocity:
``sensor . a' = 0``) and the period ``T``. The RK4 map over ``m = round(T / dt)`` steps of
size ``T / m`` (a whole number of steps per period) and its exact linearisation, the
monodromy matrix ``M``, come from the compiled ``monodromy`` kernel (state and 2N tangent
columns through the tangent-linear step of the Lyapunov kernels). Newton solves::

    phi_T(x0) - x0 = 0,     s . x0 = 0,      J = [[M - I, f(phi_T(x0))], [s^T, 0]]

The Floquet multipliers are the eigenvalues of ``M``; one of them (the trivial one, along
the flow) is 1, and the orbit is stable when every other one lies strictly inside the unit
circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import kernels
from ..maneuvers import ConstantPullUp, encode_maneuvers
from ..params import PanelParams, coefficients
from ..simulate import default_initial_state, max_stable_dt
from ..validation import InputError, integer, positive
from .equilibria import _check_load_factor, _check_params

__all__ = ["Orbit", "OrbitNotConverged", "periodic_orbit"]

#: Relative residual ``|phi_T(x0) - x0| / max(1, |x0|)`` accepted as converged.
RESIDUAL_TOL = 1e-9
#: Smallest state-space extent of an accepted orbit (relative to max(1, |x0|)).
MIN_EXTENT = 1e-6


class OrbitNotConverged(RuntimeError):
    """Newton shooting did not reach the residual tolerance (the message says why)."""


@dataclass(frozen=True, eq=False)
class Orbit:
    """A periodic orbit of Eq. 20 in a steady pull-up.

    Attributes:
        params, load_factor: the system.
        period: ``T`` (tau).
        x0: a state on the orbit, on the section ``w' = 0`` (2N,).
        floquet: all 2N Floquet multipliers (complex), by decreasing modulus.
        stable: every non-trivial multiplier strictly inside the unit circle.
        amplitude: ``max |w/h|`` at the sensor over one period.
        w_min, w_max: extremes of ``w/h`` over one period.
        iterations: Newton iterations used.
        residual: relative residual ``|phi_T(x0) - x0| / max(1, |x0|)``.
        n_steps: RK4 steps per period (step ``period / n_steps``).
        monodromy: the monodromy matrix (2N, 2N).
    """

    params: PanelParams
    load_factor: float
    period: float
    x0: np.ndarray
    floquet: np.ndarray
    stable: bool
    amplitude: float
    w_min: float
    w_max: float
    iterations: int
    residual: float
    n_steps: int
    monodromy: np.ndarray

    @property
    def trivial_index(self) -> int:
        """Index in :attr:`floquet` of the trivial multiplier (the one nearest 1)."""
        return int(np.argmin(np.abs(self.floquet - 1.0)))

    @property
    def trivial_multiplier(self) -> complex:
        return complex(self.floquet[self.trivial_index])

    @property
    def nontrivial(self) -> np.ndarray:
        """The 2N - 1 non-trivial multipliers."""
        return np.delete(self.floquet, self.trivial_index)

    @property
    def max_multiplier(self) -> float:
        """Largest modulus of a non-trivial multiplier."""
        return float(np.abs(self.nontrivial).max())


# --------------------------------------------------------------------------------------
# The system and one shot
# --------------------------------------------------------------------------------------


class _System:
    """Packed kernel inputs of one (params, load_factor), and the section normal."""

    def __init__(self, params: PanelParams, load_factor: float, check_dt: bool = True) -> None:
        self.params = params
        self.load_factor = float(load_factor)
        self.n = params.n_modes
        self.nx = 2 * self.n
        c = coefficients(params)
        self.coef = kernels.pack(c)
        kinds, tabs = encode_maneuvers([ConstantPullUp(self.load_factor)], [params.ag_over_v0sq])
        self.kind = int(kinds[0])
        self.tab = np.ascontiguousarray(tabs[0])
        self.omega = float(params.omega(self.load_factor))
        self.sensor = np.asarray(c.sensor, dtype=float)
        self.section = np.concatenate((np.zeros(self.n), self.sensor))
        self.mod = kernels.kernels_for(self.n)
        self.check_dt = check_dt

    @property
    def dt_limit(self) -> float:
        """RK4's stability limit for the stiffest mode (flat-plate linearisation)."""
        return max_stable_dt(self.params, abs(self.omega))

    def shoot(
        self, x0: np.ndarray, period: float, m: int, tangents: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(phi_T(x0), M, trajectory (m + 1, 2N))`` (M empty, (2N, 0), without
        ``tangents``); raises if non-finite."""
        h = period / m
        if not h > 0.0 or (self.check_dt and h > self.dt_limit):
            raise OrbitNotConverged(f"the step T/m = {h:.4g} left RK4's stable range (0, {self.dt_limit:.4g}]")
        y = np.eye(self.nx) if tangents else np.zeros((self.nx, 0))
        traj = np.empty((m + 1, self.nx))
        done = self.mod.monodromy(
            self.coef, self.kind, self.tab, np.array(x0, dtype=float), 0.0, float(h), int(m), y, traj
        )
        if done < m:
            raise OrbitNotConverged(f"the trajectory turned non-finite after {done} of {m} steps")
        return traj[-1].copy(), y, traj

    def run(self, x0: np.ndarray, n_steps: int, h: float, rec_every: int = 1) -> np.ndarray:
        """States every ``rec_every`` steps of the fast single-trajectory kernel (no tangents)."""
        out = np.empty((n_steps // rec_every + 1, self.nx))
        done = self.mod.integrate_single(
            self.coef, self.kind, self.tab, np.array(x0, dtype=float), 0.0, float(h), int(n_steps), int(rec_every), out
        )
        if done < n_steps:
            raise OrbitNotConverged(f"the simulation for the guess turned non-finite after {done} steps")
        return out

    def rhs(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(self.nx)
        self.mod.rhs(self.coef, self.omega, 0.0, np.ascontiguousarray(x, dtype=float), out)
        return out


def _steps(period: float, dt: float) -> int:
    return max(8, int(round(period / dt)))


def _extremes(w: np.ndarray) -> tuple[float, float]:
    """Min and max of a sampled periodic signal, refined by a parabola through the three
    samples around each discrete extreme (``w[-1] == w[0]``)."""
    ww = w[:-1]
    out = []
    for sgn in (-1.0, 1.0):
        i = int(np.argmax(sgn * ww))
        y0, y1, y2 = ww[i - 1], ww[i], ww[(i + 1) % ww.size]
        den = y0 - 2.0 * y1 + y2
        pk = y1 - 0.125 * (y0 - y2) ** 2 / den if den * sgn < 0.0 else y1
        out.append(float(pk))
    return out[0], out[1]


def _residual_norm(x: np.ndarray, xt: np.ndarray) -> float:
    return float(np.linalg.norm(xt - x) / max(1.0, float(np.linalg.norm(x))))


def _make_orbit(
    system: _System,
    x0: np.ndarray,
    period: float,
    m: int,
    mono: np.ndarray,
    traj: np.ndarray,
    iterations: int,
    residual: float,
) -> Orbit:
    mult = np.linalg.eigvals(mono)
    mult = mult[np.argsort(-np.abs(mult), kind="stable")]
    triv = int(np.argmin(np.abs(mult - 1.0)))
    stable = bool(np.all(np.abs(np.delete(mult, triv)) < 1.0))
    w = traj[:, : system.n] @ system.sensor
    w_min, w_max = _extremes(w)
    x0 = np.array(x0, dtype=float)
    for arr in (x0, mult, mono):
        arr.flags.writeable = False
    return Orbit(
        params=system.params,
        load_factor=system.load_factor,
        period=float(period),
        x0=x0,
        floquet=mult,
        stable=stable,
        amplitude=max(abs(w_min), abs(w_max)),
        w_min=w_min,
        w_max=w_max,
        iterations=iterations,
        residual=residual,
        n_steps=m,
        monodromy=mono,
    )


def _newton(
    system: _System, x0: np.ndarray, period: float, dt: float, max_iter: int, tol: float = RESIDUAL_TOL
) -> Orbit:
    """Newton shooting on the section from ``(x0, period)``."""
    nx = system.nx
    s = system.section
    x = np.array(x0, dtype=float)
    x -= (s @ x) / (s @ s) * s  # onto the section
    t = float(period)
    m = _steps(t, dt)
    res = math.inf
    for it in range(max_iter + 1):
        if not (dt / 2.0 <= t / m <= 2.0 * dt):
            m = _steps(t, dt)
        xt, mono, traj = system.shoot(x, t, m)
        res = _residual_norm(x, xt)
        if res <= tol:
            extent = float(np.abs(traj - x).max())
            if extent <= MIN_EXTENT * max(1.0, float(np.abs(x).max())):
                raise OrbitNotConverged(
                    f"Newton collapsed onto an equilibrium (the orbit spans {extent:.3g} in "
                    "state): there is no periodic orbit here (a fixed point?)"
                )
            return _make_orbit(system, x, t, m, mono, traj, it, res)
        if it == max_iter:
            break
        jac = np.zeros((nx + 1, nx + 1))
        jac[:nx, :nx] = mono - np.eye(nx)
        jac[:nx, nx] = system.rhs(xt)
        jac[nx, :nx] = s
        rhs = -np.append(xt - x, s @ x)
        try:
            d = np.linalg.solve(jac, rhs)
        except np.linalg.LinAlgError:
            raise OrbitNotConverged(
                f"the shooting Jacobian is singular at iteration {it} "
                f"(residual {res:.3g}): the orbit is degenerate or the guess is poor"
            ) from None
        scale = 0.25 * max(1.0, float(np.linalg.norm(x)))
        step = float(np.linalg.norm(d[:nx]))
        if step > scale or abs(d[nx]) > 0.25 * t:
            d *= min(scale / max(step, 1e-300), 0.25 * t / max(abs(d[nx]), 1e-300))
        x = x + d[:nx]
        t = t + d[nx]
        if not (t > 0.0 and np.all(np.isfinite(x))):
            raise OrbitNotConverged(f"Newton left the admissible region at iteration {it} (period {t:.4g})")
    raise OrbitNotConverged(
        f"no convergence in {max_iter} Newton iterations: residual {res:.3g} > {tol:g} "
        "(try another x0 / period guess, or a longer t_transient)"
    )


# --------------------------------------------------------------------------------------
# The initial guess from a simulation
# --------------------------------------------------------------------------------------


def _section_hits(system: _System, traj: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and states where ``w'`` crosses 0 downwards (maxima of ``w``), interpolated."""
    g = traj @ system.section
    idx = np.flatnonzero((g[:-1] > 0.0) & (g[1:] <= 0.0))
    frac = g[idx] / (g[idx] - g[idx + 1])
    states = traj[idx] + frac[:, None] * (traj[idx + 1] - traj[idx])
    return (idx + frac) * h, states


def _guess(
    system: _System, x_start: np.ndarray, t_transient: float, period: float | None, dt: float, window: float
) -> tuple[np.ndarray, float]:
    """``(x0, T)`` from a simulation: the first section hit after the transient and the
    earliest later hit that returns closest to it (or the one nearest ``period``)."""
    x = np.asarray(x_start, dtype=float)
    n_tr = int(math.ceil(t_transient / dt - 1e-9))
    if n_tr > 0:
        x = system.run(x, n_tr, dt, rec_every=n_tr)[-1]
    n_w = int(math.ceil(window / dt))
    traj = system.run(x, n_w, dt)
    times, states = _section_hits(system, traj, dt)
    if times.size < 2:
        raise OrbitNotConverged(
            f"the simulation crossed the section w' = 0 fewer than twice in {window:g} tau "
            "after the transient: no oscillation to start from (a fixed point?)"
        )
    scale = max(1.0, float(np.abs(states).max()))
    if period is not None:
        k = 1 + int(np.argmin(np.abs(times[1:] - times[0] - period)))
        return states[0], float(times[k] - times[0])
    dist = np.linalg.norm(states[1:] - states[0], axis=1) / scale
    best = float(dist.min())
    k = 1 + int(np.flatnonzero(dist <= max(2.0 * best, 1e-3))[0])
    return states[0], float(times[k] - times[0])


def _check_optional_positive(owner: str, name: str, value: object) -> float | None:
    if value is None:
        return None
    return positive(f"{owner}: {name}", value, allowed="a finite number > 0 or None")


def periodic_orbit(
    params: PanelParams,
    load_factor: float = 1.0,
    *,
    x0: np.ndarray | None = None,
    period: float | None = None,
    t_transient: float | None = None,
    dt: float = 1e-3,
    max_iter: int = 30,
    window: float | None = None,
) -> Orbit:
    """A periodic orbit of the steady pull-up at ``load_factor``, by Newton shooting.

    Args:
        params: the panel.
        load_factor: constant load factor ``n`` (finite).
        x0: the initial state of the simulation that gives the guess (2N,); default the
            params' default initial state (``a_1' = 1``). With ``period`` too, ``x0`` is
            itself the guess (no transient unless ``t_transient`` is given).
        period: guess of the period (tau); default: read off the simulation (the earliest
            return to the first section hit).
        t_transient: time simulated before the guess is taken; default 200, or 0 when
            both ``x0`` and ``period`` are given.
        dt: target RK4 step; the step used is ``T / round(T / dt)``.
        max_iter: Newton iterations allowed.
        window: time simulated after the transient to find section hits and the period
            (default ``max(20, 6 period)``).

    Returns:
        The converged :class:`Orbit` (relative residual <= 1e-9).

    Raises:
        OrbitNotConverged: no oscillation to start from, a singular Jacobian, a
            non-finite trajectory, or no convergence within ``max_iter``.
    """
    owner = "periodic_orbit"
    params = _check_params(params)
    load_factor = _check_load_factor(load_factor)
    period = _check_optional_positive(owner, "period", period)
    dt = positive(f"{owner}: dt", dt)
    window = _check_optional_positive(owner, "window", window)
    if t_transient is None:
        t_transient = 0.0 if (x0 is not None and period is not None) else 200.0
    t_transient = positive(f"{owner}: t_transient", t_transient, allow_zero=True)
    max_iter = integer(f"{owner}: max_iter", max_iter, minimum=1)
    system = _System(params, load_factor)
    if dt > system.dt_limit:
        raise InputError(f"{owner}: dt={dt!r} exceeds RK4's stability limit {system.dt_limit:.4g}")
    if x0 is None:
        start = default_initial_state(params.n_modes)
    else:
        start = np.asarray(x0, dtype=float)
        if start.shape != (system.nx,) or not np.all(np.isfinite(start)):
            raise InputError(f"{owner}: x0 must be a finite array of shape ({system.nx},), got shape {start.shape}")
    if window is None:
        window = max(20.0, 6.0 * (period or 0.0))
    xg, tg = _guess(system, start, float(t_transient), period, dt, window)
    return _newton(system, xg, tg, dt, int(max_iter))


def orbit_at(
    params: PanelParams, load_factor: float, x0: np.ndarray, period: float, *, dt: float = 1e-3, max_iter: int = 30
) -> Orbit:
    """Newton shooting directly from ``(x0, period)`` (no simulation), for continuation."""
    return _newton(_System(params, load_factor), np.asarray(x0, dtype=float), float(period), dt, max_iter)


def with_parameter(params: PanelParams, load_factor: float, parameter: str, value: float) -> tuple[PanelParams, float]:
    """``(params, load_factor)`` with ``parameter`` (``lam``, ``rx``, ``pressure`` or
    ``load_factor``) set to ``value``."""
    if parameter == "load_factor":
        return params, float(value)
    changes: dict[str, Any] = {parameter: float(value)}
    return replace(params, **changes), load_factor
