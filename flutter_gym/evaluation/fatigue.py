"""Fatigue damage of a deflection history: rainflow counting (ASTM E1049, the ``rainflow``
package) and Miner's rule on a Basquin S-N curve.

Stress from deflection (the assumption, stated): the surface bending stress of the panel's
first mode, ``sigma = E/(1 - nu^2) (pi^2/2) (h/a)^2 (w/h)``, i.e. the curvature
``pi^2 w/a^2`` of ``sin(pi z/a)`` times ``E h/(2 (1 - nu^2))``. For the aluminium panel of the
env (E = 70 GPa, nu = 0.3, h/a = 0.008) this is **24.3 MPa per unit w/h**. Higher modes
(larger curvature per unit w) and the membrane stress are left out, and stress ranges are
taken as fully reversed (no mean-stress correction), so the numbers compare maneuvers with
each other, not with a certified life.

S-N curve (Basquin, stress amplitude against reversals): ``sigma_a = sigma_f' (2 N)^b`` with
``sigma_f' = 900 MPa, b = -0.102`` (2024-T3 aluminium, Dowling, *Mechanical Behavior of
Materials*, Table 14.1), no endurance limit. A cycle of amplitude ``sigma_a`` uses up
``1/N(sigma_a)`` of the life; Miner's rule sums ``count/N`` (half cycles count 0.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_SN", "SNCurve", "miner_damage", "rainflow_cycles", "stress_per_unit_w"]


def stress_per_unit_w(E: float = 70e9, nu: float = 0.3, h_over_a: float = 0.008) -> float:
    """Bending stress (Pa) per unit ``w/h`` of the first mode: ``E/(1-nu^2) pi^2/2 (h/a)^2``."""
    return E / (1.0 - nu * nu) * 0.5 * math.pi**2 * h_over_a**2


@dataclass(frozen=True)
class SNCurve:
    """Basquin curve ``sigma_a = sigma_f (2 N)^b`` (Pa; b < 0)."""

    sigma_f: float = 900e6
    b: float = -0.102
    name: str = "Basquin 2024-T3 aluminium: sigma_a = 900 MPa (2N)^-0.102"

    def cycles_to_failure(self, amplitude: np.ndarray | float) -> np.ndarray:
        """N (cycles) at stress amplitude ``amplitude`` (Pa); inf at zero amplitude."""
        a = np.asarray(amplitude, dtype=float)
        with np.errstate(divide="ignore"):
            return 0.5 * (a / self.sigma_f) ** (1.0 / self.b)


DEFAULT_SN = SNCurve()


def rainflow_cycles(series: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ranges, counts) of the rainflow cycles of ``series`` (ASTM E1049-85 via ``rainflow``)."""
    try:
        import rainflow
    except ImportError as exc:  # pragma: no cover
        raise ImportError("fatigue damage needs the 'fatigue' extra: pip install 'flutter_gym[fatigue]'") from exc
    x = np.asarray(series, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 3:
        return np.zeros(0), np.zeros(0)
    cyc = rainflow.count_cycles(x)
    if not cyc:
        return np.zeros(0), np.zeros(0)
    r, c = np.array(cyc, dtype=float).T
    return r, c


def miner_damage(w_history: np.ndarray, sn: SNCurve = DEFAULT_SN, stress_per_w: float | None = None) -> float:
    """Miner damage ``sum count / N(sigma_a)`` of a ``w/h`` history, ``sigma_a = k range/2``."""
    k = stress_per_unit_w() if stress_per_w is None else stress_per_w
    ranges, counts = rainflow_cycles(w_history)
    if ranges.size == 0:
        return 0.0
    amp = 0.5 * k * ranges
    n_f = sn.cycles_to_failure(amp)
    return float(np.sum(counts / n_f))
