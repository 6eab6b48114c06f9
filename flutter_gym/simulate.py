"""Time integration of Eq. 20: :func:`simulate` and :class:`Trajectory`.

Classical RK4 with a fixed step, the maneuver evaluated at each stage time; one compiled
kernel for a single trajectory, one batched (parallel, vectorised) kernel for many.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import kernels
from .maneuvers import ConstantPullUp, Maneuver, encode_maneuvers
from .params import PanelParams, coefficients
from .validation import InputError, finite, positive

__all__ = [
    "DivergenceWarning",
    "SimulationDiverged",
    "Trajectory",
    "default_initial_state",
    "max_stable_dt",
    "simulate",
]


class SimulationDiverged(RuntimeError):
    """A single trajectory turned non-finite; ``.trajectory`` holds what was computed."""

    def __init__(self, message: str, trajectory: Trajectory, t_diverged: float) -> None:
        super().__init__(message)
        self.trajectory = trajectory
        self.t_diverged = t_diverged


class DivergenceWarning(RuntimeWarning):
    """Some trajectories of a batch turned non-finite (see ``Trajectory.diverged``)."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Recorded response. Batched runs carry a leading batch axis on every field but ``t``.

    Attributes:
        t: record times, (T,).
        a: modal amplitudes ``u_r/h``, (T, N) or (B, T, N).
        adot: modal rates, same shape as ``a``.
        w: deflection ``w/h`` at ``params.sensor_z``, (T,) or (B, T).
        load_factor: ``n(t)`` of the maneuver, (T,) or (B, T).
        diverged: ``False`` / (B,) mask of trajectories that turned non-finite (their
            records from that time on are NaN).
        t_diverged: time of the first non-finite check, NaN where none.
    """

    t: np.ndarray
    a: np.ndarray
    adot: np.ndarray
    w: np.ndarray
    load_factor: np.ndarray
    diverged: np.ndarray | bool
    t_diverged: np.ndarray | float

    @property
    def x(self) -> np.ndarray:
        """Full state ``(a, a')`` along the last axis."""
        return np.concatenate((self.a, self.adot), axis=-1)

    @property
    def batched(self) -> bool:
        return self.w.ndim == 2


def default_initial_state(n_modes: int) -> np.ndarray:
    """The paper's initial state: ``a_1' = 1``, everything else zero."""
    x0 = np.zeros(2 * n_modes)
    x0[n_modes] = 1.0
    return x0


@lru_cache(maxsize=1024)
def max_stable_dt(params: PanelParams, omega: float = 0.0) -> float:
    """RK4 stability limit for the stiffest mode of the flat-plate linearisation."""
    eig = np.linalg.eigvals(coefficients(params).linear_matrix(omega))
    return kernels.rk4_stability_limit(eig)


def _as_list(value: object, kind: type, what: str) -> list | None:
    """None for a single ``kind`` instance, else the validated list."""
    if isinstance(value, kind):
        return None
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) > 0:
        bad = [v for v in value if not isinstance(v, kind)]
        if bad:
            raise TypeError(f"simulate: every {what} must be a {kind.__name__}, got {type(bad[0]).__name__}")
        return list(value)
    raise TypeError(f"simulate: {what} must be a {kind.__name__} or a non-empty sequence of them, got {value!r}")


def simulate(
    params: PanelParams | Sequence[PanelParams],
    maneuver: Maneuver | Sequence[Maneuver] | None = None,
    t_end: float = 10.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    record_dt: float | None = None,
    t_start: float = 0.0,
) -> Trajectory:
    """Integrate Eq. 20 from ``t_start`` to ``t_end`` with classical RK4 of fixed step ``dt``.

    Args:
        params: one :class:`PanelParams`, or a sequence of B (same ``n_modes``).
        maneuver: one :class:`Maneuver` or a sequence of B; ``None`` is level flight.
        t_end: final time (dimensionless ``tau``); ``(t_end - t_start)/dt`` is rounded up
            to whole steps.
        dt: step; must lie within RK4's stability limit for the stiffest mode.
        x0: initial state ``(a, a')`` of shape (2N,) or (B, 2N); default the paper's
            ``a_1' = 1``.
        record_dt: spacing of the records, a whole multiple of ``dt`` (default ``dt``).
        t_start: initial time (matters for time-dependent maneuvers).

    Returns:
        A :class:`Trajectory`; batched (leading axis B) when any input is a batch.

    Raises:
        SimulationDiverged: a single trajectory turned non-finite (carries the partial
            trajectory). Batches instead mark ``Trajectory.diverged`` and warn.
    """
    plist = _as_list(params, PanelParams, "params")
    mlist = _as_list(maneuver if maneuver is not None else ConstantPullUp(1.0), Maneuver, "maneuver")
    dt = positive("simulate: dt", dt)
    t_start = finite("simulate: t_start", t_start)
    if finite("simulate: t_end", t_end) <= t_start:
        raise InputError(f"simulate: t_end must be a finite number > t_start={t_start!r}, got {t_end!r}")
    nsteps = max(1, math.ceil((t_end - t_start) / dt - 1e-9))
    if record_dt is None:
        rec_every = 1
    else:
        record_dt = positive("simulate: record_dt", record_dt)
        ratio = record_dt / dt
        rec_every = round(ratio)
        if rec_every < 1 or abs(ratio - rec_every) > 1e-9 * max(1.0, ratio):
            raise InputError(f"simulate: record_dt={record_dt!r} must be a whole multiple of dt={dt!r}")

    x0_arr = None if x0 is None else np.asarray(x0, dtype=float)
    sizes = {len(v) for v in (plist, mlist) if v is not None}
    if x0_arr is not None and x0_arr.ndim == 2:
        sizes.add(x0_arr.shape[0])
    if len(sizes) > 1:
        raise InputError(f"simulate: batch sizes of params, maneuver and x0 disagree: {sorted(sizes)}")
    batched = bool(sizes)
    b = sizes.pop() if batched else 1
    plist = plist or [params] * b
    mlist = mlist or [maneuver if maneuver is not None else ConstantPullUp(1.0)] * b
    n = plist[0].n_modes
    if any(p.n_modes != n for p in plist):
        raise InputError(
            f"simulate: all params of a batch need the same n_modes, got {sorted({p.n_modes for p in plist})}"
        )
    if x0_arr is None:
        x0_arr = np.tile(default_initial_state(n), (b, 1))
    else:
        if x0_arr.ndim not in (1, 2) or x0_arr.shape[-1] != 2 * n:
            raise InputError(
                f"simulate: x0 must have shape ({2 * n},) or (B, {2 * n}) for n_modes={n}, got {x0_arr.shape}"
            )
        if not np.all(np.isfinite(x0_arr)):
            raise InputError("simulate: x0 must be finite")
        x0_arr = np.ascontiguousarray(np.broadcast_to(x0_arr, (b, 2 * n)), dtype=float)

    _check_dt(plist, mlist, dt, t_start, t_end)
    coefs = np.stack([kernels.pack(coefficients(p)) for p in dict.fromkeys(plist)])
    index = {p: i for i, p in enumerate(dict.fromkeys(plist))}
    coefs = coefs[[index[p] for p in plist]]
    kinds, tabs = encode_maneuvers(mlist, [p.ag_over_v0sq for p in plist])
    n_rec = nsteps // rec_every + 1
    mod = kernels.kernels_for(n)

    if not batched:
        out = np.empty((n_rec, 2 * n))
        done = mod.integrate_single(coefs[0], kinds[0], tabs[0], x0_arr[0], float(t_start), dt, nsteps, rec_every, out)
        done_arr = np.array([done])
        out = out[None]
    else:
        out = np.empty((b, n_rec, 2 * n))
        done_arr = np.empty(b, dtype=np.int64)
        kernel = mod.integrate_batch if b > kernels.BLOCK else mod.integrate_batch_serial
        kernel(coefs, kinds, tabs, x0_arr, float(t_start), dt, nsteps, rec_every, out, done_arr)

    t = t_start + dt * rec_every * np.arange(n_rec)
    diverged = done_arr < nsteps
    t_div = np.where(diverged, t_start + done_arr * dt, np.nan)
    valid = np.arange(n_rec)[None, :] * rec_every <= np.where(diverged, done_arr - 1, nsteps)[:, None]
    out = np.where(valid[..., None], out, np.nan)
    sensor = np.stack([coefficients(p).sensor for p in plist])
    a, adot = out[..., :n], out[..., n:]
    w = np.einsum("btn,bn->bt", a, sensor)
    nload = np.stack([m.load_factor_at(t) for m in mlist])
    if not batched:
        traj = Trajectory(t, a[0], adot[0], w[0], nload[0], bool(diverged[0]), float(t_div[0]))
        if diverged[0]:
            raise SimulationDiverged(
                f"simulate: the state became non-finite by t={t_div[0]:.6g} (params={plist[0]}, "
                f"maneuver={mlist[0]}); the records up to then are in .trajectory",
                traj,
                float(t_div[0]),
            )
        return traj
    if diverged.any():
        warnings.warn(
            f"simulate: {int(diverged.sum())} of {b} trajectories became non-finite "
            "(see Trajectory.diverged / t_diverged; their later records are NaN)",
            DivergenceWarning,
            stacklevel=2,
        )
    return Trajectory(t, a, adot, w, nload, diverged, t_div)


def _check_dt(plist: list[PanelParams], mlist: list[Maneuver], dt: float, t0: float, t1: float) -> None:
    """Raise if ``dt`` is beyond RK4's stability for the stiffest mode of any member."""
    for p, m in dict.fromkeys(zip(plist, mlist)):
        grid = np.linspace(t0, t1, 9)
        omega = float(np.max(np.abs(m.omega(grid, p.ag_over_v0sq))))
        limit = max_stable_dt(p, omega)
        if dt > limit:
            raise InputError(
                f"simulate: dt={dt!r} exceeds RK4's stability limit {limit:.4g} for the stiffest "
                f"mode of {p} (linearised about the flat plate); use dt <= {0.5 * limit:.3g}"
            )
