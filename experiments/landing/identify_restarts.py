"""How often the adaptive MPC's lam identification restarts (a first fit whose cost per
observation is above the estimator's ``restart``), on the seed sets of the committed adaptive
rows: the test split (``learned.py``), the held-out episodes (``references.py``), the
validation split, and the first 32 test episodes at every point of ``robustness.py``.

Only the identification is flown (three tau of level flight, the fit at 1, 2 and 3 tau), as
the adaptive MPC flies it. A seed set where no fit restarts flies exactly as it did before the
restarts existed.

    NUMBA_NUM_THREADS=1 python experiments/landing/identify_restarts.py
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from flutter_gym.controllers import estimation
from flutter_gym.controllers.landing_mpc import adaptive_mpc
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import DELTAS, LAM_NOMINAL, NOISES
from flutter_gym.paths import HELDOUT_SEED_BASE
from flutter_gym.splits import split_of

TEST_SEED_BASE = 3_000_000


def restarted_lanes(seeds: list[int], **env_kwargs: Any) -> int:
    """Episodes whose identification restarted at least once."""
    hit: set[int] = set()
    original = estimation.ModalWindowEstimator._fit_lam

    def spy(self: Any, x0: np.ndarray, f: np.ndarray, yk: np.ndarray, k: int, lanes: np.ndarray) -> Any:
        if x0.shape[0] != self.b:  # the restart call: only the poorly fitted lanes
            hit.update(int(i) for i in lanes)
        return original(self, x0, f, yk, k, lanes)

    estimation.ModalWindowEstimator._fit_lam = spy  # type: ignore[method-assign]
    try:
        b = len(seeds)
        venv = PanelFlutterPullUpLandingVectorEnv(b, **env_kwargs)
        cfg = venv.cfg
        ctrl = adaptive_mpc(cfg)
        obs, _ = venv.reset(seed=seeds)
        ctrl.reset(venv)
        level = np.full((b, 1), -1.0, dtype=np.float32)  # n = n_min = 1
        for k in range(ctrl.identify_steps + 1):
            ctrl.estimator.observe(obs, k)
            if k and k % ctrl.estimator.window == 0:
                ctrl._identify(k)
            ctrl.estimator.command(np.ones(b))
            obs, *_ = venv.step(level)
    finally:
        estimation.ModalWindowEstimator._fit_lam = original  # type: ignore[method-assign]
    return len(hit)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    test = list(range(TEST_SEED_BASE, TEST_SEED_BASE + 256))
    sets = {
        "test (256)": (test, {}),
        "held-out (192)": (list(range(HELDOUT_SEED_BASE, HELDOUT_SEED_BASE + 192)), {}),
        "validation (64)": (split_of("PanelFlutterPullUpLanding-v0").validation.seeds(64), {}),
    }
    for d in DELTAS:
        sets[f"robustness delta {d:+.2f} (32)"] = (
            test[:32],
            {"lam_range": (LAM_NOMINAL, LAM_NOMINAL), "lam_scale": 1.0 + d},
        )
    for s in NOISES:
        sets[f"robustness noise {s:g} (32)"] = (test[:32], {"sensor_noise": s})
    for name, (seeds, kw) in sets.items():
        print(f"{name:32s} restarted in {restarted_lanes(seeds, **kw)} episodes", flush=True)


if __name__ == "__main__":
    main()
