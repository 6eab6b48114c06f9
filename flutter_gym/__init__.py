"""flutter_gym: fluttering 2-D panels on an airplane in a pull-up (Sipcic & Morino 1991).

A fast simulator of the paper's Eq. 20-21, analysis tools, and the Gymnasium environment
``PanelFlutterPullUp-v0``.
"""

from __future__ import annotations

from . import envs  # the Gymnasium environments (registered below)
from .analysis.classify import Response, classify
from .analysis.flutter import flutter_boundary
from .analysis.lyapunov import lyapunov_exponent
from .envs.registration import register_envs as _register_envs
from .maneuvers import ConstantPullUp, Maneuver, ScheduledPullUp, SinusoidalPullUp
from .params import Coefficients, PanelParams, coefficients
from .simulate import DivergenceWarning, SimulationDiverged, Trajectory, simulate

_register_envs()

__version__ = "0.2.0"

__all__ = [
    "Coefficients",
    "ConstantPullUp",
    "DivergenceWarning",
    "Maneuver",
    "Response",
    "PanelParams",
    "ScheduledPullUp",
    "SimulationDiverged",
    "SinusoidalPullUp",
    "Trajectory",
    "classify",
    "coefficients",
    "envs",
    "flutter_boundary",
    "lyapunov_exponent",
    "simulate",
]
