"""RL from a distilled start: PPO on ``PanelFlutterPullUpLanding-v0`` from a student of
:mod:`flutter_gym.training.distill`, with the task's own reward (the limit-cycle term included).

The student's frame stack and frozen observation statistics are kept (the observation the
policy sees does not move), rewards are scaled by SB3's ``VecNormalize`` (``norm_obs=False``;
a training-side scale, the task is unchanged). The critic starts untrained, so the first
``critic_updates`` PPO iterations fit the value function only (the actor and its
``log_std`` frozen); then both train. Every ``eval_every`` iterations the deterministic
policy flies the validation episodes; the best by landing fraction is kept as
``best_model.zip`` (with ``best_vecnormalize.pkl``, the student's observation statistics).
``model.zip`` and ``finetune_state.json`` are saved at every evaluation; a rerun with the same
``--out`` resumes from them. Run::

    NUMBA_NUM_THREADS=1 python -m flutter_gym.training.finetune --student runs/landing_dagger --out runs/landing_ppo
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import shlex
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..envs import make_sb3_vec_env
from ..envs.registration import LANDING_ENV_ID
from ..evaluation.landing_learned import fly_student
from ..paths import EVAL_SEED_BASE
from ..validation import integer, positive
from .distill import student_fn

__all__ = ["FINETUNE_SEED_BASE", "FrozenObsNormalize", "finetune", "main"]

#: First training seed of the fine-tuning lanes (inside the train split, after distill's).
FINETUNE_SEED_BASE = 30_000


def FrozenObsNormalize(venv: Any, obs_rms: Any, clip_obs: float, epsilon: float) -> Any:
    """An SB3 ``VecEnvWrapper`` scaling observations with fixed statistics (float32, the
    arithmetic of :class:`~flutter_gym.evaluation.learned.PolicyActions`)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    mean = np.asarray(obs_rms.mean, dtype=np.float32)
    std = np.sqrt(np.asarray(obs_rms.var, dtype=np.float32) + epsilon)

    class _Frozen(VecEnvWrapper):
        def _scale(self, o: Any) -> np.ndarray:
            return np.clip((np.asarray(o, dtype=np.float32) - mean) / std, -clip_obs, clip_obs).astype(np.float32)

        def reset(self):
            return self._scale(self.venv.reset())

        def step_wait(self):
            obs, rew, done, infos = self.venv.step_wait()
            for info in infos:
                if "terminal_observation" in info:
                    info["terminal_observation"] = self._scale(info["terminal_observation"])
            return self._scale(obs), rew, done, infos

    return _Frozen(venv)


def _validate(model: Any, vn: Any, frames: int, episodes: int) -> dict[str, float]:

    res = fly_student(student_fn(model, vn), frames, list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + episodes)))
    return {
        "landing_fraction": float(np.mean(res.landed)),
        "turn_met_fraction": float(np.mean(res.turn_met)),
        "mean_return": float(np.mean(res.returns)),
    }


def _freeze_actor(policy: Any, frozen: bool) -> None:
    for name, p in policy.named_parameters():
        if "value" not in name:
            p.requires_grad_(not frozen)


def finetune(
    student: str | Path,
    out: str | Path,
    timesteps: int = 2_000_000,
    n_envs: int = 64,
    lr: float = 1e-4,
    clip_range: float = 0.1,
    critic_updates: int = 5,
    eval_every: int = 5,
    eval_episodes: int = 64,
    seed: int = 0,
    log_std: float = -3.0,
    command: str = "",
    log: Any = print,
) -> dict[str, Any]:
    """PPO from the best model of the distillation run ``student`` into ``out`` (module docstring)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor, VecNormalize

    torch.set_num_threads(1)
    integer("finetune: timesteps", timesteps, minimum=1)
    integer("finetune: n_envs", n_envs, minimum=1)
    positive("finetune: lr", lr)
    student, out = Path(student), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = json.loads((student / "run.json").read_text())
    frames = int(run["frame_stack"])
    with open(student / "best_vecnormalize.pkl", "rb") as fh:
        obs_vn = pickle.load(fh)
    shutil.copyfile(student / "best_vecnormalize.pkl", out / "best_vecnormalize.pkl")
    shutil.copyfile(student / "best_vecnormalize.pkl", out / "vecnormalize.pkl")
    steps = 500  # one episode per lane per iteration
    venv = make_sb3_vec_env(n_envs, seed=FINETUNE_SEED_BASE + seed * 1000, env_id=LANDING_ENV_ID)
    env = VecNormalize(
        FrozenObsNormalize(
            VecFrameStack(VecMonitor(venv), frames), obs_vn.obs_rms, float(obs_vn.clip_obs), float(obs_vn.epsilon)
        ),
        norm_obs=False,
        norm_reward=True,
        gamma=0.999,
    )
    state_path = out / "finetune_state.json"
    state: dict[str, Any] = {
        "student": str(student),
        "timesteps": 0,
        "iterations": 0,
        "evals": [],
        "best": None,
        "wall_seconds": 0.0,
        "command": command,
    }
    src = out / "model.zip" if state_path.is_file() else student / "best_model.zip"
    if state_path.is_file():
        state = json.loads(state_path.read_text())
        log(f"finetune: resuming at {state['timesteps']} steps")
    model = PPO.load(
        str(src),
        env=env,
        device="cpu",
        learning_rate=lr,
        clip_range=clip_range,
        n_steps=steps,
        batch_size=4000,
        n_epochs=5,
        gamma=0.999,
        gae_lambda=0.95,
        ent_coef=0.0,
        seed=seed,
    )
    if state["best"] is None:
        with torch.no_grad():
            model.policy.log_std.fill_(log_std)
        val = _validate(model, obs_vn, frames, eval_episodes)
        state["best"] = {"timesteps": 0, "validation": val}
        state["evals"].append({"timesteps": 0, "validation": val})
        model.save(str(out / "best_model.zip"))
        log(f"finetune: the student lands {val['landing_fraction']:.3f} on validation")
    while state["timesteps"] < timesteps:
        t0 = time.perf_counter()
        _freeze_actor(model.policy, state["iterations"] < critic_updates)
        chunk = eval_every * steps * n_envs
        model.learn(chunk, reset_num_timesteps=False, progress_bar=False)
        state["timesteps"] += chunk
        state["iterations"] += eval_every
        val = _validate(model, obs_vn, frames, eval_episodes)
        state["evals"].append({"timesteps": state["timesteps"], "validation": val})
        if val["landing_fraction"] > state["best"]["validation"]["landing_fraction"]:
            state["best"] = {"timesteps": state["timesteps"], "validation": val}
            model.save(str(out / "best_model.tmp.zip"))
            os.replace(out / "best_model.tmp.zip", out / "best_model.zip")
        model.save(str(out / "model.tmp.zip"))
        os.replace(out / "model.tmp.zip", out / "model.zip")
        state["wall_seconds"] += time.perf_counter() - t0
        tmp = state_path.with_name(state_path.name + ".tmp")
        tmp.write_text(json.dumps(state, indent=1))
        os.replace(tmp, state_path)
        log(
            f"finetune: {state['timesteps']} steps, validation landed {val['landing_fraction']:.3f} turn "
            f"{val['turn_met_fraction']:.3f} return {val['mean_return']:.1f} ({state['wall_seconds']:.0f} s)"
        )
    rec = {
        "algo": "PPO",
        "env_id": LANDING_ENV_ID,
        "env_kwargs": run["env_kwargs"],
        "frame_stack": frames,
        "action_repeat": 1,
        "seed": seed,
        "command": command,
        "normalize": True,
        "method": f"PPO from the DAgger student of {student}",
        "timesteps": state["timesteps"],
        "best_timesteps": state["best"]["timesteps"],
        "wall_seconds": state["wall_seconds"],
        "student_wall_seconds": run.get("wall_seconds"),
        "evals": state["evals"],
    }
    (out / "run.json").write_text(json.dumps(rec, indent=1))
    return state


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m flutter_gym.training.finetune", description=__doc__.splitlines()[0])
    ap.add_argument("--student", required=True, help="a distillation run directory")
    ap.add_argument("--out", required=True)
    ap.add_argument("--timesteps", type=int, default=2_000_000)
    ap.add_argument("--n-envs", type=int, default=64)
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--clip-range", type=float, default=0.1)
    ap.add_argument("--critic-updates", type=int, default=5)
    ap.add_argument("--eval-every", type=int, default=5)
    ap.add_argument("--eval-episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--log-std", type=float, default=-3.0, help="the exploration noise's initial log std")
    args = ap.parse_args(argv)
    cmd = " ".join(shlex.quote(a) for a in ["python", "-m", "flutter_gym.training.finetune", *(argv or sys.argv[1:])])
    finetune(
        args.student,
        args.out,
        args.timesteps,
        args.n_envs,
        args.lr,
        args.clip_range,
        args.critic_updates,
        args.eval_every,
        args.eval_episodes,
        args.seed,
        args.log_std,
        command=cmd,
    )


if __name__ == "__main__":
    main()
