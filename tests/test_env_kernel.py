"""The env kernel (flutter_gym/_kernel_src_env.py): lane-position independence, serial ==
parallel, agreement with the core RK4, and no clash with the core template's local names."""

from __future__ import annotations

import re

import numpy as np
import pytest

import flutter_gym as fg
from flutter_gym import kernels
from flutter_gym.envs.config import EnvConfig
from flutter_gym.envs.core import BatchCore


def _core(b: int, **kw) -> BatchCore:
    core = BatchCore(EnvConfig(maneuver_window=100.0, **kw), b)
    x0 = np.zeros(12)
    x0[6] = 1.0
    for i in range(b):
        core.reset_lane(i, x0)
    return core


def test_lane_results_do_not_depend_on_the_lane_position():
    """Identical panels give identical bits in every lane and block (B = 1 vs B = 37)."""
    one, many = _core(1), _core(37)
    for k in range(5):
        act = np.full(37, np.sin(k))
        one.step(act[:1])
        many.step(act)
    assert np.array_equal(np.broadcast_to(one.x, many.x.shape), many.x)
    assert np.array_equal(np.broadcast_to(one.stats, many.stats.shape), many.stats)
    assert np.array_equal(np.broadcast_to(one.obs, many.obs.shape), many.obs)


def test_parallel_kernel_equals_serial():
    a, b = _core(40), _core(40)
    rng = np.random.default_rng(1)
    x = a.x + rng.normal(0.0, 0.05, a.x.shape)
    a.x[:] = x
    b.x[:] = x
    for _ in range(3):
        act = rng.uniform(-1, 1, 40)
        np.copyto(a.act, act)
        np.copyto(b.act, act)
        a.mod.env_step(*a.args)
        b.mod.env_step_parallel(*b.args)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.stats, b.stats)


def test_parallel_choice_gives_the_same_episode_and_checks_its_value():
    """parallel=False / True / "auto" (the FasterOf choice, which switches kernels while it
    times them) step the vector env to the same bits."""
    import gymnasium as gym

    runs = []
    for par in (False, True, "auto"):
        venv = gym.make_vec("PanelFlutterPullUp-v0", num_envs=40, parallel=par)
        obs, _ = venv.reset(seed=5)
        rng = np.random.default_rng(2)
        out = [obs]
        for _ in range(12):
            obs, rew, *_ = venv.step(rng.uniform(-1, 1, (40, 1)).astype(np.float32))
            out += [obs, rew]
        runs.append(np.concatenate([o.ravel() for o in out]))
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    with pytest.raises(ValueError, match="parallel must be True, False or 'auto', got 'yes'"):
        gym.make_vec("PanelFlutterPullUp-v0", num_envs=4, parallel="yes")


def test_constant_load_matches_core_integrator():
    """With n held (no ramp), the env kernel's panel is the core RK4 trajectory."""
    core = _core(1)
    core.nload[0] = 1.0
    core.step(np.array([-1.0]))  # command n = 1: nothing moves the load
    p = core.cfg.params
    x0 = np.zeros(12)
    x0[6] = 1.0
    traj = fg.simulate(p, fg.ConstantPullUp(1.0), 0.1, dt=1e-3, x0=x0)
    np.testing.assert_allclose(core.x[0], np.concatenate((traj.a[-1], traj.adot[-1])), rtol=0, atol=1e-12)
    w = traj.w[1:]
    assert core.stats[0, 0] == pytest.approx(np.mean(w**2), rel=1e-9)
    assert core.stats[0, 1] == pytest.approx(w.min(), rel=1e-9)
    assert core.stats[0, 2] == pytest.approx(w.max(), rel=1e-9)


def test_no_local_name_clash_with_the_core_template():
    """The env block reuses the core's RK4 text; none of its own locals may shadow a
    coefficient local (a clash once made d2, the Omega' coefficient of mode 3, wrong)."""
    src = kernels._source(6)
    i = src.index("def _env_block")
    body = src[i:src.index("@njit", i)]
    start = body.index("omd2 = (ramp_s if tb < ramp_tr else 0.0) * ag")
    end = body.index("E[11 * ES + l] = y11")
    loads = [ln for ln in body.splitlines() if re.match(r"^    \w+ = coef\[", ln)]
    coef_locals = {ln.split("=")[0].strip() for ln in loads}
    lane = set(re.findall(r"^\s+(\w+) = ", body[start:end], re.MULTILINE))
    outside = "\n".join(ln for ln in (body[:start] + body[end:]).splitlines() if ln not in loads)
    mine = set(re.findall(r"^\s+(\w+) = ", outside, re.MULTILINE)) | set(re.findall(r"for (\w+) in", outside))
    mine |= {x for pair in re.findall(r"^\s+(\w+), (\w+) = ", outside, re.MULTILINE) for x in pair}
    assert not (mine & coef_locals)
    assert not (mine & lane) - {"om0", "omd0", "om1", "omd1", "om2", "omd2"}
