"""Analysis toolkit: equilibria and flutter boundary, periodic orbits and their continuation
(Floquet multipliers, folds, period doublings, torus bifurcations), Lyapunov exponents,
Poincare sections, spectra, response classes, and sweeps (bifurcation, Lyapunov / class maps,
basins) over any ``concurrent.futures.Executor``. All functions are stateless.
"""

from __future__ import annotations

from .classify import Response, classify
from .continuation import OrbitBranch, continue_many, continue_orbits, hopf_point, switch_branch
from .equilibria import Equilibrium, equilibria
from .flutter import flutter_boundary, linear_eigenvalues
from .lyapunov import lorenz_lyapunov_spectrum, lyapunov_exponent, lyapunov_spectrum
from .orbits import Orbit, OrbitNotConverged, periodic_orbit
from .poincare import PeakMap, PoincareSection, count_distinct, peak_map, poincare_section
from .spectra import PowerSpectrum, power_spectrum
from .sweeps import BasinMap, BifurcationResult, ClassMap, LyapunovMap, basin_map, bifurcation, class_map, lle_map

__all__ = [
    "Orbit",
    "OrbitBranch",
    "OrbitNotConverged",
    "continue_many",
    "continue_orbits",
    "hopf_point",
    "periodic_orbit",
    "switch_branch",
    "lle_map",
    "class_map",
    "bifurcation",
    "basin_map",
    "LyapunovMap",
    "ClassMap",
    "BifurcationResult",
    "BasinMap",
    "power_spectrum",
    "poincare_section",
    "peak_map",
    "count_distinct",
    "classify",
    "Response",
    "PowerSpectrum",
    "PoincareSection",
    "PeakMap",
    "Equilibrium",
    "equilibria",
    "flutter_boundary",
    "linear_eigenvalues",
    "lorenz_lyapunov_spectrum",
    "lyapunov_exponent",
    "lyapunov_spectrum",
]
