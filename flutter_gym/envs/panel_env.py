"""``PanelFlutterPullUp-v0``: fly a pull-up without leaving a fluttering panel on its large
limit cycle (Sipcic & Morino 1991). The full docstring is on :class:`PanelFlutterPullUpEnv`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..params import coefficients
from .config import EnvConfig, apply_preset
from .core import RECORD_SPACING, BatchCore, episode_limit, observation_bounds, start_state
from .registration import requested_time_limit
from .rendering import FrameRenderer, frame_title
from .rewards import TERM_NAMES
from .snapshot import EnvSnapshot, restore_rng, rng_state

__all__ = ["PanelFlutterPullUpEnv", "check_action", "parse_config"]

_REASONS = ("", "diverged", "structural_limit", "time_limit")


def parse_config(kwargs: dict[str, Any]) -> EnvConfig:
    """An :class:`EnvConfig` from keyword arguments (``preset=name`` expanded first; unknown
    names raise ``TypeError``)."""
    kwargs = apply_preset(kwargs)
    known = set(EnvConfig.__dataclass_fields__)
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise TypeError(
            f"PanelFlutterPullUpEnv: unknown keyword argument(s) {unknown}; allowed: {sorted(known | {'preset'})}"
        )
    return EnvConfig(**kwargs)


def check_action(action: Any) -> float:
    """The scalar action in [-1, 1] (clipped); NaN/inf, non-numbers or a shape other than
    (1,) raise ``ValueError``."""
    try:
        arr = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"PanelFlutterPullUpEnv: action must be a float array of shape (1,), got {action!r}") from None
    if arr.shape != (1,):
        raise ValueError(f"PanelFlutterPullUpEnv: action must have shape (1,), got shape {arr.shape}: {action!r}")
    a = float(arr[0])
    if not math.isfinite(a):
        raise ValueError(f"PanelFlutterPullUpEnv: action must be finite, got {action!r}")
    return -1.0 if a < -1.0 else (min(a, 1.0))


class PanelFlutterPullUpEnv(gym.Env):
    """A supersonic panel fluttering on an airplane that must fly a pull-up.

    ## Description
    The model is Sipcic & Morino (1991), Eq. 20 (``docs/model.md``): a simply
    supported 2-D panel in supersonic flow (6 Galerkin modes, quasi-steady piston theory,
    von Karman tension), whose airplane flies a pull-up of load factor ``n(tau)``; the
    maneuver enters through ``Omega = (n - 1) a g/v0^2`` and ``Omega'``. At the default
    flight condition (``lam = 150, Rx = -3 pi^2, P = 0``) the level-flight panel has two
    coexisting limit cycles: a large three-orbit snap-through cycle (max ``|w/h|`` = 0.641 at
    ``z/a = 0.75``, where the paper's initial state ends) and a small simple-harmonic one
    (0.365). The episode starts on the large cycle at a random phase. The agent commands the
    load factor: within the maneuver window it must deliver a required turn, the impulse
    ``J = int (n - 1) dtau`` (flight-path change ``(g/v0) int (n - 1) dt``); then it flies
    level for the coast window (the command is ``n = 1`` there, the action is ignored).
    Whether the pull-up leaves the panel on the small cycle depends on the phase of the
    oscillation when the load changes, which a closed-loop policy observes and an open-loop
    pull-up does not (the study behind the defaults: ``scripts/study_env_defaults.py``, its
    tables in ``flutter_gym/envs/README.md``).

    Time scale: ``t = tau sqrt(rho_m h a^4 / D)``. For the assumed aluminium panel
    (E = 70 GPa, rho_m = 2700 kg/m^3, a = 0.3 m, h = 0.008 a = 2.4 mm, nu = 0.3; with the
    paper's ``a g/v0^2 = 1.45e-5`` this is v0 = 450 m/s, M = 1.3 near sea level) one tau is
    0.0243 s (``tau_seconds``), so the default 30-tau episode is 0.73 s of flight.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the commanded load factor
    ``n_cmd = n_min + (a + 1)/2 (n_max - n_min)`` (default ``[1, 6]``). The airplane follows
    it at the g-onset limit ``|dn/dt| <= onset_rate_limit`` (g/s; default 15 g/s, i.e.
    0.365 per tau), exactly (piecewise-linear ``n(tau)``, evaluated at every RK4 stage).
    Out-of-box actions are clipped; NaN/inf or a shape other than ``(1,)`` raise ``ValueError``.

    ## Observation Space
    ``Box(float32)``, every component scaled to O(1) (clipped to the bounds):

    | index | component (``observation="full"``) | scaling | bounds |
    |---|---|---|---|
    | 0..N-1 | modal amplitudes ``a_r = u_r/h`` | ``a_r r^2 / 0.5`` | +-10 |
    | N..2N-1 | modal rates ``a_r'`` | ``a_r' r^2 / 10`` | +-10 |
    | 2N | load factor ``n`` | ``2 (n - n_min)/(n_max - n_min) - 1`` | [-1, 1] |
    | 2N+1 | turn progress ``J/J_req`` | as is | [-1, 2] |
    | 2N+2 | maneuver window left | fraction of the window | [0, 1] |
    | 2N+3 | episode left | fraction of the episode | [0, 1] |

    With ``observation="sensors"`` (partial observation) the first 2N components are
    replaced by ``w/h`` at the ``sensor_points`` (default z/a = 0.25, 0.5, 0.75; as is) and
    ``(w/h)'/10`` there. On the large limit cycle the full-state components stay within
    +-2.7 (max of ``a_2 r^2/0.5``).

    ## Rewards
    ``reward = deflection + chaos + effort + turn + termination`` with
    ``deflection = -w_deflection mean((w/h)^2)`` over the step's RK4 steps (fatigue proxy),
    ``chaos = -w_chaos max(lambda_hat, 0)``, lambda_hat the online finite-time largest
    Lyapunov exponent (1/tau; a shadow trajectory at distance 1e-8 integrated by the same
    RK4 step and renormalised every control interval, averaged exponentially over
    ``chaos_window`` = 5 tau; its range on limit cycles and in chaos: ``flutter_gym/envs/README.md``),
    ``effort = -w_effort ((n_cmd - n_cmd_prev)/(n_max - n_min))^2`` (n_cmd the command of
    the step, 1 before the first), ``turn = -w_turn max(1 - J/J_req, 0)`` once, at the end of the maneuver window (or on
    termination inside it), ``termination = -w_termination`` on termination. Defaults:
    ``w_deflection = 1, w_chaos = 0.1, w_effort = 0.1, w_turn = 50, w_termination = 100``,
    ``J_req = required_turn = 10`` (15 % of the 65.8 the window allows at the g-onset
    limit).
    ``info["reward_terms"]`` holds the five terms; they sum to the reward.

    ## Starting State
    ``start="large_lco"`` (default): a state on the large limit cycle at a phase drawn
    uniformly from ``self.np_random`` (one exact period of the cycle, precomputed per
    ``params``). ``"small_lco"``: the same on the attractor reached from ``a_1' = 0.05``
    (the small cycle at the default condition). ``"random"``: ``a_r ~ U(-0.5, 0.5)/r^2``,
    ``a_r' ~ U(-10, 10)/r^2``. ``"paper"``: ``a_1' = 1``, the rest 0. ``reset(options=...)``
    accepts ``{"start": ...}`` or ``{"x0": state}``. Level flight ``n = 1`` at the start.

    ## Episode End
    Terminated when ``|w/h|`` at the sensor exceeds ``structural_limit`` (default 2.5,
    well above what flown pull-ups reach; ``info["reason"] = "structural_limit"``) or the state diverges (non-finite or
    ``|w/h| > 1e6``; ``"diverged"``). A diverged step returns only finite numbers: reward
    ``-w_termination`` + effort + turn + chaos (the estimate before the step; the step's
    deflection counts 0), the last finite state and observation (clipped), ``w_min``/``w_max``
    clipped to +-1e6 and ``w_mean_square`` to 1e12. Truncated after ``maneuver_window + coast_window``
    (default 20 + 10 tau = 300 steps of 0.1 tau) by the env itself, whatever the windows
    (``info["reason"] = "time_limit"``); ``gym.make(..., max_episode_steps=k)`` ends it
    after k steps, and a k beyond the episode raises ``ValueError``.

    ## Arguments
    ``gym.make("PanelFlutterPullUp-v0", **kwargs)``, all validated (``ValueError`` naming
    the value): ``params`` (PanelParams, default ``lam=150, rx=-3 pi^2``), ``start``,
    ``maneuver_window`` (20 tau), ``coast_window`` (10 tau), ``control_interval`` (0.1 tau),
    ``dt`` (1e-3, RK4), ``n_min``/``n_max`` (1, 6), ``onset_rate_limit`` (15 g/s),
    ``tau_seconds`` (None: the aluminium panel above), ``required_turn`` (10),
    ``w_deflection, w_chaos, w_effort, w_turn, w_termination``, ``chaos_window`` (5 tau),
    ``structural_limit`` (2.5), ``observation`` ("full" | "sensors"), ``sensor_points``,
    ``history`` (tau of deflection history drawn by ``render``), ``render_mode``
    (None | "rgb_array" | "human"). ``params`` may also be a dict of PanelParams fields
    replacing those of the default (``{"lam": 200, "rx": -39.48}``). Scenarios:
    :data:`flutter_gym.envs.PRESETS`, also by name: ``preset="chaotic"``.

    ## Snapshots
    ``get_state()`` returns an :class:`~flutter_gym.envs.snapshot.EnvSnapshot` (picklable,
    under 2 kB) of everything that defines the future: the panel state, the shadow
    trajectory of the chaos estimate, n, the step count, turn impulse, chaos average and
    previous command, the generator of the next starting state, and the render history.
    ``set_state(s)`` restores it; the env then continues bit for bit, across ``reset()``
    too. ``copy.deepcopy`` and ``pickle`` copy the whole env.

    ## Vectorized environment
    ``gym.make_vec("PanelFlutterPullUp-v0", num_envs=K)`` returns the native
    :class:`~flutter_gym.envs.PanelFlutterPullUpVectorEnv` (NEXT_STEP autoreset, own time
    limit): all K panels advance in one call of the same compiled kernel this env calls
    with a batch of one, so lane i equals a scalar env reset with ``seed + i``, bit for bit.
    :func:`~flutter_gym.envs.make_sb3_vec_env` wraps the same batch as an SB3 ``VecEnv``.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    #: One coefficient row per lane (subclasses whose episodes change the flight condition).
    _per_lane = False
    #: The flight condition flown, copied into every step's ``info["context"]`` when set.
    _context: dict[str, float] | None = None

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"PanelFlutterPullUpEnv: render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.cfg = cfg = parse_config(kwargs)
        self.render_mode = render_mode
        self.params = cfg.params
        self._core = core = BatchCore(cfg, 1, per_lane=self._per_lane)
        self.observation_space = spaces.Box(*_bounds(core), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._span = cfg.n_max - cfg.n_min
        self._sensor = np.asarray(coefficients(cfg.params).sensor)
        self._bind_views()
        self._interval = cfg.control_interval
        self._started = False
        self._renderer: FrameRenderer | None = None
        self._hist = np.zeros((max(1, int(round(cfg.history / RECORD_SPACING))), 2))
        self._hist_len = 0
        self._human: tuple[Any, Any] | None = None  # (figure, image) of render_mode="human"
        limit = requested_time_limit(PanelFlutterPullUpEnv)
        if limit is not None:
            episode_limit(cfg, limit, type(self).__name__)

    def _bind_views(self) -> None:
        """Views of lane 0 of the batch core and its step function (rebuilt on unpickling)."""
        core = self._core
        self._stats_row = core.stats[0]
        self._obs_row = core.obs[0]
        self._x_row = core.x[0]
        self._nload_row = core.nload[0:1]
        self._act = core.act
        self._book_row = core.book[0]
        self._args = core.args
        self._fn = core.fn  # B = 1: the serial kernel

    # ---- snapshots and pickling -----------------------------------------------------------
    def get_state(self) -> EnvSnapshot:
        """A snapshot of everything that defines the future (see :class:`EnvSnapshot`):
        ``set_state`` of it, here or in another env of the same configuration, continues
        bit for bit, the next ``reset`` included."""
        hist = self._hist[self._hist.shape[0] - self._hist_len:].copy() if self.render_mode is not None else None
        context, extra = self._snapshot_extra()
        return EnvSnapshot(**self._core.lane_state(0), rng=rng_state(self.np_random), started=self._started,
                           history=hist, context=context, extra=extra)

    def set_state(self, state: EnvSnapshot) -> None:
        """Restore a snapshot taken by :meth:`get_state`."""
        if not isinstance(state, EnvSnapshot):
            raise ValueError(f"PanelFlutterPullUpEnv.set_state: need an EnvSnapshot, got {type(state).__name__}")
        self._core.set_lane_state(0, state.x, state.y, state.nload, state.book, state.obs)
        self._np_random = restore_rng(state.rng, self._np_random)
        self._started = bool(state.started)
        self._hist_len = 0
        if state.history is not None and self.render_mode is not None:
            tail = np.asarray(state.history)[-self._hist.shape[0]:]
            self._hist[self._hist.shape[0] - tail.shape[0]:] = tail
            self._hist_len = tail.shape[0]
        self._restore_extra(state)

    def _snapshot_extra(self) -> tuple[Any, dict[str, Any]]:
        """``(context, extra)`` of a snapshot: the state a subclass adds (none here)."""
        return None, {}

    def _restore_extra(self, state: EnvSnapshot) -> None:
        """Restore what :meth:`_snapshot_extra` saved (nothing here)."""

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for name in ("_stats_row", "_obs_row", "_x_row", "_nload_row", "_act", "_book_row", "_args", "_fn"):
            state.pop(name, None)
        state["_renderer"] = None  # a matplotlib figure: rebuilt on the next render
        state["_human"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_views()

    # ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        cfg = self.cfg
        start = None
        x0 = None
        if options:
            bad = sorted(set(options) - {"start", "x0"})
            if bad:
                raise ValueError(f"PanelFlutterPullUpEnv.reset: unknown option(s) {bad}; allowed: ['start', 'x0']")
            start = options.get("start")
            x0 = options.get("x0")
        if x0 is not None:
            given, x0 = x0, np.asarray(x0, dtype=np.float64)
            if x0.shape != (self._core.nx,) or not np.all(np.isfinite(x0)):
                raise ValueError(
                    f"PanelFlutterPullUpEnv.reset: options['x0'] must be a finite array of shape "
                    f"({self._core.nx},), got {given!r}"
                )
        else:
            if start is not None and start not in ("large_lco", "small_lco", "random", "paper"):
                raise ValueError(
                    f"PanelFlutterPullUpEnv.reset: options['start'] must be one of large_lco, small_lco, "
                    f"random, paper; got {start!r}"
                )
            x0 = start_state(cfg, self.np_random, start)
        self._core.reset_lane(0, x0)
        self._started = True
        self._hist_len = 0
        info = self._reset_info(x0)
        if self.render_mode == "human":
            self.render()
        return self._observation(0), info

    def _observation(self, k: int) -> np.ndarray:
        """The observation after control step k of the episode (a fresh array)."""
        return self._obs_row.copy()

    def _reset_info(self, x0: np.ndarray) -> dict[str, Any]:
        """``info`` at the start of an episode from state x0."""
        w0 = float(self._sensor @ x0[: self.cfg.params.n_modes])
        return {
            "panel_state": x0.copy(),
            "load_factor": 1.0,
            "turn_progress": 0.0,
            "turn_impulse": 0.0,
            "reward_terms": dict.fromkeys(TERM_NAMES, 0.0),
            "w_min": w0,
            "w_max": w0,
            "w_mean_square": w0 * w0,
            "chaos": 0.0,
            "lyapunov_step": 0.0,
            "time": 0.0,
            "reason": "",
        }

    def step(self, action: Any):
        if not self._started:
            raise RuntimeError("PanelFlutterPullUpEnv: call reset() before step()")
        v = action.item() if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f" else None
        self._act[0] = v if (v is not None and -1.0 <= v <= 1.0) else check_action(action)
        self._fn(*self._args)
        (w2, wmin, wmax, lyap, _imp, _wend, _done, reward, r0, r1, r2, r3, r4,
         term, trunc, code, progress, _ncmd) = self._stats_row.tolist()
        terminated = term > 0.5
        truncated = trunc > 0.5
        k, impulse, chaos, _ = self._book_row.tolist()
        info = {
            "panel_state": self._x_row.copy(),
            "load_factor": self._nload_row.item(),
            "turn_progress": progress,
            "turn_impulse": impulse,
            "reward_terms": {"deflection": r0, "chaos": r1, "effort": r2, "turn": r3, "termination": r4},
            "w_min": wmin,
            "w_max": wmax,
            "w_mean_square": w2,
            "chaos": chaos,
            "lyapunov_step": lyap,
            "time": k * self._interval,
            "reason": _REASONS[int(code)],
        }
        if self._context is not None:
            info["context"] = self._context.copy()
        if terminated or truncated:
            self._started = False
        if self.render_mode is not None:
            self._record_history()
            if self.render_mode == "human":
                self.render()
        return self._observation(int(k)), reward, terminated, truncated, info

    # ---- rendering --------------------------------------------------------------------
    def _record_history(self) -> None:
        rec = self._core.wrec[0]
        h = self._hist
        m = rec.shape[0]
        if m >= h.shape[0]:
            h[:] = rec[-h.shape[0]:]
        else:
            h[:-m] = h[m:]
            h[-m:] = rec
        self._hist_len = min(h.shape[0], self._hist_len + m)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("PanelFlutterPullUpEnv.render() called without a render_mode")
            return None
        if self._renderer is None:
            self._renderer = FrameRenderer(self.params.n_modes, self.params.sensor_z, self.cfg.history)
        cfg = self.cfg
        title = frame_title(cfg.control_interval, cfg.required_turn, self._book_row, float(self._core.nload[0]))
        hist = self._hist[self._hist.shape[0] - self._hist_len:]
        frame = self._renderer.frame(self._core.x[0], hist, self._core.rec_every * cfg.dt, title)
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _show(self, frame: np.ndarray) -> None:
        import matplotlib.pyplot as plt

        if self._human is None:
            plt.ion()
            fig, ax = plt.subplots(figsize=(frame.shape[1] / 100, frame.shape[0] / 100))
            ax.axis("off")
            self._human = (fig, ax.imshow(frame))
        fig, im = self._human
        im.set_data(frame)
        fig.canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._human is not None:
            import matplotlib.pyplot as plt

            plt.close(self._human[0])
            self._human = None


def _bounds(core: BatchCore) -> tuple[np.ndarray, np.ndarray]:
    return observation_bounds(core.cfg, core.k_state)
