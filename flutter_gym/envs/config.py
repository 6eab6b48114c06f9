"""Validated configuration of :class:`~flutter_gym.envs.PanelFlutterPullUpEnv` and presets.

Every ``gym.make`` keyword of the environment is a field of :class:`EnvConfig`; invalid
values raise ``ValueError`` / ``TypeError`` naming the value and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..params import PanelParams
from ..simulate import max_stable_dt
from ..validation import InputError, InputTypeError, real

__all__ = [
    "ALUMINIUM",
    "G0",
    "OBSERVATIONS",
    "PRESETS",
    "STARTS",
    "EnvConfig",
    "apply_preset",
    "default_params",
    "panel_time_scale",
    "params_from",
]

#: Starting states (``start=``).
STARTS = ("large_lco", "small_lco", "random", "paper")
#: Observation modes (``observation=``).
OBSERVATIONS = ("full", "sensors")
#: Standard gravity, m/s^2.
G0 = 9.80665
#: The panel assumed for the tau-to-seconds scale: aluminium, chord a = 0.3 m (with the
#: paper's a g/v0^2 = 1.45e-5 this is v0 = 450 m/s, i.e. M = 1.3 near sea level).
ALUMINIUM = {"E": 70e9, "rho_m": 2700.0, "a": 0.3}


def panel_time_scale(
    h_over_a: float = 0.008,
    nu: float = 0.3,
    E: float = ALUMINIUM["E"],
    rho_m: float = ALUMINIUM["rho_m"],
    a: float = ALUMINIUM["a"],
) -> float:
    """Seconds per unit of the paper's tau: ``t = tau sqrt(rho_m h a^4 / D)``,
    ``D = E h^3 / (12 (1 - nu^2))``, ``h = a h_over_a`` (default: 0.0243 s)."""
    h = a * h_over_a
    d = E * h**3 / (12.0 * (1.0 - nu**2))
    return math.sqrt(rho_m * h * a**4 / d)


def default_params() -> PanelParams:
    """The env's default flight condition: ``lam = 150, Rx = -3 pi^2`` (two limit cycles)."""
    return PanelParams(lam=150.0, rx=-3.0 * np.pi**2)


def params_from(value: object) -> PanelParams:
    """``params=`` as a :class:`PanelParams` or as plain numbers: a mapping of PanelParams
    fields (e.g. ``{"lam": 200, "rx": -39.48}``, what an RL Zoo YAML can hold) replacing
    those of :func:`default_params`."""
    if isinstance(value, PanelParams):
        return value
    if isinstance(value, Mapping):
        allowed = [f.name for f in fields(PanelParams)]
        bad = sorted(str(k) for k in value if k not in allowed)
        if bad:
            raise InputError(f"PanelFlutterPullUpEnv: params has unknown field(s) {bad}; allowed: {allowed}")
        return replace(default_params(), **dict(value))
    raise InputTypeError(f"PanelFlutterPullUpEnv: params must be a PanelParams or a dict of its fields, got {value!r}")


def apply_preset(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments with ``preset=name`` expanded: ``PRESETS[name]`` under the other
    keywords (an explicit keyword wins)."""
    kw = dict(kwargs)
    if "preset" not in kw:
        return kw
    name = kw.pop("preset")
    if not isinstance(name, str) or name not in PRESETS:
        raise InputError(f"PanelFlutterPullUpEnv: preset must be one of {sorted(PRESETS)}, got {name!r}")
    return {**PRESETS[name], **kw}


def _real(name: str, value: object) -> float:
    return real(f"PanelFlutterPullUpEnv: {name}", value)


@dataclass(frozen=True)
class EnvConfig:
    """All keyword arguments of the environment (see its docstring, section Arguments)."""

    params: PanelParams = field(default_factory=default_params)
    start: str = "large_lco"
    maneuver_window: float = 20.0
    coast_window: float = 10.0
    control_interval: float = 0.1
    dt: float = 1e-3
    n_min: float = 1.0
    n_max: float = 6.0
    onset_rate_limit: float = 15.0
    tau_seconds: float | None = None
    required_turn: float = 10.0
    w_deflection: float = 1.0
    w_chaos: float = 0.1
    w_effort: float = 0.1
    w_turn: float = 50.0
    w_termination: float = 100.0
    chaos_window: float = 5.0
    structural_limit: float = 2.5
    observation: str = "full"
    sensor_points: tuple[float, ...] = (0.25, 0.5, 0.75)
    history: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", params_from(self.params))
        for f in fields(self):
            if f.name in ("params", "start", "observation", "sensor_points", "tau_seconds"):
                continue
            object.__setattr__(self, f.name, _real(f.name, getattr(self, f.name)))
        if self.tau_seconds is None:
            object.__setattr__(self, "tau_seconds", panel_time_scale(self.params.h_over_a, self.params.nu))
        else:
            object.__setattr__(self, "tau_seconds", _real("tau_seconds", self.tau_seconds))
        if not isinstance(self.start, str) or self.start not in STARTS:
            raise InputError(f"PanelFlutterPullUpEnv: start must be one of {STARTS}, got {self.start!r}")
        if not isinstance(self.observation, str) or self.observation not in OBSERVATIONS:
            raise InputError(
                f"PanelFlutterPullUpEnv: observation must be one of {OBSERVATIONS}, got {self.observation!r}"
            )
        try:
            pts = tuple(float(z) for z in self.sensor_points)
        except (TypeError, ValueError):
            raise InputTypeError(
                f"PanelFlutterPullUpEnv: sensor_points must be a sequence of numbers, got {self.sensor_points!r}"
            ) from None
        if not pts or not all(0.0 < z < 1.0 for z in pts):
            raise InputError(
                "PanelFlutterPullUpEnv: sensor_points must be a non-empty sequence in (0, 1), got "
                f"{self.sensor_points!r}"
            )
        object.__setattr__(self, "sensor_points", pts)
        positive = (
            "maneuver_window",
            "control_interval",
            "dt",
            "onset_rate_limit",
            "tau_seconds",
            "required_turn",
            "chaos_window",
            "structural_limit",
            "history",
        )
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise InputError(f"PanelFlutterPullUpEnv: {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("coast_window", "w_deflection", "w_chaos", "w_effort", "w_turn", "w_termination"):
            if getattr(self, name) < 0.0:
                raise InputError(f"PanelFlutterPullUpEnv: {name} must be >= 0, got {getattr(self, name)!r}")
        if not self.n_min >= 0.0:
            raise InputError(f"PanelFlutterPullUpEnv: n_min must be >= 0, got {self.n_min!r}")
        if not self.n_max > self.n_min:
            raise InputError(f"PanelFlutterPullUpEnv: n_max must be > n_min={self.n_min!r}, got {self.n_max!r}")
        if not self.n_min <= 1.0 <= self.n_max:
            raise InputError(
                f"PanelFlutterPullUpEnv: [n_min, n_max] must contain level flight n = 1, got "
                f"[{self.n_min!r}, {self.n_max!r}]"
            )
        ratio = self.control_interval / self.dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise InputError(
                f"PanelFlutterPullUpEnv: control_interval={self.control_interval!r} must be a whole "
                f"multiple of dt={self.dt!r}"
            )
        for name in ("maneuver_window", "coast_window"):
            k = getattr(self, name) / self.control_interval
            if abs(k - round(k)) > 1e-9 * max(1.0, k):
                raise InputError(
                    f"PanelFlutterPullUpEnv: {name}={getattr(self, name)!r} must be a whole multiple "
                    f"of control_interval={self.control_interval!r}"
                )
        omega = (self.n_max - 1.0) * self.params.ag_over_v0sq
        limit = max_stable_dt(self.params, omega)
        if self.dt > 0.5 * limit:
            raise InputError(
                f"PanelFlutterPullUpEnv: dt={self.dt!r} is beyond half RK4's stability limit "
                f"{limit:.4g} for {self.params}; use dt <= {0.5 * limit:.3g}"
            )

    # ---- derived quantities -------------------------------------------------------------
    @property
    def substeps(self) -> int:
        """RK4 steps per control interval."""
        return int(round(self.control_interval / self.dt))

    @property
    def maneuver_steps(self) -> int:
        """Control steps in the maneuver window."""
        return int(round(self.maneuver_window / self.control_interval))

    @property
    def episode_steps(self) -> int:
        """Control steps of a full episode (maneuver + coast window)."""
        return self.maneuver_steps + int(round(self.coast_window / self.control_interval))

    @property
    def rate_per_tau(self) -> float:
        """The g-onset limit in load factor per unit tau: ``onset_rate_limit * tau_seconds``."""
        return self.onset_rate_limit * float(self.tau_seconds)  # type: ignore[arg-type]

    @property
    def chaos_alpha(self) -> float:
        """Smoothing factor of the exponential moving average of the Lyapunov estimate."""
        return min(1.0, self.control_interval / self.chaos_window)

    # ---- the action's (and the observed load factor's) scaling to [-1, 1] ----------------
    def action_of(self, n: Any) -> Any:
        """The action (or the observation column) of load factor ``n``:
        ``2 (n - n_min) / (n_max - n_min) - 1``; ``n_min`` -> -1, ``n_max`` -> 1."""
        return 2.0 * (n - self.n_min) / (self.n_max - self.n_min) - 1.0

    def load_factor_of(self, a: Any) -> Any:
        """The load factor of action (or observation column) ``a``, the inverse of
        :meth:`action_of`: ``n_min + (a + 1) / 2 (n_max - n_min)``."""
        return self.n_min + (a + 1.0) / 2.0 * (self.n_max - self.n_min)


#: Documented scenarios: ``gym.make("PanelFlutterPullUp-v0", **PRESETS[name])``, or by name,
#: ``gym.make("PanelFlutterPullUp-v0", preset=name)`` (what an RL Zoo YAML can hold).
PRESETS: dict[str, dict[str, object]] = {
    # The paper's base case (Sec. III.G, Figs. 3a/10): two coexisting limit cycles at n = 1;
    # start on the large one, end on the small one while delivering the turn.
    "default": {},
    # Paper Fig. 10 the other way round: start on the small cycle and keep it.
    "keep_small_lco": {"start": "small_lco"},
    # A chaotic flight condition (Rx = -4 pi^2, lam = 200): reduce the chaotic response.
    "chaotic": {"params": PanelParams(lam=200.0, rx=-4.0 * np.pi**2), "start": "paper"},
    # Paper Fig. 8: P = 60, lam = 355 is a fixed point at n = 1 but periodic at n = 2:
    # turn without exciting flutter.
    "maneuver_induced_flutter": {"params": PanelParams(lam=355.0, pressure=60.0), "start": "paper"},
}
