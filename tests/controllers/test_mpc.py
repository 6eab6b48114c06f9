"""MPC on the randomized task: it meets the turn and beats level flight; the oracle (context)
model equals the nominal one at the nominal context and plans on a wrong lam when told; bad
settings are refused."""

from __future__ import annotations

import numpy as np
import pytest

import flutter_gym as fg  # noqa: F401  (registers the envs)
from flutter_gym.controllers.mpc import NominalMPC, OracleMPC
from flutter_gym.controllers.scripted import ScriptedPolicy
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.randomized import (
    ScriptedController,
    run_randomized,
)


def test_mpc_meets_the_turn_and_beats_level_flight():
    kw = dict(maneuver_window=6.0, coast_window=2.0, transient=5.0, observation="full", required_turn=3.0)
    _, cfg = parse_randomized(kw)
    seeds = [5, 6, 7, 8]
    mpc = run_randomized(NominalMPC(cfg, horizon=10, replan=10), seeds, kw, classify=False)
    lvl = run_randomized(
        ScriptedController([ScriptedPolicy("constant", {"n": 1.0})], 4, cfg), seeds, kw, classify=False
    )
    assert np.all(mpc.turn_progress >= 1.0)
    assert np.mean(mpc.returns) > np.mean(lvl.returns) + 10.0


def test_oracle_mpc_at_the_nominal_context_is_the_nominal_mpc():
    """With the context fixed at the nominal flight condition the two planning models agree
    bit for bit; with another context the oracle plans on that context's coefficients."""
    kw = dict(
        maneuver_window=3.0,
        coast_window=1.0,
        transient=2.0,
        observation="full",
        required_turn=1.0,
        lam_range=[150.0, 150.0],
        rx_over_pi2_range=[-3.0, -3.0],
        pressure_range=[0.0, 0.0],
    )
    _, cfg = parse_randomized(kw)
    seeds = [11, 12]
    nom = run_randomized(NominalMPC(cfg, horizon=5, replan=5), seeds, kw, classify=False)
    ora = run_randomized(OracleMPC(cfg, horizon=5, replan=5), seeds, kw, classify=False)
    np.testing.assert_array_equal(nom.commands, ora.commands)
    np.testing.assert_array_equal(nom.returns, ora.returns)
    kw_far = {**kw, "lam_range": [220.0, 220.0], "rx_over_pi2_range": [-2.0, -2.0], "pressure_range": [8.0, 8.0]}
    far = run_randomized(OracleMPC(cfg, horizon=5, replan=5), seeds, kw_far, classify=False)
    nom_far = run_randomized(NominalMPC(cfg, horizon=5, replan=5), seeds, kw_far, classify=False)
    assert not np.array_equal(far.commands, nom_far.commands)


def test_oracle_mpc_with_a_lam_error_plans_on_the_wrong_lam():
    """Each lane's planning coefficients are those of its true context with lam scaled by
    1 +- lam_error; the state noise perturbs the planning state by N(0, s/r^2) (rates 10x)."""
    from dataclasses import replace

    from flutter_gym import kernels
    from flutter_gym.envs.randomized import PanelFlutterPullUpRandomizedVectorEnv
    from flutter_gym.params import coefficients

    kw = dict(maneuver_window=3.0, coast_window=1.0, transient=2.0, observation="full", required_turn=1.0)
    _, cfg = parse_randomized(kw)
    venv = PanelFlutterPullUpRandomizedVectorEnv(3, **kw)
    venv.reset(seed=[1, 2, 3])
    mpc = OracleMPC(cfg, horizon=2, replan=2, lam_error=0.01, state_noise=0.05, seed=4)
    mpc.reset(venv)
    m = len(mpc.candidates)
    signs = np.random.default_rng(4).choice((-1.0, 1.0), size=3)
    for i in range(3):
        p = venv.lanes.params(i)
        want = kernels.pack(coefficients(replace(p, lam=p.lam * (1.0 + signs[i] * 0.01))))
        np.testing.assert_array_equal(mpc.plan.coefs[i * m], want)
        assert not np.array_equal(mpc.plan.coefs[i * m], venv.core.coefs[i])
    seen = {}
    step = mpc.plan.step

    def spy(acts):
        seen.setdefault("x", mpc.plan.x.copy())
        step(acts)

    mpc.plan.step = spy
    mpc.act(None, 0, 0.0)
    err = seen["x"] - np.repeat(venv.core.x, m, axis=0)
    nm = cfg.params.n_modes
    scale = 0.05 / np.arange(1, nm + 1) ** 2.0
    g = np.random.default_rng(4)
    g.choice((-1.0, 1.0), size=3)  # the reset's lam-error signs come first
    want = g.standard_normal((3, 2 * nm)) * np.concatenate((scale, 10.0 * scale))
    np.testing.assert_allclose(err[::m], want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(err[m - 1 :: m], want, rtol=0, atol=1e-12)  # shared by a lane's candidates


def test_nominal_mpc_rejects_bad_settings():
    _, cfg = parse_randomized({})
    with pytest.raises(ValueError, match="candidates"):
        NominalMPC(cfg, candidates=(0.5, 2.0))
    with pytest.raises(ValueError, match="horizon"):
        NominalMPC(cfg, horizon=0)
    with pytest.raises(TypeError, match="lam_error"):  # the nominal model has no lam to get wrong
        NominalMPC(cfg, lam_error=0.01)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match=r"OracleMPC: lam_error must be in \[0, 1\)"):
        OracleMPC(cfg, lam_error=1.0)
    with pytest.raises(ValueError, match="state_noise"):
        NominalMPC(cfg, state_noise=-0.1)
    with pytest.raises(ValueError, match="OracleMPC: horizon"):
        OracleMPC(cfg, horizon=0)


def test_mpc_labels_say_what_they_read():
    """Both plan on the true panel state, which the sensor task does not give a policy; the
    oracle also knows the hidden flight condition."""
    _, cfg = parse_randomized({})
    nominal, oracle = NominalMPC(cfg), OracleMPC(cfg)
    assert (nominal.kind, nominal.observes, nominal.model) == ("reference", "full_state", "nominal")
    assert (oracle.kind, oracle.observes, oracle.model) == ("reference", "full_state+context", "context")
    assert "oracle" in oracle.name and "oracle" not in nominal.name
