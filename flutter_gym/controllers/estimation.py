"""The panel's modal state from its noisy sensors: a least-squares fit through the model.

:class:`ModalWindowEstimator` keeps every episode's sensor observations and commands. To
estimate the state at step k it fits the state at the start of a short window (the last
``window`` control steps) so that the model -- the nominal flight condition, flown with the
commands actually given through the compiled rollout of :mod:`flutter_gym.kernels.planning`
-- reproduces the window's ``window + 1`` observations in the least-squares sense, with a
weak prior on the previous estimate carried forward (Gauss-Newton, Jacobian by forward
differences, all episodes and perturbations in one rollout). The estimate is the fitted
trajectory's end. Mode 4 has a node at every sensor point (z/a = 0.25, 0.5, 0.75); only the
dynamics over the window make it observable.

The first guess of an episode is the nearest state, in observation space, on the nominal
large limit cycle (the task starts on the large cycle).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numba
import numpy as np

from .. import kernels
from ..envs.core import POS_SCALE, RATE_SCALE, attractor_samples, observation_map
from ..kernels.planning import rollout_buffers
from ..params import coefficients
from ..validation import InputError, integer, positive

__all__ = ["ModalWindowEstimator"]


class ModalWindowEstimator:
    """Moving-window least-squares estimate of the modal state (module docstring).

    Args:
        cfg: the env's configuration (``observation="sensors"``); its ``params`` are the model.
        window: control steps of the fitted window.
        iterations: Gauss-Newton iterations per estimate (``first_iterations`` for the first).
        noise: the sensors' noise standard deviation (observation units), the residuals' scale.
        prior: standard deviation of the prior on the window's first state, in the units of
            the full observation (``a_r r^2 / 0.5``, ``a_r' r^2 / 10``).
        lam_factor: the model's ``lam`` is ``cfg.params.lam`` times this.
        restart: a fit whose cost per observation exceeds this restarts from nearby states
            of the cycles and from perturbed priors (the best fit is kept).
    """

    def __init__(
        self,
        cfg: Any,
        window: int = 10,
        iterations: int = 3,
        first_iterations: int = 8,
        noise: float = 0.01,
        prior: float = 0.3,
        lam_factor: float = 1.0,
        restart: float = 3.0,
    ) -> None:
        if cfg.observation != "sensors":
            raise InputError(f"ModalWindowEstimator: needs observation='sensors', got {cfg.observation!r}")
        self.cfg = cfg
        self.window = integer("ModalWindowEstimator: window", window, minimum=1)
        self.iterations = integer("ModalWindowEstimator: iterations", iterations, minimum=1)
        self.first_iterations = integer("ModalWindowEstimator: first_iterations", first_iterations, minimum=1)
        self.noise = positive("ModalWindowEstimator: noise", noise)
        self.prior = positive("ModalWindowEstimator: prior", prior)
        self.restart = positive("ModalWindowEstimator: restart", restart)
        self.lam_factor0 = positive("ModalWindowEstimator: lam_factor", lam_factor)
        self.coef = self._pack(self.lam_factor0)
        self.mod = kernels.kernels_for(cfg.params.n_modes)
        self.M = np.ascontiguousarray(observation_map(cfg))
        self.k_state = self.M.shape[0]
        n = cfg.params.n_modes
        self.nx = 2 * n
        r2 = np.arange(1, n + 1, dtype=float) ** 2
        self.scale = np.concatenate((POS_SCALE / r2, RATE_SCALE / r2))  # full-observation unit per component
        cycle = attractor_samples(cfg.params, cfg.dt, "large_lco")
        self.cycle = cycle
        self.cycle_obs = cycle @ self.M.T
        self.library = np.concatenate((cycle, attractor_samples(cfg.params, cfg.dt, "small_lco")))
        self.library_obs = self.library @ self.M.T
        self.dt = cfg.dt
        self.sub = cfg.substeps
        self.b = 0

    def _pack(self, factor: float) -> np.ndarray:
        """Packed coefficients of the model with ``lam`` times ``factor``."""
        return kernels.pack(coefficients(dataclasses.replace(self.cfg.params, lam=self.cfg.params.lam * factor)))

    def set_lam_factors(self, factors: np.ndarray) -> None:
        """Give each episode's model its own ``lam`` factor (B,)."""
        self.lam_factor = np.asarray(factors, dtype=float).copy()
        self.coefs = np.stack([self._pack(float(f)) for f in self.lam_factor])

    def reset(self, b: int) -> None:
        """Start b episodes."""
        steps = self.cfg.episode_steps + 1
        self.b = b
        self.lam_factor = np.full(b, self.lam_factor0)
        self.coefs = np.tile(self.coef, (b, 1))
        self.y = np.zeros((b, steps, self.k_state))
        self.n = np.ones((b, steps))
        self.c = np.ones((b, steps))
        self.xhat = np.full((b, steps, self.nx), np.nan)
        self.k = -1
        self.fitted = -1  # last step a fit covered
        self._id: tuple[np.ndarray, np.ndarray] | None = None  # (state at step 0, lam factor) of identify

    def ready(self, k: int) -> bool:
        """Whether a whole window has been observed by step k."""
        return k >= self.window

    def observe(self, obs: np.ndarray, k: int) -> None:
        """Record the observations (B, d) of step k (before the command of step k)."""
        cfg = self.cfg
        ks = self.k_state
        o = np.asarray(obs, dtype=float)
        self.y[:, k] = o[:, :ks]
        self.n[:, k] = cfg.load_factor_of(o[:, ks])
        self.k = k
        if k == 0:
            d = ((self.y[:, 0, None, :] - self.cycle_obs[None]) ** 2).sum(-1)
            self.xhat[:, 0] = self.cycle[d.argmin(1)]
            self.fitted = 0

    def command(self, cmd: np.ndarray) -> None:
        """Record the load factors commanded at the current step."""
        self.c[:, self.k] = cmd

    def _roll(
        self, x0: np.ndarray, k0: int, steps: int, lanes: np.ndarray, coefs: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Observations (L, steps + 1, K) and states (L, steps + 1, NX) flown from x0 (L, NX)
        at step k0 with lane ``lanes``' recorded commands (and models, unless ``coefs``)."""
        m = x0.shape[0]
        maug = np.ascontiguousarray(np.vstack((self.M, np.eye(self.nx))))
        x = np.ascontiguousarray(x0, dtype=float).copy()
        n = self.n[lanes, k0].copy()
        cmds = np.ascontiguousarray(self.c[lanes, k0 : k0 + steps])
        wmax, nend, imp, out = rollout_buffers(m, steps, maug.shape[0], loads=False)
        fn = self.mod.plan_rollout_parallel if numba.get_num_threads() > 1 else self.mod.plan_rollout
        fn(
            np.ascontiguousarray(self.coefs[lanes] if coefs is None else coefs),
            self.dt,
            self.sub,
            self.cfg.rate_per_tau,
            self.cfg.params.ag_over_v0sq,
            x,
            n,
            cmds,
            1,
            wmax,
            nend,
            imp,
            out,
            maug,
        )
        k = self.k_state
        obs = np.concatenate(((x0 @ self.M.T)[:, None], out[:, :, :k]), axis=1)
        states = np.concatenate((x0[:, None], out[:, :, k:]), axis=1)
        return obs, states

    def _fit(
        self, x0: np.ndarray, prior: np.ndarray, yk: np.ndarray, k0: int, w: int, lanes: np.ndarray, iters: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Levenberg-Marquardt from window start states x0 (L, NX) of lanes ``lanes``: the
        fitted states and their costs."""
        m, nx = x0.shape
        eps = 1e-6 * self.scale
        wp = 1.0 / (self.prior * self.scale) ** 2
        rep = np.repeat(lanes, nx + 1)
        mu = np.full(m, 1e-3)
        cost = self._cost(x0, prior, yk, k0, w, lanes, wp)
        for _ in range(iters):
            trial = np.repeat(x0, nx + 1, axis=0).reshape(m, nx + 1, nx)
            trial[:, 1:] += np.diag(eps)[None]
            obs, _ = self._roll(trial.reshape(-1, nx), k0, w, rep)
            obs = obs.reshape(m, nx + 1, -1)
            base = obs[:, 0]
            jw = (obs[:, 1:] - base[:, None]) / (eps[None, :, None] * self.noise)  # (L, NX, Y)
            res = (yk - base) / self.noise
            jtj = np.einsum("biy,bjy->bij", jw, jw) + np.diag(wp)[None]
            rhs = np.einsum("biy,by->bi", jw, res) - wp * (x0 - prior)
            diag = np.einsum("bii->bi", jtj)
            lhs = jtj + (mu[:, None] * diag)[:, :, None] * np.eye(nx)[None]
            dx = np.linalg.solve(lhs, rhs[..., None])[..., 0]
            dx = np.where(np.all(np.isfinite(dx), axis=1, keepdims=True), dx, 0.0)
            new = self._cost(x0 + dx, prior, yk, k0, w, lanes, wp)
            better = new < cost  # keep a step that lowers the cost
            x0 = np.where(better[:, None], x0 + dx, x0)
            cost = np.where(better, new, cost)
            mu = np.where(better, mu * 0.1, mu * 10.0)
        return x0, cost

    def identify(self) -> np.ndarray:
        """Fit each episode's ``lam`` factor with its state at step 0 to every observation so
        far (Levenberg-Marquardt over 2N + 1 unknowns); the models take the fitted factors.
        A fit whose cost per observation exceeds ``restart`` restarts from the cycle states
        nearest the first observation with the nominal ``lam`` (the best fit is kept).
        Returns the factors (B,)."""
        k = self.k
        b, nx = self.b, self.nx
        lanes = np.arange(b)
        if self._id is None:
            self._id = (self.xhat[:, 0].copy(), self.lam_factor.copy())
        x0, f = self._id
        yk = self.y[:, : k + 1].reshape(b, -1)
        x0, f, cost = self._fit_lam(x0, f, yk, k, lanes)
        bad = np.flatnonzero(cost > self.restart * yk.shape[1])
        if bad.size:
            starts = self._nearest(self.y[bad, 0], 6)  # (nb, S, NX)
            ns = starts.shape[1]
            xs, fs, cs = self._fit_lam(
                starts.reshape(-1, nx),
                np.full(bad.size * ns, self.lam_factor0),
                np.repeat(yk[bad], ns, axis=0),
                k,
                np.repeat(lanes[bad], ns),
            )
            cs = cs.reshape(bad.size, ns)
            pick = cs.argmin(axis=1)
            best = cs[np.arange(bad.size), pick]
            better = best < cost[bad]
            x0[bad[better]] = xs.reshape(bad.size, ns, nx)[np.arange(bad.size), pick][better]
            f[bad[better]] = fs.reshape(bad.size, ns)[np.arange(bad.size), pick][better]
            cost[bad[better]] = best[better]
        self._id = (x0, f)
        self.set_lam_factors(f)
        _, st = self._roll(x0, 0, k, lanes)
        self.xhat[:, : k + 1] = st
        self.fitted = k
        self.cost = cost / yk.shape[1]
        return f.copy()

    def _fit_lam(
        self, x0: np.ndarray, f: np.ndarray, yk: np.ndarray, k: int, lanes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Levenberg-Marquardt over the states at step 0 (L, NX) and lam factors (L,) of lanes
        ``lanes`` against their observations ``yk`` of steps 0..k: states, factors, costs."""
        m, nx = x0.shape
        x0, f = x0.copy(), np.asarray(f, dtype=float).copy()
        eps = np.concatenate((1e-6 * self.scale, [1e-6]))
        mu = np.full(m, 1e-3)

        def cost_of(x: np.ndarray, fac: np.ndarray) -> np.ndarray:
            obs, _ = self._roll(x, 0, k, lanes, np.stack([self._pack(float(v)) for v in fac]))
            r = (yk - obs.reshape(yk.shape)) / self.noise
            c = (r * r).sum(axis=1)
            return np.where(np.isfinite(c), c, np.inf)

        cost = cost_of(x0, f)
        for _ in range(self.first_iterations):
            th = np.concatenate((x0, f[:, None]), axis=1)
            cube = np.repeat(th, nx + 2, axis=0).reshape(m, nx + 2, nx + 1)
            cube[:, 1:] += np.diag(eps)[None]
            trial = cube.reshape(-1, nx + 1)
            coefs = np.stack([self._pack(float(v)) for v in trial[:, nx]])
            obs, _ = self._roll(trial[:, :nx], 0, k, np.repeat(lanes, nx + 2), coefs)
            obs = obs.reshape(m, nx + 2, -1)
            base = obs[:, 0]
            jw = (obs[:, 1:] - base[:, None]) / (eps[None, :, None] * self.noise)
            res = (yk - base) / self.noise
            jtj = np.einsum("biy,bjy->bij", jw, jw)
            rhs = np.einsum("biy,by->bi", jw, res)
            diag = np.einsum("bii->bi", jtj) + 1e-12
            d = np.linalg.solve(jtj + (mu[:, None] * diag)[:, :, None] * np.eye(nx + 1)[None], rhs[..., None])[..., 0]
            d = np.where(np.all(np.isfinite(d), axis=1, keepdims=True), d, 0.0)
            fn = np.clip(f + d[:, nx], 0.8, 1.2)
            new = cost_of(x0 + d[:, :nx], fn)
            better = new < cost
            x0 = np.where(better[:, None], x0 + d[:, :nx], x0)
            f = np.where(better, fn, f)
            cost = np.where(better, new, cost)
            mu = np.where(better, mu * 0.1, mu * 10.0)
        return x0, f, cost

    def _nearest(self, y0: np.ndarray, count: int) -> np.ndarray:
        """The ``count`` cycle states (L, count, NX) nearest, in observation space, to each
        observation of y0 (L, K)."""
        d = ((y0[:, None, :] - self.library_obs[None]) ** 2).sum(-1)
        return self.library[np.argsort(d, axis=1)[:, :count]]

    def _starts(self, prior: np.ndarray, y0: np.ndarray) -> np.ndarray:
        """Restart states (L, S, NX): the nearest cycle samples to the window's first
        observation y0 (L, K), and the prior perturbed."""
        near = self._nearest(y0, 4)
        rng = np.random.default_rng(0)
        pert = prior[:, None] + rng.standard_normal((prior.shape[0], 4, self.nx)) * self.scale * 0.3
        return np.concatenate((near, pert), axis=1)

    def _cost(
        self, x0: np.ndarray, prior: np.ndarray, yk: np.ndarray, k0: int, w: int, lanes: np.ndarray, wp: np.ndarray
    ) -> np.ndarray:
        """Weighted least-squares cost of window start states x0 (B, NX)."""
        obs, _ = self._roll(x0, k0, w, lanes)
        r = (yk - obs.reshape(yk.shape)) / self.noise
        c = (r * r).sum(axis=1) + (wp * (x0 - prior) ** 2).sum(axis=1)
        return np.where(np.isfinite(c), c, np.inf)

    def estimate(self) -> np.ndarray:
        """The state (B, NX) at the last observed step."""
        k = self.k
        if k <= 0:
            return self.xhat[:, 0].copy()
        b, nx = self.b, self.nx
        w = min(self.window, k)
        k0 = k - w
        lanes = np.arange(b)
        if self.fitted < k0:  # carry the last fit forward to the window's start
            _, st = self._roll(self.xhat[:, self.fitted], self.fitted, k0 - self.fitted, lanes)
            self.xhat[:, self.fitted : k0 + 1] = st
        prior = self.xhat[:, k0].copy()
        x0 = prior.copy()
        yk = self.y[:, k0 : k + 1].reshape(b, -1)
        iters = self.first_iterations if self.fitted == 0 else self.iterations
        x0, cost = self._fit(x0, prior, yk, k0, w, lanes, iters)
        bad = np.flatnonzero(cost > self.restart * yk.shape[1])
        if bad.size:  # a poor fit: restart from nearby cycle states and perturbed priors
            starts = self._starts(prior[bad], yk[bad, : self.k_state])  # (nb, S, NX)
            ns = starts.shape[1]
            xs, cs = self._fit(
                starts.reshape(-1, nx),
                starts.reshape(-1, nx),
                np.repeat(yk[bad], ns, axis=0),
                k0,
                w,
                np.repeat(lanes[bad], ns),
                self.first_iterations,
            )
            cs = cs.reshape(bad.size, ns)
            pick = cs.argmin(axis=1)
            better = cs[np.arange(bad.size), pick] < cost[bad]
            x0[bad[better]] = xs.reshape(bad.size, ns, nx)[np.arange(bad.size), pick][better]
            cost[bad[better]] = cs[np.arange(bad.size), pick][better]
        self.cost = cost / yk.shape[1]
        _, st = self._roll(x0, k0, w, lanes)
        self.xhat[:, k0 : k + 1] = st
        self.fitted = k
        return self.xhat[:, k].copy()
