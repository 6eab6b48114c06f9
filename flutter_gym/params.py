"""Panel parameters and the one assembly of the coefficients of Eq. 20-21.

Sipcic & Morino (1991), Eq. 20::

    a'' + delta a' + G a + f(a) + gamma Omega^2 a = p + Omega' d + Omega v

with the coefficients of Eq. 21 (see ``docs/model.md`` for the conventions that the
printed text leaves open). Everything that needs a coefficient of the model -- kernels,
equilibria, flutter boundary, environments -- takes it from :func:`coefficients`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from .validation import InputError, integer, real

__all__ = [
    "DAMPING_CONVENTIONS",
    "MAX_MODES",
    "Coefficients",
    "NegativeDampingWarning",
    "PanelParams",
    "coefficients",
    "aero_pattern",
    "mode_shapes",
]

#: Allowed values of :attr:`PanelParams.damping`.
DAMPING_CONVENTIONS = ("paper", "signed", "high_mach")
#: Largest number of Galerkin modes accepted (the paper uses 6; 8 is already converged).
MAX_MODES = 32


class NegativeDampingWarning(UserWarning):
    """The literal ("signed") aerodynamic damping is negative (M < sqrt 2)."""


@dataclass(frozen=True)
class PanelParams:
    """Dimensionless parameters of the panel, the flow and the airplane (paper Sec. III).

    Defaults are the paper's values: ``mu/M = 0.023, alpha = 1, nu = 0.3, h/a = 0.008,
    M = 1.3, a g / v0^2 = 1.45e-5``, sensor at ``z/a = 0.75``, 6 modes, ``P = Rx = 0``.

    Attributes:
        n_modes: number of Galerkin modes ``sin(r pi z/a)``, 1..32.
        lam: dynamic pressure ``lambda = 2 q a^3/(beta D)``, >= 0.
        rx: in-plane load ``Rx = Nx a^2/D``; negative is compression (buckles below -pi^2).
        pressure: static pressure differential ``P = dp a^4/(D h)``.
        mu_over_mach: mass ratio over Mach number ``mu/M``, > 0.
        mach: Mach number, > 1 and <= 1e100 (supersonic piston theory).
        alpha: support-stiffness factor ``K a/(K a + E h)``, in (0, 1].
        nu: Poisson's ratio, in [0, 0.5).
        h_over_a: thickness over length, > 0.
        ag_over_v0sq: ``a g / v0^2``, >= 0 (scales the load factor into ``Omega``).
        sensor_z: chordwise station ``z/a`` of the deflection sensor, in (0, 1).
        damping: aerodynamic-damping convention, one of ``"paper"`` (magnitude of the
            printed factor, reproduces the published results), ``"signed"`` (literal,
            negative for M < sqrt 2) or ``"high_mach"`` (factor 1, Dowell's form).
    """

    n_modes: int = 6
    lam: float = 150.0
    rx: float = 0.0
    pressure: float = 0.0
    mu_over_mach: float = 0.023
    mach: float = 1.3
    alpha: float = 1.0
    nu: float = 0.3
    h_over_a: float = 0.008
    ag_over_v0sq: float = 1.45e-5
    sensor_z: float = 0.75
    damping: str = "paper"

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_modes", integer("PanelParams.n_modes", self.n_modes, 1, MAX_MODES, type_error=True))
        for f in fields(self):
            if f.name in ("n_modes", "damping"):
                continue
            object.__setattr__(self, f.name, real(f"PanelParams.{f.name}", getattr(self, f.name)))
        bounds = {
            "lam": (self.lam >= 0.0, ">= 0"),
            "mu_over_mach": (self.mu_over_mach > 0.0, "> 0"),
            "mach": (1.0 < self.mach <= 1e100, "> 1 and <= 1e100 (supersonic piston theory; M^2 must stay finite)"),
            "alpha": (0.0 < self.alpha <= 1.0, "in (0, 1]"),
            "nu": (0.0 <= self.nu < 0.5, "in [0, 0.5)"),
            "h_over_a": (self.h_over_a > 0.0, "> 0"),
            "ag_over_v0sq": (self.ag_over_v0sq >= 0.0, ">= 0"),
            "sensor_z": (0.0 < self.sensor_z < 1.0, "in (0, 1)"),
        }
        for name, (ok, allowed) in bounds.items():
            if not ok:
                raise InputError(f"PanelParams.{name} must be {allowed}, got {getattr(self, name)!r}")
        if not isinstance(self.damping, str) or self.damping not in DAMPING_CONVENTIONS:
            raise InputError(f"PanelParams.damping must be one of {DAMPING_CONVENTIONS}, got {self.damping!r}")

    @property
    def beta(self) -> float:
        """``sqrt(M^2 - 1)``."""
        return math.sqrt(self.mach**2 - 1.0)

    @property
    def mu(self) -> float:
        """Mass ratio ``mu = rho a/(rho_m h)`` = ``(mu/M) * M``."""
        return self.mu_over_mach * self.mach

    @property
    def damping_factor(self) -> float:
        """The factor multiplying ``sqrt(lam mu/M)`` in ``delta``, per :attr:`damping`."""
        printed = (self.mach**2 - 2.0) / (self.mach**2 - 1.0)
        if self.damping == "paper":
            return abs(printed)
        if self.damping == "signed":
            return printed
        return 1.0

    def omega(self, load_factor: float | np.ndarray) -> float | np.ndarray:
        """Dimensionless angular velocity ``Omega = (n - 1) a g/v0^2`` of a steady pull-up."""
        return (np.asarray(load_factor, dtype=float) - 1.0) * self.ag_over_v0sq


@dataclass(frozen=True, eq=False)
class Coefficients:
    """Coefficients of Eq. 20-21 for one :class:`PanelParams` (arrays are read-only).

    ``f_r = cubic[r] * a_r * sum_s s2[s] a_s^2``; the sensor deflection is
    ``w/h = sensor @ a``.
    """

    G: np.ndarray  # (N, N) aerodynamic + bending + in-plane stiffness = lam A + diag
    delta: float  # aerodynamic damping
    gamma: float  # coefficient of Omega^2 a
    p: np.ndarray  # (N,) static pressure load
    d: np.ndarray  # (N,) coefficient of Omega'
    v: np.ndarray  # (N,) coefficient of Omega
    cubic: np.ndarray  # (N,) 3 r^2 pi^4 alpha (1 - nu^2)
    s2: np.ndarray  # (N,) s^2
    sensor: np.ndarray  # (N,) sin(r pi z_sensor)
    lam: float  # lambda, the factor of the aerodynamic pattern A in G
    kappa: float  # 3 pi^4 alpha (1 - nu^2), so cubic = kappa r^2

    @property
    def n_modes(self) -> int:
        return self.G.shape[0]

    def linear_matrix(self, omega: float = 0.0) -> np.ndarray:
        """State matrix ``A`` (2N x 2N) of the flat-plate linearisation, ``x' = A x``."""
        n = self.n_modes
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -self.G - self.gamma * omega**2 * np.eye(n)
        a[n:, n:] = -self.delta * np.eye(n)
        return a


def mode_shapes(n_modes: int, z: float | np.ndarray) -> np.ndarray:
    """``sin(r pi z)`` for r = 1..n_modes; shape ``z.shape + (n_modes,)``."""
    r = np.arange(1, n_modes + 1)
    return np.sin(np.multiply.outer(np.asarray(z, dtype=float), r) * np.pi)


def aero_pattern(n_modes: int) -> np.ndarray:
    """``A_rs = 2 r s/(r^2 - s^2) [1 - (-1)^(r+s)]`` (zero on the diagonal): ``G = lam A + diag``.

    The constant, antisymmetric shape of the aerodynamic stiffness (the compiled kernels
    embed its entries as constants).
    """
    r = np.arange(1, n_modes + 1, dtype=float)
    rr, ss = np.meshgrid(r, r, indexing="ij")
    odd = 1.0 - (-1.0) ** (rr + ss)  # 2 where r + s is odd, else 0
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rr != ss, 2.0 * rr * ss / (rr**2 - ss**2) * odd, 0.0)


def coefficients(params: PanelParams) -> Coefficients:
    """Assemble the coefficients of Eq. 20-21 (the only place the model is written down)."""
    if not isinstance(params, PanelParams):
        raise TypeError(f"coefficients() needs a PanelParams, got {type(params).__name__}")
    if params.damping == "signed" and params.damping_factor < 0.0:
        warnings.warn(
            f"damping='signed' at mach={params.mach} < sqrt(2) makes the aerodynamic damping "
            f"negative (delta = {params.damping_factor * math.sqrt(params.lam * params.mu_over_mach):.4g}); "
            "every static state is then unstable. Use damping='paper' to reproduce the paper.",
            NegativeDampingWarning,
            stacklevel=2,
        )
    return _coefficients_cached(params)


@lru_cache(maxsize=256)
def _coefficients_cached(params: PanelParams) -> Coefficients:
    n = params.n_modes
    r = np.arange(1, n + 1, dtype=float)
    g = params.lam * aero_pattern(n) + np.diag((r * np.pi) ** 2 * params.rx + (r * np.pi) ** 4)
    kappa = 3.0 * np.pi**4 * params.alpha * (1.0 - params.nu**2)

    beta, mu, a_over_h = params.beta, params.mu, 1.0 / params.h_over_a
    odd_r = 1.0 - (-1.0) ** r  # 2 for odd r, 0 for even
    coef = Coefficients(
        G=g,
        delta=params.damping_factor * math.sqrt(params.lam * params.mu_over_mach),
        gamma=-beta * params.lam / mu,
        p=2.0 * params.pressure * odd_r / (np.pi * r),
        d=-2.0 * (-1.0) ** r / (np.pi * r) * math.sqrt(beta * params.lam / mu) * a_over_h,
        v=-2.0 * (beta * params.lam / mu) * a_over_h * odd_r / (np.pi * r),
        cubic=kappa * r**2,
        s2=r**2,
        sensor=mode_shapes(n, params.sensor_z),
        lam=params.lam,
        kappa=kappa,
    )
    for arr in (coef.G, coef.p, coef.d, coef.v, coef.cubic, coef.s2, coef.sensor):
        arr.flags.writeable = False
    return coef
