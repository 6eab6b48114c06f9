"""Analysis toolkit: equilibria and flutter boundary, Lyapunov exponents, Poincare sections,
spectra, response classes, and sweeps (bifurcation, Lyapunov / class maps, basins) over any
``concurrent.futures.Executor``. All functions are stateless.
"""

from __future__ import annotations

from .equilibria import Equilibrium, equilibria
from .flutter import flutter_boundary, linear_eigenvalues
from .lyapunov import lorenz_lyapunov_spectrum, lyapunov_exponent, lyapunov_spectrum

__all__ = [
    "Equilibrium",
    "equilibria",
    "flutter_boundary",
    "linear_eigenvalues",
    "lorenz_lyapunov_spectrum",
    "lyapunov_exponent",
    "lyapunov_spectrum",
]
