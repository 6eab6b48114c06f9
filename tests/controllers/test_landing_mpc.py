"""The landing references: the planning kernel against the env's kernel, the sensor
estimator's error, the lam fit, the MPC's landings and its labels."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.controllers.estimation import ModalWindowEstimator
from flutter_gym.controllers.landing_mpc import (
    LandingMPC,
    MPCSettings,
    _ramp_path,
    adaptive_mpc,
    oracle_mpc,
    robust_mpc,
    sensor_mpc,
)
from flutter_gym.envs.config import EnvConfig
from flutter_gym.envs.core import POS_SCALE, RATE_SCALE, BatchCore, start_state
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_references import ConstantController, fly_controllers, fly_landing, summary_row
from flutter_gym.kernels.planning import rollout_buffers
from flutter_gym.params import coefficients


def _rollout(coefs, cfg, x, n, cmds, per=1, loads=True, M=None, parallel=False):
    mod = kernels.kernels_for(cfg.params.n_modes)
    M = np.zeros((0, x.shape[1])) if M is None else M
    bufs = rollout_buffers(x.shape[0], cmds.shape[1], M.shape[0], loads=loads)
    fn = mod.plan_rollout_parallel if parallel else mod.plan_rollout
    fn(coefs, cfg.dt, cfg.substeps, cfg.rate_per_tau, cfg.params.ag_over_v0sq, x, n, cmds, per, *bufs, M)
    return bufs


def test_rollout_matches_env_kernel_bit_for_bit():
    """Same commands, same coefficients: the planning rollout and env_step end in the same
    state and load factor, bit for bit; serial and threaded agree; the impulse matches."""
    cfg = EnvConfig()
    rng = np.random.default_rng(0)
    b, h = 40, 30
    core = BatchCore(cfg, b)
    x0 = np.stack([start_state(cfg, rng) for _ in range(b)])
    for i in range(b):
        core.reset_lane(i, x0[i])
    acts = rng.uniform(-1.0, 1.0, size=(b, h))
    for j in range(h):
        core.step(acts[:, j])
    cmds = cfg.n_min + (acts + 1.0) * 0.5 * (cfg.n_max - cfg.n_min)
    coefs = np.tile(core.coef, (b, 1))
    x, n = x0.copy(), np.ones(b)
    wmax, nend, imp, _ = _rollout(coefs, cfg, x, n, cmds)
    assert np.array_equal(x, core.x) and np.array_equal(n, core.nload)
    assert np.allclose(imp.sum(axis=1), core.book[:, 1], rtol=0, atol=1e-12)
    x2, n2 = x0.copy(), np.ones(b)
    wmax2, *_ = _rollout(coefs, cfg, x2, n2, cmds, parallel=True)
    assert np.array_equal(x, x2) and np.array_equal(wmax, wmax2)
    # the analytic load path of the MPC: the kernel's, and the same impulse
    j_add, path = _ramp_path(np.ones(b), cmds, cfg.rate_per_tau, cfg.control_interval, h)
    assert np.allclose(path, nend, atol=1e-12) and np.allclose(j_add, imp.sum(axis=1), atol=1e-10)


def test_rollout_lanes_share_command_rows_and_own_coefficients():
    """``per`` lanes share a command row; each lane flies its own flight condition (a lane
    with lam 153 equals a one-lane run with lam 153)."""
    cfg = EnvConfig()
    base = cfg.params
    lams = (147.0, 150.0, 153.0)
    coefs = np.stack([kernels.pack(coefficients(dataclasses.replace(base, lam=lam))) for lam in lams] * 2)
    x0 = np.tile(start_state(cfg, np.random.default_rng(1)), (6, 1))
    cmds = np.array([np.full(20, 2.0), np.linspace(1.0, 3.0, 20)])
    x = x0.copy()
    wmax, *_ = _rollout(coefs, cfg, x, np.ones(6), cmds, per=3, loads=False)
    for lane in (2, 4):
        xs = x0[:1].copy()
        w1, *_ = _rollout(coefs[lane : lane + 1], cfg, xs, np.ones(1), cmds[lane // 3 : lane // 3 + 1], loads=False)
        assert np.array_equal(xs[0], x[lane]) and np.array_equal(w1[0], wmax[lane])
    assert not np.array_equal(x[0], x[2])  # lam matters


def test_rollout_envelope_is_the_max_over_rk4_steps():
    """In level flight the per-interval envelope equals max |w| over simulate's RK4 steps."""
    cfg = EnvConfig()
    x0 = start_state(cfg, np.random.default_rng(2))
    x = x0[None].copy()
    wmax, *_ = _rollout(kernels.pack(coefficients(cfg.params))[None], cfg, x, np.ones(1), np.ones((1, 10)))
    tr = fg.simulate(cfg.params, None, 1.0, dt=cfg.dt, x0=x0)
    w = np.abs(tr.w[1:]).reshape(10, cfg.substeps).max(axis=1)
    assert np.allclose(wmax[0], w, rtol=0, atol=1e-12)
    assert 0.6 < wmax.max() < 0.7  # the large cycle's amplitude, 0.641


def _fly_schedule(venv, est, schedule, steps):
    """Fly ``schedule(k)`` (load factor) through the env, estimating every 10 steps; the
    errors (B, NX) in full-observation units and of w at the sensor."""
    cfg = venv.cfg
    b = venv.num_envs
    obs, _ = venv.reset(seed=list(range(7000, 7000 + b)))
    est.reset(b)
    r2 = np.arange(1, cfg.params.n_modes + 1, dtype=float) ** 2
    scale = np.concatenate((POS_SCALE / r2, RATE_SCALE / r2))
    sensor = coefficients(cfg.params).sensor
    errs, werr = [], []
    for k in range(steps):
        est.observe(obs, k)
        if k >= 10 and k % 10 == 0:
            xh, xt = est.estimate(), venv.core.x
            errs.append((xh - xt) / scale)
            werr.append(np.abs((xh - xt)[:, : cfg.params.n_modes] @ sensor))
        n = np.full(b, schedule(k))
        est.command(n)
        obs, *_ = venv.step((2.0 * (n - cfg.n_min) / (cfg.n_max - cfg.n_min) - 1.0).astype(np.float32)[:, None])
    return np.array(errs), np.array(werr)


def test_estimator_error_through_a_pull_up():
    """Sensors with noise 0.01, lam exact (a forced context of 150): through level flight
    and a ramp to n = 2.5, the estimate's w at the sensor is within 0.005 (rms) of the truth
    and the observed modes' positions within 0.05 (full-observation units; mode 4, with a
    node at every sensor, is left out)."""
    venv = PanelFlutterPullUpLandingVectorEnv(8, lam_range=(150.0, 150.0))
    est = ModalWindowEstimator(venv.cfg)
    errs, werr = _fly_schedule(venv, est, lambda k: 1.0 if k < 30 else 2.5, 120)
    w_rms = float(np.sqrt(np.mean(werr**2)))
    pos_rms = np.sqrt(np.mean(errs[..., :6] ** 2, axis=(0, 1)))
    assert w_rms < 0.005, w_rms
    assert np.all(pos_rms[[0, 1, 2, 4, 5]] < 0.05), pos_rms
    assert np.median(est.cost) < 2.0  # chi^2 per observation near 1: the fit explains the data


def _identify_level_flight(seeds: list[int], **env_kwargs):
    """lam fitted after three tau of level flight, the drawn lam and the fit's cost per observation."""
    b = len(seeds)
    venv = PanelFlutterPullUpLandingVectorEnv(b, **env_kwargs)
    cfg = venv.cfg
    obs, info = venv.reset(seed=seeds)
    est = ModalWindowEstimator(cfg)
    est.reset(b)
    for k in range(31):
        est.observe(obs, k)
        if k in (10, 20, 30):
            f = est.identify()
        est.command(np.ones(b))
        obs, *_ = venv.step(np.full((b, 1), -1.0, dtype=np.float32))
    return f * cfg.params.lam, np.asarray(info["context"]["lam"]), est.cost


def test_estimator_lam_fit_from_level_flight():
    """Three tau of level flight on the large cycle tell lam: rms error below 0.15 (0.1 %)
    over 8 episodes of lam in [147, 153]."""
    lam_hat, lam, _ = _identify_level_flight(list(range(8000, 8008)))
    err = lam_hat - lam
    assert float(np.sqrt(np.mean(err**2))) < 0.15, err


def test_estimator_lam_fit_restarts_a_poor_start():
    """With lam fixed at 153 the first guess of several of these episodes fits the first tau
    poorly (cost per observation above 100) and the fit alone runs off to lam 122-140; the
    restarts from the nearest cycle states bring every episode to lam 153 +- 0.3 at a cost
    per observation near 1 (the sensor noise)."""
    lam_hat, lam, cost = _identify_level_flight(list(range(50000, 50008)), lam_range=(153.0, 153.0))
    assert np.all(np.abs(lam_hat - lam) < 0.3), lam_hat
    assert np.all(cost < 2.0), cost


def test_oracle_lands_and_controllers_are_labelled():
    """The oracle (true lam and state) lands at least 3 of 4 episodes and meets the turn; a
    constant n = 1.5 lands none of them; labels say what each observes."""
    venv = PanelFlutterPullUpLandingVectorEnv(4)
    cfg = venv.cfg
    res = fly_controllers([oracle_mpc(cfg), ConstantController(cfg, 1.5)], list(range(1_000_000, 1_000_004)))
    oracle, const = res
    assert oracle.landed.sum() >= 3 and oracle.turn_met.all()
    assert const.turn_met.all() and not const.landed.any()
    assert np.mean(oracle.returns[oracle.landed]) > np.mean(const.returns) + 40.0  # the landing term counts
    assert (oracle.kind, oracle.observes) == ("reference", "full_state+context")
    row = summary_row(oracle)
    assert row["landing_fraction"] == oracle.landed.mean() and row["returns"] == oracle.returns.tolist()
    assert (row["kind"], row["observes"], row["episodes"]) == ("reference", "full_state+context", 4)
    labels = {c.name: (c.kind, c.observes, c.deployable) for c in (robust_mpc(cfg), sensor_mpc(cfg), adaptive_mpc(cfg))}
    assert labels == {
        "robust_mpc": ("reference", "full_state", False),
        "sensor_mpc": ("reference", "sensors", True),
        "adaptive_mpc": ("reference", "sensors", True),
    }


@pytest.mark.slow
def test_robust_mpc_lands_with_model_error():
    """Nominal model, true state, lam 1.5 % off: lands at least 3 of 4 episodes."""
    venv = PanelFlutterPullUpLandingVectorEnv(4, lam_range=(152.25, 152.25))
    res = fly_landing(robust_mpc(venv.cfg), list(range(1_000_000, 1_000_004)), venv=venv)
    assert res.landed.sum() >= 3 and res.turn_met.all()


def test_bad_settings_raise():
    cfg = PanelFlutterPullUpLandingVectorEnv(1).cfg
    with pytest.raises(ValueError, match="plans"):
        MPCSettings(plans=2)
    with pytest.raises(ValueError, match="ensemble"):
        MPCSettings(ensemble=())
    with pytest.raises(ValueError, match="plan_dt"):
        LandingMPC(cfg, MPCSettings(plan_dt=3e-3))
    with pytest.raises(ValueError, match="model"):
        LandingMPC(cfg, model="truth")
    with pytest.raises(ValueError, match="observation='sensors'"):
        ModalWindowEstimator(EnvConfig())
    with pytest.raises(ValueError, match="identify"):
        LandingMPC(cfg, state="true", identify=3.0)
