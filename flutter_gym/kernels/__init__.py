"""Compiled RK4 kernels for Eq. 20 (the only package that compiles anything).

For each number of modes ``N`` only the straight-line RK4 step is generated
(:mod:`~flutter_gym.kernels.codegen`); everything around it is ordinary numba code built by
factories over that step: the integrators (:mod:`~flutter_gym.kernels.integrators`), the
analysis drivers (:mod:`~flutter_gym.kernels.analysis`) and the environment step
(:mod:`~flutter_gym.kernels.env`). :func:`kernels_for` returns the generated module with
those kernels attached; compiled code is cached on disk (:mod:`~flutter_gym.kernels.cache`).
The package's other compiled functions live here too and cache the same way
(``cached_njit``): the flutter-boundary loops (:mod:`~flutter_gym.kernels.flutter`), the
envs' array helpers (:mod:`~flutter_gym.kernels.arrays`) and the benchmarks' plain numba
baselines (:mod:`~flutter_gym.kernels.baselines`). numba's private caching API is used only
in :mod:`~flutter_gym.kernels.numba_internals`.

State layout: ``x = (a_1..a_N, a_1'..a_N')``. Packed coefficients: see :func:`pack`.
Maneuvers: ``(kind, table)`` from :mod:`flutter_gym.maneuvers`.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from types import ModuleType

import numpy as np

from ..paths import package_dir
from ..validation import integer
from . import cache
from .analysis import make_analysis
from .cache import CacheWarning, cache_dir, exec_module, make_jit, write_source
from .codegen import step_source
from .env import make_env_kernels
from .integrators import make_integrators
from .layout import BLOCK, FLUSH_TINY, STATUS_DIVERGED, STATUS_OK, coef_size, pack
from .maneuver import maneuver, maneuver_eps, pulse_stages, sincos_pulse, stage_maneuver
from .planning import make_planning_kernels

__all__ = [
    "BLOCK",
    "FLUSH_TINY",
    "STATUS_DIVERGED",
    "STATUS_OK",
    "CacheWarning",
    "coef_size",
    "kernels_for",
    "pack",
    "rk4_stability_limit",
]

_cache_dir = cache_dir


def rk4_stability_limit(eigenvalues: np.ndarray) -> float:
    """Largest ``dt`` with ``|R(z dt)| <= 1`` for the given eigenvalue(s) of largest modulus.

    ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` is RK4's amplification factor. Eigenvalues
    with a positive real part (growing modes) are taken on the imaginary axis, whose limit
    is ``2 sqrt 2/|z|``.
    """
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    z = lam[np.argmax(np.abs(lam))]
    if abs(z) == 0.0:
        return np.inf
    if z.real > 0.0:
        z = 1j * abs(z)

    def amp(h: float) -> float:
        w = z * h
        return abs(1 + w + w**2 / 2 + w**3 / 6 + w**4 / 24)

    lo, hi = 0.0, 3.0 / abs(z)
    if amp(hi) <= 1.0 + 1e-12:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if amp(mid) <= 1.0 + 1e-12 else (lo, mid)
    return lo


def _source(n: int) -> str:
    """The generated source for ``n`` modes."""
    return step_source(n)


def _digest(src: str) -> str:
    """Digest of the generated source and of the kernel modules that compile around it."""
    h = hashlib.sha256(src.encode())
    for path in sorted((package_dir() / "kernels").glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _attach(module: ModuleType, folder: Path | None) -> ModuleType:
    """The kernels built around the generated steps of ``module``, as its attributes."""
    jit = make_jit(folder, module.__name__)
    parts = [make_integrators(module, jit)]
    parts.append(make_analysis(module, jit, parts[0]))
    parts.append(make_env_kernels(module, jit))
    parts.append(make_planning_kernels(module, jit))
    for part in parts:
        for name, value in vars(part).items():
            setattr(module, name, value)
    for name, fn in (
        ("maneuver", maneuver),
        ("maneuver_eps", maneuver_eps),
        ("pulse_stages", pulse_stages),
        ("sincos_pulse", sincos_pulse),
        ("stage_maneuver", stage_maneuver),
    ):
        setattr(module, name, fn)
    return module


def _load_module(n: int) -> ModuleType:
    """Generate, write (when a cache directory is usable) and import the module for n modes
    and attach the kernels; without a usable cache, the same kernels compiled in memory."""
    src = _source(n)
    name = f"flutter_gym_kernels_n{n}_{_digest(src)}"
    folder = cache_dir()
    if folder is not None:
        try:
            path = write_source(folder, name, src)
            module = exec_module(name, src, str(path))
            return _attach(module, folder)
        except (OSError, RuntimeError) as exc:  # full disk; numba: "cannot cache function"
            cache._warn_once(f"flutter_gym: kernel cache {folder} unusable ({exc}); compiling in memory (not cached)")
    return _attach(exec_module(name, src, f"<flutter_gym kernels n={n}>"), None)


@functools.cache
def kernels_for(n: int) -> ModuleType:
    """The compiled kernels for ``n`` modes (generated step, cached on disk)."""
    return _load_module(integer("kernels_for: n", n, 1, 32))
