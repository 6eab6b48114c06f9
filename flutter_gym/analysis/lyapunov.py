"""Lyapunov exponents from the tangent-linear (variational) equations.

The state and ``k`` tangent vectors are advanced together by the compiled kernel: the
tangent step is the exact linearisation of the RK4 map (analytic Jacobian of Eq. 20 at
every stage), and the vectors are re-orthonormalised by modified Gram-Schmidt (QR) every
``renorm_dt`` (Benettin et al. 1980). The exponents are the sums of the logs of the
Gram-Schmidt norms after the transient, divided by the measured time (per unit ``tau``).
The Lorenz system runs through the very same driver (``model`` flag of the kernel) and
serves as the reference check (``lambda_1 = 0.906`` at the classical parameters). The
largest exponent alone (``k = 1``: :func:`lyapunov_exponent`, ``classify``, the maps) runs
in the lane-vectorised ``tangent1_batch``, whose state is ``integrate_batch``'s bit for
bit; its tangent step is the same linearisation, written out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import kernels
from ..maneuvers import Maneuver
from ..params import PanelParams
from ..validation import integer
from ._common import KernelInputs, check_positive, pack_inputs, steps_of

__all__ = ["lorenz_lyapunov_spectrum", "lyapunov_exponent", "lyapunov_spectrum"]

#: Seed of the fixed random orthonormal initial tangent frame (results are reproducible).
TANGENT_SEED = 20240601


def initial_frame(nx: int, k: int) -> np.ndarray:
    """Deterministic orthonormal (nx, k) initial tangent frame."""
    rng = np.random.default_rng(TANGENT_SEED)
    q, _ = np.linalg.qr(rng.standard_normal((nx, nx)))
    return np.ascontiguousarray(q[:, :k])


def _check_k(owner: str, k: object, nx: int) -> int:
    return integer(f"{owner}: k", k, minimum=1, maximum=nx, allowed=f"an int in 1..{nx} (2 * n_modes)")


def run_tangent(
    inp: KernelInputs,
    k: int,
    t_start: float,
    dt: float,
    n_transient: int,
    n_measure: int,
    renorm_every: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched Benettin run: ``(exponents (B, k), x_final (B, 2N), done (B,))``.

    ``n_transient`` and ``n_measure`` should be multiples of ``renorm_every``. Lanes that
    turned non-finite get NaN exponents.
    """
    b, nx = inp.x0s.shape
    mod = kernels.kernels_for(inp.n_modes)
    x_final = np.empty((b, nx))
    done = np.empty(b, dtype=np.int64)
    args = (float(t_start), float(dt), int(n_transient), int(n_measure), int(renorm_every))
    if k == 1:  # the lane-vectorised kernel; its state is integrate_batch's, bit for bit
        y0 = np.ascontiguousarray(np.broadcast_to(initial_frame(nx, 1)[:, 0], (b, nx)))
        logs1 = np.empty(b)
        mod.tangent1_batch(inp.coefs, inp.kinds, inp.tabs, inp.x0s, y0, *args, x_final, logs1, done)
        logs = logs1[:, None]
    else:
        y0 = np.ascontiguousarray(np.broadcast_to(initial_frame(nx, k), (b, nx, k)))
        logs = np.empty((b, k))
        mod.tangent_batch(inp.coefs, inp.kinds, inp.tabs, inp.x0s, y0, *args, x_final, logs, done)
    exps = logs / (n_measure * dt)
    exps[done < n_transient + n_measure] = np.nan
    return exps, x_final, done


def lyapunov_spectrum(
    params: PanelParams,
    maneuver: Maneuver | None = None,
    t_transient: float = 200.0,
    t_measure: float = 500.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    k: int | None = None,
    renorm_dt: float = 0.1,
    t_start: float = 0.0,
) -> np.ndarray:
    """The ``k`` largest Lyapunov exponents (per unit ``tau``), in decreasing order.

    Args:
        params, maneuver: the panel and the pull-up (``None``: level flight).
        t_transient: time integrated (tangent vectors already renormalised) before the
            logs are summed; rounded up to whole renormalisation intervals.
        t_measure: averaging time (rounded up likewise).
        dt: RK4 step. x0: initial state (default the paper's ``a_1' = 1``).
        k: number of exponents, 1..2N (default all 2N; their sum is the mean Jacobian
            trace, ``-N delta`` for Eq. 20).
        renorm_dt: Gram-Schmidt interval (a whole number of steps).
    """
    owner = "lyapunov_spectrum"
    if not isinstance(params, PanelParams):
        raise TypeError(f"{owner}: params must be a PanelParams, got {type(params).__name__}")
    dt = check_positive(owner, "dt", dt)
    nx = 2 * params.n_modes
    k = nx if k is None else _check_k(owner, k, nx)
    every = steps_of(owner, "renorm_dt", renorm_dt, dt)
    n_tr = steps_of(owner, "t_transient", t_transient, dt, every, allow_zero=True)
    n_me = steps_of(owner, "t_measure", t_measure, dt, every)
    inp = pack_inputs(owner, [params], [maneuver], x0, dt, t_start, t_start + (n_tr + n_me) * dt)
    exps, _, done = run_tangent(inp, k, t_start, dt, n_tr, n_me, every)
    if done[0] < n_tr + n_me:
        raise FloatingPointError(f"{owner}: the state or tangent turned non-finite at tau={t_start + done[0] * dt:.6g}")
    return exps[0]


def lyapunov_exponent(
    params: PanelParams,
    maneuver: Maneuver | None = None,
    t_transient: float = 200.0,
    t_measure: float = 500.0,
    dt: float = 1e-3,
    x0: np.ndarray | None = None,
    renorm_dt: float = 0.1,
    t_start: float = 0.0,
) -> float:
    """Largest Lyapunov exponent per unit ``tau`` (see :func:`lyapunov_spectrum`, ``k=1``)."""
    return float(lyapunov_spectrum(params, maneuver, t_transient, t_measure, dt, x0, 1, renorm_dt, t_start)[0])


def lorenz_lyapunov_spectrum(
    sigma: float = 10.0,
    rho: float = 28.0,
    beta: float = 8.0 / 3.0,
    t_transient: float = 10.0,
    t_measure: float = 1000.0,
    dt: float = 0.01,
    x0: Sequence[float] = (1.0, 1.0, 1.0),
    k: int = 3,
    renorm_dt: float = 0.1,
) -> np.ndarray:
    """Lyapunov spectrum of the Lorenz (1963) system by the panel's Benettin/QR driver.

    The reference check of the algorithm: ``(0.906, 0, -14.57)`` at the classical values.
    """
    owner = "lorenz_lyapunov_spectrum"
    dt = check_positive(owner, "dt", dt)
    k = _check_k(owner, k, 3)
    every = steps_of(owner, "renorm_dt", renorm_dt, dt)
    n_tr = steps_of(owner, "t_transient", t_transient, dt, every, allow_zero=True)
    n_me = steps_of(owner, "t_measure", t_measure, dt, every)
    mod = kernels.kernels_for(6)
    cs = np.array([[sigma, rho, beta]], dtype=float)
    xs = np.asarray(x0, dtype=float).reshape(1, 3)
    y0 = initial_frame(3, k)[None].copy()
    xf = np.empty((1, 3))
    logs = np.empty((1, k))
    done = np.empty(1, dtype=np.int64)
    mod.lorenz_tangent_batch(cs, xs, y0, dt, n_tr, n_me, every, xf, logs, done)
    return logs[0] / (n_me * dt)
