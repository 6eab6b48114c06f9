"""What the scalar env, the vector env and the SB3 adapter share: the compiled step kernel,
the observation map, the starting states and the batched episode bookkeeping.

All three call one compiled kernel, ``env_step`` of :mod:`flutter_gym.kernels.env`
(the scalar env with a batch of one), so they agree bit for bit.
"""

from __future__ import annotations

from functools import lru_cache
from types import ModuleType
from typing import Any

import numba
import numpy as np

from .. import kernels
from ..kernels.layout import CFG_REC_EVERY, CUBIC_OFF, ENV_BLOCK, ENV_BOOK, ENV_CFG, ENV_STATS, SENSOR_OFF
from ..params import PanelParams, coefficients, mode_shapes
from ..simulate import simulate
from ..validation import InputError, integer
from .config import EnvConfig
from .kernel_chooser import FastestKernelChooser

__all__ = [
    "EPS_SHADOW",
    "OBS_CLIP",
    "POS_SCALE",
    "RATE_SCALE",
    "BatchCore",
    "check_parallel",
    "episode_limit",
    "attractor_samples",
    "observation_bounds",
    "observation_map",
    "start_state",
]

#: Clip of the state part of the observation.
OBS_CLIP = 10.0
#: Separation of the shadow trajectory (Benettin two-trajectory Lyapunov estimate).
EPS_SHADOW = 1e-8
#: Full observation: ``a_r r^2 / POS_SCALE`` and ``a_r' r^2 / RATE_SCALE``.
POS_SCALE = 0.5
RATE_SCALE = 10.0
#: Sensor observation: ``w/h`` and ``(w/h)' / SENSOR_RATE_SCALE`` at the sensor points.
SENSOR_RATE_SCALE = 10.0
#: Number of bookkeeping components appended to the state part of the observation.
N_EXTRA = 4
#: Spacing (tau) of the sensor records kept for rendering.
RECORD_SPACING = 0.01
#: Status reasons.
REASONS = ("", "diverged", "structural_limit")


def env_kernels(n_modes: int) -> ModuleType:
    """The compiled kernel module holding ``env_step``."""
    return kernels.kernels_for(n_modes)


def observation_map(cfg: EnvConfig) -> np.ndarray:
    """Matrix M (K, 2N) of the state part of the observation, ``obs[:K] = M @ x``."""
    n = cfg.params.n_modes
    if cfg.observation == "full":
        r2 = np.arange(1, n + 1, dtype=float) ** 2
        return np.diag(np.concatenate((r2 / POS_SCALE, r2 / RATE_SCALE)))
    phi = mode_shapes(n, np.asarray(cfg.sensor_points))  # (k, N)
    k = phi.shape[0]
    m = np.zeros((2 * k, 2 * n))
    m[:k, :n] = phi
    m[k:, n:] = phi / SENSOR_RATE_SCALE
    return m


def observation_bounds(cfg: EnvConfig, k_state: int) -> tuple[np.ndarray, np.ndarray]:
    """Low / high of the observation: state part +-OBS_CLIP, then n in [-1, 1], turn
    progress in [-1, 2], maneuver-window and episode time left in [0, 1]."""
    low = np.concatenate((np.full(k_state, -OBS_CLIP), [-1.0, -1.0, 0.0, 0.0])).astype(np.float32)
    high = np.concatenate((np.full(k_state, OBS_CLIP), [1.0, 2.0, 1.0, 1.0])).astype(np.float32)
    return low, high


def _seed_state(n: int, start: str) -> np.ndarray:
    x = np.zeros(2 * n)
    x[n] = 1.0 if start in ("large_lco", "paper") else 0.05
    return x


@lru_cache(maxsize=32)
def attractor_samples(params: PanelParams, dt: float, start: str, t_transient: float = 100.0) -> np.ndarray:
    """States (L, 2N) sampled every ``dt`` along the attractor reached (level flight) from
    ``a_1' = 1`` ("large_lco", the paper's initial state) or ``a_1' = 0.05`` ("small_lco").

    One exact period when the response is periodic (first return of the upward zero
    crossings of w to the same state, to 1e-6), else 10 tau of the attractor. Sampling an
    index uniformly then gives a uniformly distributed phase.
    """
    n = params.n_modes
    tr = simulate(params, None, t_transient + 10.0, dt=dt, x0=_seed_state(n, start), t_start=0.0)
    keep = int(round(10.0 / dt))
    x = np.concatenate((tr.a, tr.adot), axis=1)[-keep:]
    w = tr.w[-keep:]
    up = np.flatnonzero((w[:-1] < 0.0) & (w[1:] >= 0.0)) + 1
    if up.size >= 2:
        scale = np.max(np.abs(x), axis=0) + 1e-12
        for j in range(1, up.size):
            if np.max(np.abs(x[up[j]] - x[up[0]]) / scale) < 1e-6:
                return x[up[0] : up[j]].copy()  # a copy: a view would keep the transient alive
            # tolerance for a period not on the sampling grid: within one step's motion
            step = np.max(np.abs(x[up[0] + 1] - x[up[0]]) / scale)
            if np.max(np.abs(x[up[j]] - x[up[0]]) / scale) < 1.5 * step:
                return x[up[0] : up[j]].copy()  # a copy: a view would keep the transient alive
    return x.copy()


def start_state(cfg: EnvConfig, rng: np.random.Generator, start: str | None = None) -> np.ndarray:
    """A starting state (2N,) drawn with ``rng`` per ``start`` (default ``cfg.start``)."""
    start = cfg.start if start is None else start
    n = cfg.params.n_modes
    if start == "paper":
        return _seed_state(n, "paper")
    if start == "random":
        r2 = np.arange(1, n + 1, dtype=float) ** 2
        u = rng.uniform(-1.0, 1.0, size=2 * n)
        return np.concatenate((u[:n] * 0.5 / r2, u[n:] * 10.0 / r2))
    if start in ("large_lco", "small_lco"):
        orbit = attractor_samples(cfg.params, cfg.dt, start)
        return orbit[int(rng.integers(orbit.shape[0]))].copy()
    raise InputError(f"PanelFlutterPullUpEnv: start must be one of large_lco, small_lco, random, paper; got {start!r}")


def shadow_direction(n: int) -> np.ndarray:
    """Initial unit direction of the shadow trajectory (deterministic)."""
    return np.full(2 * n, 1.0 / np.sqrt(2 * n))


def config_vector(cfg: EnvConfig, limit_steps: int) -> np.ndarray:
    """The ``cfg`` vector of the kernel (order: ``layout.ENV_CFG``)."""
    sub = cfg.substeps
    rec_every = max(1, int(round(RECORD_SPACING / cfg.dt)))
    values = {
        "dt": cfg.dt,
        "substeps": sub,
        "eps": EPS_SHADOW,
        "clip": OBS_CLIP,
        "rec_every": rec_every,
        "n_min": cfg.n_min,
        "n_max": cfg.n_max,
        "rate": cfg.rate_per_tau,
        "ag": cfg.params.ag_over_v0sq,
        "control_interval": cfg.control_interval,
        "chaos_alpha": cfg.chaos_alpha,
        "required_turn": cfg.required_turn,
        "w_deflection": cfg.w_deflection,
        "w_chaos": cfg.w_chaos,
        "w_effort": cfg.w_effort,
        "w_turn": cfg.w_turn,
        "w_termination": cfg.w_termination,
        "structural_limit": cfg.structural_limit,
        "maneuver_steps": cfg.maneuver_steps,
        "episode_steps": cfg.episode_steps,
        "limit_steps": limit_steps,
    }
    return np.array([float(values[name]) for name in ENV_CFG])


def lane_shared_mask(n: int) -> np.ndarray:
    """Entries of the packed coefficients that every lane of ``env_step_lanes`` shares
    (``kappa``, ``cubic``, ``s2``, the sensor): all but G, p, d, v, delta, gamma, lam."""
    mask = np.zeros(kernels.coef_size(n), dtype=bool)
    mask[n * n + CUBIC_OFF * n : n * n + (SENSOR_OFF + 1) * n] = True  # cubic, s2, sensor
    mask[-1] = True  # kappa
    return mask


def check_parallel(parallel: Any, who: str) -> None:
    """``parallel`` must be True, False or "auto" (ValueError naming the value otherwise)."""
    if not (isinstance(parallel, bool) or (isinstance(parallel, str) and parallel == "auto")):
        raise InputError(f"{who}: parallel must be True, False or 'auto', got {parallel!r}")


def episode_limit(cfg: EnvConfig, max_episode_steps: Any, who: str) -> int:
    """The step limit of an episode: ``max_episode_steps`` (an int in [1, episode length])
    or, for None, the episode length ``(maneuver_window + coast_window) / control_interval``.
    A larger value raises ``ValueError`` (the episode ends with its windows)."""
    if max_episode_steps is None:
        return cfg.episode_steps
    steps = integer(f"{who}: max_episode_steps", max_episode_steps, minimum=1, allowed="an int >= 1 or None")
    if steps > cfg.episode_steps:
        raise InputError(
            f"{who}: max_episode_steps={steps} is beyond the episode's "
            f"{cfg.episode_steps} steps ((maneuver_window + coast_window) / control_interval = "
            f"({cfg.maneuver_window:g} + {cfg.coast_window:g}) / {cfg.control_interval:g}); "
            f"lengthen coast_window for longer episodes"
        )
    return steps


class BatchCore:
    """B panels with their episode bookkeeping, stepped by one kernel call.

    ``parallel`` chooses the kernel when there is more than one block of 16 panels:
    ``False`` the serial ``env_step``, ``True`` ``env_step_parallel`` (numba threads over
    the blocks), ``"auto"`` (default) whichever of the two has been faster in this run
    (:class:`~flutter_gym.envs.kernel_chooser.FastestKernelChooser`): threads pay on idle cores and lose on
    a loaded machine. All three give the same numbers bit for bit.

    Arrays are preallocated and updated in place by the kernel: ``x`` (B, 2N), ``nload``,
    ``book`` (k, impulse, chaos, previous command), ``obs`` (B, K + 4) float32 and
    ``stats`` (B, 18) (columns ``ENV_STATS``: reductions, reward and its terms, flags).
    """

    def __init__(
        self,
        cfg: EnvConfig,
        num: int,
        max_episode_steps: int | None = None,
        parallel: bool | str = "auto",
        per_lane: bool = False,
    ) -> None:
        check_parallel(parallel, "BatchCore")
        self.parallel = parallel
        self.cfg = cfg
        self.num = num
        n = cfg.params.n_modes
        self.nx = 2 * n
        self.coef = kernels.pack(coefficients(cfg.params))
        self.M = np.ascontiguousarray(observation_map(cfg))
        self.k_state = self.M.shape[0]
        self.obs_dim = self.k_state + N_EXTRA
        self.limit = episode_limit(cfg, max_episode_steps, "BatchCore")
        self.cfgv = config_vector(cfg, self.limit)
        self.rec_every = min(int(self.cfgv[CFG_REC_EVERY]), cfg.substeps)  # at least one record per step
        self.cfgv[CFG_REC_EVERY] = self.rec_every
        self.n_rec = cfg.substeps // self.rec_every
        b = num
        self.x = np.zeros((b, self.nx))
        self._shadow = shadow_direction(n)
        self._obs_tail = np.array((cfg.action_of(1.0), 0.0, 1.0, 1.0))
        self.y = np.tile(self._shadow, (b, 1))
        self.nload = np.ones(b)
        self.act = np.zeros(b)
        self.book = np.zeros((b, len(ENV_BOOK)))
        self.obs = np.zeros((b, self.obs_dim), dtype=np.float32)
        self.stats = np.zeros((b, len(ENV_STATS)))
        self.wrec = np.zeros((b, self.n_rec, 2))
        self.per_lane = bool(per_lane)
        if self.per_lane:
            # one coefficient row per lane (set_lane_coefficients); env_step_lanes
            self.coefs = np.tile(self.coef, (b, 1))
            self._shared_mask = lane_shared_mask(n)
        self._bind()

    def _bind(self) -> None:
        """The kernel module, the step function and its argument tuple (not pickled)."""
        self.mod = env_kernels(self.cfg.params.n_modes)
        serial, threaded = self.mod.env_step, self.mod.env_step_parallel
        coef = self.coef
        if self.per_lane:
            serial, threaded = self.mod.env_step_lanes, self.mod.env_step_lanes_parallel
            coef = self.coefs
        self.fn = serial
        if self.num > ENV_BLOCK and numba.get_num_threads() > 1:
            if self.parallel == "auto":
                self.fn = FastestKernelChooser(serial, threaded)
            elif self.parallel:
                self.fn = threaded
        self.args = (
            coef,
            self.cfgv,
            self.x,
            self.y,
            self.nload,
            self.act,
            self.book,
            self.M,
            self.obs,
            self.stats,
            self.wrec,
        )

    def set_lane_coefficients(self, i: int, packed: np.ndarray) -> None:
        """Give lane i its own packed coefficients (a ``per_lane`` core only); lanes may
        differ in the flight condition, not in the panel (ValueError otherwise)."""
        if not self.per_lane:
            raise InputError(
                "BatchCore.set_lane_coefficients: this core shares one set of coefficients "
                "(construct it with per_lane=True)"
            )
        m = self._shared_mask
        if packed.shape != self.coef.shape or not np.array_equal(packed[m], self.coef[m]):
            raise InputError(
                "BatchCore.set_lane_coefficients: a lane's coefficients must have the core's "
                f"shape {self.coef.shape} and its kappa, sensor (alpha, nu, n_modes, sensor_z); "
                "flight-condition entries (lam, rx, pressure, mach, mu_over_mach) may differ"
            )
        self.coefs[i] = packed

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for name in ("mod", "fn", "args"):
            state.pop(name, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind()

    def lane_state(self, i: int) -> dict[str, Any]:
        """Copies of lane i's panel state, shadow direction, n, bookkeeping and observation."""
        return {
            "x": self.x[i].copy(),
            "y": self.y[i].copy(),
            "nload": float(self.nload[i]),
            "book": self.book[i].copy(),
            "obs": self.obs[i].copy(),
        }

    def set_lane_state(
        self, i: int, x: np.ndarray, y: np.ndarray, nload: float, book: np.ndarray, obs: np.ndarray
    ) -> None:
        """Put lane i in a state taken by :meth:`lane_state` (shapes checked)."""
        shapes = {
            "x": (np.shape(x), (self.nx,)),
            "y": (np.shape(y), (self.nx,)),
            "book": (np.shape(book), self.book.shape[1:]),
            "obs": (np.shape(obs), (self.obs_dim,)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise InputError(f"set_state: snapshot {name} has shape {got}, this env needs {want}")
        self.x[i] = x
        self.y[i] = y
        self.nload[i] = nload
        self.book[i] = book
        self.obs[i] = obs

    def reset_lane(self, i: int, x0: np.ndarray) -> None:
        """Put lane i at the start of an episode from state x0 and fill its observation."""
        self.x[i] = x0
        self.y[i] = self._shadow
        self.nload[i] = 1.0
        self.book[i] = (0.0, 0.0, 0.0, 1.0)
        k = self.k_state
        self.obs[i, :k] = np.minimum(np.maximum(self.M @ x0, -OBS_CLIP), OBS_CLIP)  # np.clip, cheaper
        self.obs[i, k:] = self._obs_tail

    def step(self, action: np.ndarray) -> None:
        """Advance every lane one control interval with actions (B,) already in [-1, 1]."""
        np.copyto(self.act, action)
        self.fn(*self.args)
