"""Static equilibria of Eq. 20 in a steady pull-up, with their linear stability.

For a constant load factor ``n`` the angular velocity ``Omega = (n - 1) a g/v0^2`` is
constant and ``Omega' = 0``, so the static states solve (paper Eq. 20 with ``a'' = a' = 0``)::

    F(a) = K a + f(a) - b = 0,     K = G + gamma Omega^2 I,   b = p + Omega v,
    f_r  = cubic_r a_r S,          S = sum_s s2_s a_s^2

(``G``, ``gamma``, ``p``, ``v``, ``cubic``, ``s2`` from :func:`flutter_gym.params.coefficients`).
Their stability follows from the eigenvalues of the linearisation::

    [[0, I], [-(K + df/da), -delta I]],   df/da = diag(cubic S) + 2 (cubic*a)(s2*a)^T.

The damping is the same ``delta`` on every mode, so with ``k`` an eigenvalue of the
static Jacobian ``J = K + df/da`` the two state eigenvalues are
``(-delta +- sqrt(delta^2 - 4 k))/2``; they are computed that way (exact, and better
conditioned than the 2N x 2N problem). ``G`` is non-symmetric for ``lam > 0``, so ``k`` may be
complex: the static state flutters when ``Im(k)^2 > delta^2 Re(k)``.

Caveats (``docs/model.md``): the aerodynamics is quasi-steady piston theory, which is
doubtful at the paper's low supersonic Mach number ``M = 1.3``; and the printed damping
factor ``(M^2 - 2)/(M^2 - 1)`` is negative there -- the default ``damping="paper"`` uses its
magnitude (with ``"signed"`` every static state at ``M < sqrt 2`` is unstable).

Root finding (:func:`equilibria`): MINPACK's hybrid Newton/dogleg (``scipy.optimize.root``,
``method="hybr"``) with the analytic Jacobian, from a documented set of starts, each solve
*deflated* (Farrell, Birkisson & Funke 2015) by the roots already found, so a start that
would fall back into a known root is pushed to a new one; every root is then polished on the
undeflated system and deduplicated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..params import PanelParams, coefficients
from ..validation import integer, real

__all__ = [
    "Equilibrium",
    "equilibria",
    "has_stable_equilibrium",
    "state_eigenvalues",
    "static_jacobian",
    "static_residual",
]

#: An equilibrium is called stable when the largest real part of its eigenvalues is below
#: ``-STABILITY_TOL`` (eigenvalues are accurate to ~1e-11 for the paper's parameters).
STABILITY_TOL = 1e-9
#: Two roots closer than ``DEDUP_TOL * (1 + |a|)`` (max norm) are the same equilibrium.
DEDUP_TOL = 1e-7
#: A polished root is accepted when ``|F(a)|_inf <= RESIDUAL_TOL * (1 + |K|_inf |a|_inf + |b|_inf)``.
RESIDUAL_TOL = 1e-11


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """One static equilibrium and its linear stability.

    Attributes:
        a: modal amplitudes ``u_r/h``, (N,).
        w: deflection ``w/h`` at ``params.sensor_z`` (``coefficients(params).sensor @ a``).
        eigenvalues: the 2N eigenvalues of the linearisation, sorted by decreasing real
            part, then increasing imaginary part (``eigenvalues[0]`` is the least stable).
        stable: ``max_real < -STABILITY_TOL``.
        max_real: largest real part of ``eigenvalues``.
    """

    a: np.ndarray
    w: float
    eigenvalues: np.ndarray
    stable: bool
    max_real: float


# --------------------------------------------------------------------------------------
# The static problem (pure functions of arrays; the flutter tracking reuses them)
# --------------------------------------------------------------------------------------


def _residual(a: np.ndarray, k: np.ndarray, b: np.ndarray, cubic: np.ndarray, s2: np.ndarray) -> np.ndarray:
    return k @ a + cubic * a * (s2 @ (a * a)) - b


def _jacobian(a: np.ndarray, k: np.ndarray, cubic: np.ndarray, s2: np.ndarray) -> np.ndarray:
    jac = k + 2.0 * np.multiply.outer(cubic * a, s2 * a)
    jac.flat[:: a.size + 1] += cubic * (s2 @ (a * a))
    return jac


def _eigs_from_static(jac: np.ndarray, delta: float) -> np.ndarray:
    """State eigenvalues ``(-delta +- sqrt(delta^2 - 4k))/2`` for the eigenvalues ``k`` of ``jac``."""
    kk = scipy.linalg.eigvals(jac, check_finite=False)
    root = np.sqrt(delta * delta - 4.0 * kk.astype(complex))
    s = np.concatenate(((-delta + root) / 2.0, (-delta - root) / 2.0))
    return s[np.lexsort((s.imag, -s.real))]


def _max_real_from_static(jac: np.ndarray, delta: float) -> float:
    kk = scipy.linalg.eigvals(jac, check_finite=False)
    return float(np.max((-delta + np.sqrt(delta * delta - 4.0 * kk.astype(complex)).real) / 2.0))


def _check_params(params: object) -> PanelParams:
    if not isinstance(params, PanelParams):
        raise TypeError(f"params must be a flutter_gym.PanelParams, got {type(params).__name__} {params!r}")
    return params


def _check_load_factor(load_factor: object) -> float:
    return real("load_factor", load_factor)


def _static_terms(params: PanelParams, load_factor: float) -> tuple[np.ndarray, np.ndarray]:
    """``K = G + gamma Omega^2 I`` and ``b = p + Omega v`` of the steady pull-up."""
    c = coefficients(params)
    om = float(params.omega(load_factor))
    k = c.G + c.gamma * om * om * np.eye(c.n_modes)
    b = c.p + om * c.v
    return k, b


def static_residual(params: PanelParams, a: np.ndarray, load_factor: float = 1.0) -> np.ndarray:
    """``F(a) = G a + f(a) + gamma Omega^2 a - p - Omega v`` (zero at an equilibrium)."""
    params = _check_params(params)
    k, b = _static_terms(params, _check_load_factor(load_factor))
    c = coefficients(params)
    return _residual(np.asarray(a, dtype=float), k, b, c.cubic, c.s2)


def static_jacobian(params: PanelParams, a: np.ndarray, load_factor: float = 1.0) -> np.ndarray:
    """Analytic ``dF/da = G + gamma Omega^2 I + diag(cubic S) + 2 (cubic*a)(s2*a)^T``."""
    params = _check_params(params)
    k, _ = _static_terms(params, _check_load_factor(load_factor))
    c = coefficients(params)
    return _jacobian(np.asarray(a, dtype=float), k, c.cubic, c.s2)


def state_eigenvalues(params: PanelParams, a: np.ndarray, load_factor: float = 1.0) -> np.ndarray:
    """Eigenvalues (2N, sorted as in :class:`Equilibrium`) of the linearisation about ``a``."""
    return _eigs_from_static(static_jacobian(params, a, load_factor), coefficients(params).delta)


# --------------------------------------------------------------------------------------
# Root finding with deflation
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Static:
    k: np.ndarray
    b: np.ndarray
    cubic: np.ndarray
    s2: np.ndarray

    def f(self, a: np.ndarray) -> np.ndarray:
        return _residual(a, self.k, self.b, self.cubic, self.s2)

    def jac(self, a: np.ndarray) -> np.ndarray:
        return _jacobian(a, self.k, self.cubic, self.s2)

    def scale(self, a: np.ndarray) -> float:
        return 1.0 + float(np.abs(self.k).sum(axis=1).max()) * float(np.abs(a).max()) + float(np.abs(self.b).max())


def _deflated(problem: _Static, roots: list[np.ndarray]):
    """``M(a) = prod_i (1/|a - a_i|^2 + 1) F(a)`` and its Jacobian (shift 1, power 2)."""

    def fun(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, j = problem.f(a), problem.jac(a)
        if not roots:
            return f, j
        m, grad_log = 1.0, np.zeros_like(a)
        for r in roots:
            d = a - r
            n2 = max(float(d @ d), 1e-30)
            m *= 1.0 + 1.0 / n2  # d log(1 + 1/n2)/da = -2d/(n2 (1 + n2))
            grad_log -= 2.0 * d / (n2 * (1.0 + n2))
        mf = m * f
        return mf, m * j + np.multiply.outer(mf, grad_log)

    return fun


def _polish(problem: _Static, a0: np.ndarray) -> np.ndarray | None:
    """Undeflated hybrid-Newton solve from ``a0``; the root if it meets the residual test."""
    if not np.all(np.isfinite(a0)):
        return None
    sol = scipy.optimize.root(
        lambda a: (problem.f(a), problem.jac(a)), a0, jac=True, method="hybr", options={"xtol": 1e-14}
    )
    a = sol.x
    if not np.all(np.isfinite(a)):
        return None
    if np.abs(problem.f(a)).max() > RESIDUAL_TOL * problem.scale(a):
        return None
    return a


def _is_new(a: np.ndarray, roots: list[np.ndarray]) -> bool:
    return all(np.abs(a - r).max() > DEDUP_TOL * (1.0 + np.abs(r).max()) for r in roots)


def _starts(problem: _Static, n_random: int, seed: int) -> list[np.ndarray]:
    """The documented starting points (see :func:`equilibria`)."""
    n = problem.b.size
    starts: list[np.ndarray] = [np.zeros(n)]
    # linear response to the load
    if np.any(problem.b != 0.0):
        try:
            starts.append(np.linalg.solve(problem.k, problem.b))
        except np.linalg.LinAlgError:
            pass
    # buckling analysis: K v = -sigma C v (C = diag(cubic)); for real sigma > 0,
    # +- sqrt(sigma / v^T diag(s2) v) v is an exact buckled state when b = 0.
    sig, vec = scipy.linalg.eig(-problem.k, np.diag(problem.cubic))
    amp_ref = 0.5
    buckled: list[np.ndarray] = []
    for s, v in zip(sig, vec.T):
        if not s.real > 0.0:  # a stiff direction: no buckled state along it
            continue
        for part in (v.real, v.imag):
            norm = float(problem.s2 @ (part * part))
            if norm <= 1e-24:
                continue
            scale = math.sqrt(max(abs(s.real), 0.25) / norm)
            amp_ref = max(amp_ref, scale * float(np.abs(part).max()))
            buckled += [scale * part, -scale * part]
    # amplitude at which the cubic term balances the load
    amp_ref = max(amp_ref, float(np.cbrt(np.abs(problem.b).max() / problem.cubic[0])))
    starts += buckled
    # single modal shapes, both signs
    for r in range(min(n, 2)):
        e = np.zeros(n)
        e[r] = amp_ref
        starts += [e, -e]
    # seeded random starts
    rng = np.random.default_rng(seed)
    for _ in range(n_random):
        z = rng.standard_normal(n) / np.arange(1, n + 1)
        starts.append(amp_ref * rng.uniform(0.3, 1.5) * z / np.abs(z).max())
    return starts


#: Function evaluations allowed to one deflated solve (a converging solve needs ~10-30).
_MAXFEV_DEFLATED = 30


def _find_roots(problem: _Static, n_random: int, seed: int, max_per_start: int = 2) -> list[np.ndarray]:
    roots: list[np.ndarray] = []
    for x0 in _starts(problem, n_random, seed):
        for _ in range(max_per_start):
            sol = scipy.optimize.root(
                _deflated(problem, roots),
                x0,
                jac=True,
                method="hybr",
                options={"xtol": 1e-12, "maxfev": _MAXFEV_DEFLATED},
            )
            a = _polish(problem, sol.x)
            if a is None or not _is_new(a, roots):
                break
            roots.append(a)
    return roots


def _make_equilibrium(a: np.ndarray, jac: np.ndarray, delta: float, sensor: np.ndarray) -> Equilibrium:
    eig = _eigs_from_static(jac, delta)
    max_real = float(eig[0].real)
    a = a.copy()
    a.flags.writeable = False
    eig.flags.writeable = False
    return Equilibrium(a=a, w=float(sensor @ a), eigenvalues=eig, stable=max_real < -STABILITY_TOL, max_real=max_real)


def equilibria(params: PanelParams, load_factor: float = 1.0, *, n_random: int = 4, seed: int = 0) -> list[Equilibrium]:
    """Every static equilibrium of a steady pull-up at load factor ``load_factor``.

    Starts (each solved with deflation by the roots already found, up to two roots per
    start): the flat plate ``a = 0``; the linear response ``K^-1 b``; from the buckling
    analysis ``K v = -sigma diag(cubic) v``, for every ``Re(sigma) > 0``,
    ``+-sqrt(max(Re sigma, 1/4) / u^T diag(s2) u) u`` with ``u`` the real and the imaginary
    part of ``v`` (exact buckled states when ``b = 0`` and ``sigma`` is real); ``+-`` each of
    the first two modal shapes at a reference amplitude (the
    largest buckling amplitude, at least 0.5 and the cubic-load balance
    ``(|b|/cubic_1)^(1/3)``); ``n_random`` starts drawn from
    ``np.random.default_rng(seed)`` (mode ``r`` weighted ``1/r``). Roots are polished on the
    undeflated system (``|F|_inf <= 1e-11 (1 + |K| |a| + |b|)``) and deduplicated to
    ``1e-7 (1 + |a|)``.

    The search is thorough, not exhaustive: Newton from finitely many starts can in
    principle miss an equilibrium with a tiny basin. The tests check the count against an
    independent reduction to one scalar unknown ``S = sum s2 a^2`` on paper and random cases.

    Args:
        params: the panel.
        load_factor: steady load factor ``n`` (``Omega = (n - 1) a g/v0^2``), finite.
        n_random: number of random starts, >= 0.
        seed: seed of the random starts.

    Returns:
        The equilibria sorted by sensor deflection ``w``.
    """
    params = _check_params(params)
    load_factor = _check_load_factor(load_factor)
    n_random = integer("n_random", n_random, minimum=0)
    c = coefficients(params)
    k, b = _static_terms(params, load_factor)
    problem = _Static(k=k, b=b, cubic=c.cubic, s2=c.s2)
    roots = _find_roots(problem, int(n_random), seed)
    out = [_make_equilibrium(a, problem.jac(a), c.delta, c.sensor) for a in roots]
    return sorted(out, key=lambda e: e.w)


def has_stable_equilibrium(params: PanelParams, load_factor: float = 1.0) -> bool:
    """Whether :func:`equilibria` finds at least one stable equilibrium."""
    return any(e.stable for e in equilibria(params, load_factor))
