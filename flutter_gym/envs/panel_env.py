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
from ..validation import InputError
from .config import EnvConfig, apply_preset
from .core import RECORD_SPACING, BatchCore, episode_limit, observation_bounds, start_state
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
        raise InputError(f"PanelFlutterPullUpEnv: action must be a float array of shape (1,), got {action!r}") from None
    if arr.shape != (1,):
        raise InputError(f"PanelFlutterPullUpEnv: action must have shape (1,), got shape {arr.shape}: {action!r}")
    a = float(arr[0])
    if not math.isfinite(a):
        raise InputError(f"PanelFlutterPullUpEnv: action must be finite, got {action!r}")
    return -1.0 if a < -1.0 else (min(a, 1.0))


class PanelFlutterPullUpEnv(gym.Env):
    """A supersonic panel fluttering on an airplane that must fly a pull-up.

    ## Description
    Sipcic & Morino (1991), Eq. 20 (equations: ``docs/model.md``): a simply supported 2-D
    panel in supersonic flow (6 Galerkin modes, piston theory, von Karman tension) whose
    airplane flies a pull-up of load factor ``n(tau)``. At the default flight condition
    (``lam = 150, Rx = -3 pi^2, P = 0``) level flight has two coexisting limit cycles: a
    large snap-through cycle (max ``|w/h|`` = 0.641 at ``z/a = 0.75``) and a small one
    (0.365). The episode starts on the large cycle at a random phase. Within the maneuver
    window (20 tau) the agent must deliver the turn ``J = int (n - 1) dtau >= J_req = 10``;
    then it flies level for the coast window (10 tau). Whether the pull-up leaves the panel
    on the small cycle depends on the phase of the oscillation when the load changes.
    One control step is ``0.1 tau`` (100 RK4 steps of ``dt = 1e-3``).

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: ``n_cmd = n_min + (a + 1)/2 (n_max - n_min)`` (default
    ``[1, 6]``), followed at the g-onset limit ``onset_rate_limit`` (15 g/s, 0.365 per tau):
    ``n(tau)`` is piecewise linear and enters Eq. 20 at every RK4 stage. In the coast window
    the command is ``n = 1`` whatever the action. Out-of-box actions are clipped; NaN/inf or
    a shape other than ``(1,)`` raise ``ValueError``.

    ## Observation Space
    ``Box(float32)`` of ``2N + 4`` components (16 for 6 modes), clipped to finite bounds.
    ``observation="full"`` (default):

    | index | component | scaling |
    |---|---|---|
    | ``0..N-1`` | modal amplitudes ``a_r`` | ``a_r r^2 / 0.5`` |
    | ``N..2N-1`` | modal rates ``a_r'`` | ``a_r' r^2 / 10`` |
    | ``2N`` | load factor ``n`` | ``2 (n - n_min)/(n_max - n_min) - 1`` |
    | ``2N+1`` | turn progress ``J/J_req`` | as is |
    | ``2N+2`` | maneuver window left | fraction of the window |
    | ``2N+3`` | episode left | fraction of the episode |

    ``observation="sensors"``: the first ``2N`` components are ``w/h`` and ``(w/h)'/10`` at
    ``sensor_points`` (default ``z/a = 0.25, 0.5, 0.75``) instead of the modal state.

    ## Rewards
    Per control step, ``deflection + chaos + effort + turn + termination``
    (:func:`flutter_gym.envs.rewards.reward_terms`; the terms are in ``info["reward_terms"]``
    and sum to the reward):

    - ``deflection = -w_deflection * mean over the step of (w/h)^2`` (a fatigue proxy; ``w/h``
      at the sensor ``z/a = 0.75``);
    - ``chaos = -w_chaos * max(lambda_hat, 0)``, ``lambda_hat`` the online finite-time largest
      Lyapunov exponent (a shadow trajectory at distance ``1e-8``, renormalised every step,
      its growth rate averaged with ``alpha = min(1, control_interval/chaos_window)``);
    - ``effort = -w_effort * ((n_cmd,k - n_cmd,k-1)/(n_max - n_min))^2``;
    - ``turn = -w_turn * max(1 - J/J_req, 0)``, once, at the end of the maneuver window (or
      on termination inside it);
    - ``termination = -w_termination`` when the episode terminates.

    Defaults: ``w_deflection = 1, w_chaos = 0.1, w_effort = 0.1, w_turn = 50,
    w_termination = 100``.

    ## Starting State
    ``start="large_lco"`` (default): on the large limit cycle at a phase drawn uniformly from
    ``np_random`` (one exact period, computed per ``params``). ``"small_lco"``: the same on
    the attractor reached from ``a_1' = 0.05``. ``"random"``: ``a_r ~ U(-0.5, 0.5)/r^2``,
    ``a_r' ~ U(-10, 10)/r^2``. ``"paper"``: ``a_1' = 1``, the rest 0.
    ``reset(options={"start": ...})`` or ``{"x0": state}``. Every episode starts at ``n = 1``.

    ## Episode End
    Terminated when ``|w/h|`` at the sensor exceeds ``structural_limit`` (2.5) or the state
    diverges (then the reward is finite, the last finite state is returned, and
    ``info["reason"]`` is ``"structural_limit"`` or ``"diverged"``); truncated by the env
    itself after ``maneuver_window + coast_window`` (300 steps; ``"time_limit"``), or after
    ``max_episode_steps`` steps (the env's own argument: at most the episode length,
    ``ValueError`` beyond). ``gym.make(..., max_episode_steps=k)`` adds gymnasium's
    ``TimeLimit``, which ends episodes after ``k`` steps; a ``k`` beyond the episode changes
    nothing (gymnasium does not tell the env that limit).

    ## Arguments
    Each validated (``ValueError`` naming the value): ``params`` (a ``PanelParams``, or a
    dict of its fields replacing the default's, e.g. ``{"lam": 200}``), ``start``,
    ``maneuver_window`` (20 tau), ``coast_window`` (10 tau), ``control_interval`` (0.1 tau),
    ``dt`` (``1e-3``), ``n_min``/``n_max`` (1, 6), ``onset_rate_limit`` (15 g/s),
    ``tau_seconds`` (None: the assumed 2.4 mm aluminium panel, 0.0243 s per tau),
    ``required_turn`` (10), the five reward weights, ``chaos_window`` (5 tau),
    ``structural_limit`` (2.5), ``observation`` (``"full"`` | ``"sensors"``),
    ``sensor_points``, ``history`` (tau of deflection history drawn by ``render``),
    ``render_mode`` (None | ``"rgb_array"`` | ``"human"``), ``preset`` (a name of
    :data:`flutter_gym.envs.PRESETS`), ``max_episode_steps`` (None: the episode length).

    ## Vectorized environment
    ``gym.make_vec("PanelFlutterPullUp-v0", num_envs=K)``: the native vector env (NEXT_STEP
    autoreset), the K panels in one call of the same compiled kernel, lane ``i`` equal to a
    scalar env reset with ``seed + i`` bit for bit. ``flutter_gym.envs.make_sb3_vec_env``
    wraps the same batch as a Stable-Baselines3 ``VecEnv``. ``get_state()`` /
    ``set_state(s)``: a picklable snapshot of everything that defines the future, restored
    bit for bit; ``copy.deepcopy`` and ``pickle`` work.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    #: One coefficient row per lane (subclasses whose episodes change the flight condition).
    _per_lane = False
    #: The flight condition flown, copied into every step's ``info["context"]`` when set.
    _context: dict[str, float] | None = None

    def __init__(self, render_mode: str | None = None, max_episode_steps: int | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                f"PanelFlutterPullUpEnv: render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.cfg = cfg = parse_config(kwargs)
        self.render_mode = render_mode
        self.params = cfg.params
        limit = episode_limit(cfg, max_episode_steps, type(self).__name__)
        self._core = core = BatchCore(cfg, 1, limit, per_lane=self._per_lane)
        self.observation_space = spaces.Box(*_bounds(core), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._sensor = np.asarray(coefficients(cfg.params).sensor)
        self._bind_views()
        self._interval = cfg.control_interval
        self._started = False
        self._renderer: FrameRenderer | None = None
        self._hist = np.zeros((max(1, int(round(cfg.history / RECORD_SPACING))), 2))
        self._hist_len = 0
        self._human: tuple[Any, Any] | None = None  # (figure, image) of render_mode="human"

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
        hist = self._hist[self._hist.shape[0] - self._hist_len :].copy() if self.render_mode is not None else None
        context, extra = self._snapshot_extra()
        return EnvSnapshot(
            **self._core.lane_state(0),
            rng=rng_state(self.np_random),
            started=self._started,
            history=hist,
            context=context,
            extra=extra,
        )

    def set_state(self, state: EnvSnapshot) -> None:
        """Restore a snapshot taken by :meth:`get_state`."""
        if not isinstance(state, EnvSnapshot):
            raise InputError(f"PanelFlutterPullUpEnv.set_state: need an EnvSnapshot, got {type(state).__name__}")
        self._core.set_lane_state(0, state.x, state.y, state.nload, state.book, state.obs)
        self._np_random = restore_rng(state.rng, self._np_random)
        self._started = bool(state.started)
        self._hist_len = 0
        if state.history is not None and self.render_mode is not None:
            tail = np.asarray(state.history)[-self._hist.shape[0] :]
            self._hist[self._hist.shape[0] - tail.shape[0] :] = tail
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
                raise InputError(f"PanelFlutterPullUpEnv.reset: unknown option(s) {bad}; allowed: ['start', 'x0']")
            start = options.get("start")
            x0 = options.get("x0")
        if x0 is not None:
            given, x0 = x0, np.asarray(x0, dtype=np.float64)
            if x0.shape != (self._core.nx,) or not np.all(np.isfinite(x0)):
                raise InputError(
                    f"PanelFlutterPullUpEnv.reset: options['x0'] must be a finite array of shape "
                    f"({self._core.nx},), got {given!r}"
                )
        else:
            if start is not None and start not in ("large_lco", "small_lco", "random", "paper"):
                raise InputError(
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
        (w2, wmin, wmax, lyap, _imp, _wend, _done, reward, r0, r1, r2, r3, r4, term, trunc, code, progress, _ncmd) = (
            self._stats_row.tolist()
        )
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
            h[:] = rec[-h.shape[0] :]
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
        hist = self._hist[self._hist.shape[0] - self._hist_len :]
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
