"""``flutter-gym train``: Stable-Baselines3 on the batched SB3 VecEnv of ``PanelFlutterPullUp-v0``.

Hyperparameters come from the shipped ``flutter_gym/data/hyperparams/{algo}.yml`` in RL Zoo's
format (one key per env id), so ``python -m rl_zoo3.train --algo ppo --env PanelFlutterPullUp-v0
--gym-packages flutter_gym --conf-file flutter_gym/data/hyperparams/ppo.yml`` reads the same file.

A run directory (default ``./runs/{algo}_s{seed}``) holds ``model.zip`` + ``vecnormalize.pkl``
(final), ``best_model.zip`` + ``best_vecnormalize.pkl`` (best on the held-out evaluation
seeds), ``checkpoints/`` (model + VecNormalize + replay buffer every ``--checkpoint-freq``
steps, each file written atomically; ``--resume`` continues from the newest loadable one, with
the EvalCallback's history and best score), ``tb/`` (TensorBoard), ``train_state.json`` (best
score, total wall time) and ``run.json`` (seed, command, hyperparameters, total wall time,
the whole evaluation curve). SIGINT / SIGTERM stop training at the next step and save a
checkpoint (exit code 128 + signal). ``--ship NAME`` copies the best model and its
VecNormalize into ``--ship-dir`` (default: ``flutter_gym/data/policies/`` of a source checkout;
an installed package is never written to) and records it in ``manifest.json``.

Seeds (:mod:`flutter_gym.splits`): training lanes are seeded ``seed + i`` (i < n_envs), in the
task's train split below the grid search's seeds (a seed whose lanes reach the validation or
test split is refused); the EvalCallback flies the first ``eval_episodes`` episodes of the
validation split; ``flutter-gym evaluate`` and ``flutter-gym benchmark`` report the test split.
"""

from __future__ import annotations

import ast
import importlib
import json
import logging
import os
import re
import shlex
import shutil
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..controllers.phase_timed import PhaseTimedPullUp
from ..envs import make_sb3_vec_env
from ..envs.panel_env import parse_config
from ..envs.registration import ENV_ID, LANDING_ENV_ID, RANDOMIZED_ENV_ID, RANDOMIZED_V0_ID, task_kwargs
from ..paths import GRID_SEED_BASE, RUNS_DIR, default_ship_dir, hyperparams_file
from ..splits import check_training_seeds, split_of
from ..validation import InputError, integer
from .imitation import behaviour_clone
from .wrappers import (
    VEC_WRAPPERS,
    ActionRepeatVecEnv,
    DiscreteActionsVecEnv,
    check_action_repeat,
    check_action_values,
)

__all__ = ["ALGOS", "ENV_IDS", "load_hyperparams", "ship_policy", "split_hyperparams", "train"]

logger = logging.getLogger(__name__)

#: SB3 algorithms offered by ``flutter-gym train`` (name -> SB3 class name).
ALGOS = {"ppo": "PPO", "sac": "SAC", "td3": "TD3", "recurrent_ppo": "RecurrentPPO"}
#: Policies of this package a hyperparameter file may name: the module that registers each
#: with its algorithm on import (imported by name, so SB3 and torch stay out of this module).
PACKAGE_POLICIES = {"HiddenContextMlpPolicy": ("sac", "flutter_gym.training.policies")}
#: Algorithms that live in sb3-contrib rather than SB3.
CONTRIB_ALGOS = ("RecurrentPPO",)

ENV_IDS = (ENV_ID, RANDOMIZED_ENV_ID, RANDOMIZED_V0_ID, LANDING_ENV_ID)
_ZOO_ONLY = (
    "n_envs",
    "n_timesteps",
    "normalize",
    "env_wrapper",
    "vec_env_wrapper",
    "frame_stack",
    "callback",
    "monitor_kwargs",
    "env_kwargs",
    "noise_type",
    "noise_std",
    # flutter-gym train only (not RL Zoo): a categorical head over these Box actions,
    # a demonstrator to clone before PPO trains on (training/imitation.py), and
    # a decision every `action_repeat` control steps
    "action_values",
    "expert",
    "behaviour_cloning",
    "action_repeat",
)
#: Demonstrators that ``expert:`` in a hyperparameter file can name.
EXPERTS = ("phase_timed",)


def hyperparams_path(path: str | Path | None, algo: str) -> Path:
    """A hyperparameter file: ``path``, or the shipped ``flutter_gym/data/hyperparams/{name}.yml``
    when ``path`` is a bare name that is not a file here (default ``{algo}``)."""
    if path is None or (isinstance(path, str) and re.fullmatch(r"[A-Za-z0-9_]+", path) and not Path(path).is_file()):
        return hyperparams_file(path or algo)
    path = Path(path)
    if not path.is_file():
        raise InputError(f"train: hyperparameter file {str(path)!r} does not exist")
    return path


def hyperparams_env_id(path: str | Path | None, algo: str) -> str:
    """The task a hyperparameter file trains on: the one of :data:`ENV_IDS` it has a block
    for (``PanelFlutterPullUp-v0`` when it has both)."""
    import yaml

    path = hyperparams_path(path, algo)
    data = yaml.safe_load(path.read_text())
    found = [e for e in ENV_IDS if isinstance(data, dict) and e in data]
    if not found:
        raise InputError(f"train: {str(path)!r} has no block for any of {list(ENV_IDS)} (RL Zoo format)")
    return found[0]


def load_hyperparams(algo: str, path: str | Path | None = None, env_id: str = ENV_ID) -> dict[str, Any]:
    """The RL-Zoo hyperparameter block of ``env_id`` from ``path``: a yml file, or the name of a
    shipped one (``ppo_expert``: ``flutter_gym/data/hyperparams/ppo_expert.yml``; default
    ``{algo}``)."""
    import yaml

    if algo not in ALGOS:
        raise InputError(f"train: algo must be one of {sorted(ALGOS)}, got {algo!r}")
    path = hyperparams_path(path, algo)
    with open(path) as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict) or env_id not in data:
        raise InputError(f"train: {str(path)!r} has no block for {env_id!r} (RL Zoo format: one key per env id)")
    return dict(data[env_id])


def _schedule(value: Any) -> Any:
    """RL Zoo's ``lin_<x>`` strings -> a linear schedule from x to 0."""
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return lambda progress_remaining: progress_remaining * start
    return value


def _literal(text: str) -> Any:
    """``"dict(a=1, b=[2])"`` (RL Zoo's policy_kwargs strings) -> a dict, without ``eval``.

    Activation functions may be named ``nn.ReLU`` / ``nn.Tanh``."""
    from torch import nn

    tree = ast.parse(text, mode="eval")

    def conv(node: ast.AST) -> Any:
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
            return {kw.arg: conv(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn":
            return getattr(nn, node.attr)
        if isinstance(node, (ast.List, ast.Tuple)):
            return [conv(e) for e in node.elts]
        if isinstance(node, ast.Dict):
            if any(k is None for k in node.keys):
                raise InputError(f"train: '**' inside a dict is not supported, got {text!r}")
            return {conv(k): conv(v) for k, v in zip(node.keys, node.values) if k is not None}
        return ast.literal_eval(node)

    return conv(tree.body)


def split_hyperparams(hp: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(SB3 constructor kwargs, run settings) from an RL-Zoo block."""
    run = {k: hp[k] for k in _ZOO_ONLY if k in hp}
    model = {k: v for k, v in hp.items() if k not in _ZOO_ONLY}
    if isinstance(model.get("policy_kwargs"), str):
        model["policy_kwargs"] = _literal(model["policy_kwargs"])
    for key in ("learning_rate", "clip_range"):
        if key in model:
            model[key] = _schedule(model[key])
    if isinstance(model.get("train_freq"), list):
        model["train_freq"] = tuple(model["train_freq"])
    norm = run.get("normalize", False)
    if isinstance(norm, str):
        norm = _literal(norm)
    if norm is True:
        norm = {}
    run["normalize"] = norm  # False or VecNormalize kwargs
    return model, run


def _action_noise(run: dict[str, Any]):
    if "noise_type" not in run:
        return None
    from stable_baselines3.common.noise import (
        NormalActionNoise,
        OrnsteinUhlenbeckActionNoise,
    )

    std = float(run.get("noise_std", 0.1))
    kind = str(run["noise_type"]).strip()
    if kind == "normal":
        return NormalActionNoise(np.zeros(1), std * np.ones(1))
    if kind == "ornstein-uhlenbeck":
        return OrnsteinUhlenbeckActionNoise(np.zeros(1), std * np.ones(1))
    raise InputError(f"train: noise_type must be 'normal' or 'ornstein-uhlenbeck', got {kind!r}")


def _vec_wrappers(spec: Any) -> list[tuple[Any, dict[str, Any]]]:
    """RL Zoo's ``env_wrapper`` (a name, or a list of names / {name: kwargs}) -> the VecEnv
    forms of :data:`flutter_gym.training.wrappers.VEC_WRAPPERS`."""
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out = []
    for item in items:
        name, kw = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        if name not in VEC_WRAPPERS:
            raise InputError(f"train: env_wrapper {name!r} has no batched form; allowed: {sorted(VEC_WRAPPERS)}")
        out.append((VEC_WRAPPERS[name], dict(kw or {})))
    return out


def _wrap(venv: Any, wrappers: list[tuple[Any, dict[str, Any]]]) -> Any:
    for fn, kw in wrappers:
        venv = fn(venv, **kw)
    return venv


def _pass_through(venv: Any) -> Any:
    """An SB3 VecEnvWrapper that changes nothing (stands in for a shaping wrapper)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class PassThrough(VecEnvWrapper):
        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    return PassThrough(venv)


def _checkpoints(ckpt_dir: Path) -> list[tuple[Path, int]]:
    """The checkpoints ``model_{steps}_steps.zip`` of a run, newest first."""
    found = []
    for p in ckpt_dir.glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", p.name)
        if m:
            found.append((p, int(m.group(1))))
    return sorted(found, key=lambda item: -item[1])


def _latest_checkpoint(ckpt_dir: Path) -> tuple[Path, int] | None:
    found = _checkpoints(ckpt_dir)
    return found[0] if found else None


def _atomic_write(path: Path, write: Any) -> None:
    """``write(tmp_path)`` then rename over ``path``: a reader never sees a torn file."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _save_checkpoint(model: Any, ckpt_dir: Path) -> Path:
    """Model, VecNormalize and replay buffer at the model's step count, each written
    atomically; the model zip last (its presence marks a complete checkpoint)."""
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    venv = model.get_vec_normalize_env()
    if venv is not None:
        _atomic_write(ckpt_dir / f"model_vecnormalize_{steps}_steps.pkl", lambda t: venv.save(str(t)))
    if getattr(model, "replay_buffer", None) is not None and hasattr(model, "save_replay_buffer"):

        def save_rb(t: Path) -> None:
            with open(t, "wb") as fh:
                model.save_replay_buffer(fh)

        _atomic_write(ckpt_dir / f"model_replay_buffer_{steps}_steps.pkl", save_rb)
    zip_path = ckpt_dir / f"model_{steps}_steps.zip"
    _atomic_write(zip_path, lambda t: _save_zip(model, t))
    return zip_path


def _save_zip(model: Any, path: Path) -> None:
    with open(path, "wb") as fh:
        model.save(fh)


def _load_state(out: Path) -> dict[str, Any]:
    """``train_state.json`` of a run directory (best evaluation score, total wall time)."""
    path = out / "train_state.json"
    try:
        state = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return state if isinstance(state, dict) else {}


def _save_state(out: Path, state: dict[str, Any]) -> None:
    _atomic_write(out / "train_state.json", lambda t: t.write_text(json.dumps(state, indent=2)))


def _restore_eval_history(eval_cb: Any, out: Path, steps: int, state: dict[str, Any]) -> None:
    """The EvalCallback's history up to ``steps`` (evaluations.npz) and its best score (the
    one ``best_model.zip`` holds; from ``train_state.json``, else the history's best)."""
    path = out / "eval" / "evaluations.npz"
    if path.is_file():
        try:
            with np.load(path) as d:
                keep = np.asarray(d["timesteps"]) <= steps
                eval_cb.evaluations_timesteps = np.asarray(d["timesteps"])[keep].tolist()
                eval_cb.evaluations_results = np.asarray(d["results"])[keep].tolist()
                eval_cb.evaluations_length = np.asarray(d["ep_lengths"])[keep].tolist()
                if "successes" in d:
                    eval_cb.evaluations_successes = np.asarray(d["successes"])[keep].tolist()
        except Exception as exc:  # a torn file: the history restarts, the best score does not
            warnings.warn(f"train: --resume: cannot read {path} ({exc}); evaluation history restarts", stacklevel=2)
    best = state.get("best_mean_reward")
    if best is None and eval_cb.evaluations_results:
        best = max(float(np.mean(r)) for r in eval_cb.evaluations_results)
    if best is not None and (out / "best_model.zip").is_file():
        eval_cb.best_mean_reward = float(best)


def _expert_spec(spec: Any, values: Any) -> dict[str, Any] | None:
    """``expert:`` of a hyperparameter file: a name of :data:`EXPERTS`, or {name: kwargs}."""
    if spec is None:
        return None
    name, kw = next(iter(spec.items())) if isinstance(spec, dict) else (spec, {})
    if name not in EXPERTS:
        raise InputError(f"train: expert must be one of {list(EXPERTS)}, got {name!r}")
    if values is None:
        raise InputError("train: an expert needs action_values (the demonstrator's exact actions)")
    return {"name": name, **dict(kw or {})}


def _clone_expert(
    model: Any,
    env: Any,
    eval_env: Any,
    eval_cb: Any,
    spec: dict[str, Any],
    env_kwargs: dict[str, Any],
    values: Any,
    seed: int,
    n_envs: int,
    bc: dict[str, Any],
    eval_episodes: int,
    out: Path,
) -> dict[str, Any]:
    """Behaviour cloning of the demonstrator into the fresh model, its evaluation as the first
    "best" of the EvalCallback, and frozen observation statistics for the PPO that follows."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    cfg = parse_config(dict(env_kwargs))
    expert = PhaseTimedPullUp(cfg, **{k: v for k, v in spec.items() if k != "name"})
    episodes = int(bc.get("episodes", 256))
    rounds = int(bc.get("dagger_rounds", 2))
    first = seed + n_envs + 1000  # training seeds, disjoint from the lanes' first episodes
    need = (2 + rounds) * episodes
    if first + need > GRID_SEED_BASE:
        raise InputError(
            f"train: behaviour cloning needs seeds {first}..{first + need - 1}, which must stay below {GRID_SEED_BASE}"
        )
    t0 = time.perf_counter()
    rec = behaviour_clone(
        model,
        expert,
        cfg,
        values,
        list(range(first, first + need)),
        episodes=episodes,
        dagger_rounds=rounds,
        epochs=int(bc.get("epochs", 20)),
        seed=seed,
        log=lambda m: logger.info("train: %s", m),
    )
    venv = model.get_vec_normalize_env()
    if venv is not None:
        venv.training = False  # PPO trains on with the statistics the clone was fitted with
        sync_envs_normalization(env, eval_env)
    mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=eval_episodes, deterministic=True)
    mean = float(np.mean(mean))  # a float (return_episode_rewards=False)
    model.save(str(out / "best_model.zip"))
    if venv is not None:
        venv.save(str(out / "best_vecnormalize.pkl"))
    eval_cb.best_mean_reward = float(mean)
    rec.update(
        seconds=time.perf_counter() - t0,
        eval_mean_return=float(mean),
        expert_arc_samples=int(expert.arc_samples),
        seeds=[first, first + need - 1],
    )
    logger.info(
        f"train: cloned {spec['name']} in {rec['seconds']:.0f} s; eval return {mean:.2f} "
        f"(saved as the first best model)"
    )
    return rec


def train(
    algo: str,
    *,
    seed: int = 0,
    hyperparams: str | Path | None = None,
    out: str | Path | None = None,
    timesteps: int | None = None,
    n_envs: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    resume: bool = False,
    eval_freq: int = 100_000,
    eval_episodes: int = 32,
    checkpoint_freq: int = 250_000,
    progress_bar: bool = True,
    threads: int = 1,
    ship: str | None = None,
    ship_dir: str | Path | None = None,
    command: str | None = None,
    verbose: int = 0,
) -> dict[str, Any]:
    """Train ``algo`` on the task of the hyperparameter file (``PanelFlutterPullUp-v0``,
    ``PanelFlutterPullUpRandomized-v1`` or ``-v0``, ``PanelFlutterPullUpLanding-v0``); returns
    the run record (also ``run.json``). The EvalCallback, the best model and the recorded curve
    use the unshaped task return."""
    try:
        import stable_baselines3 as sb3
        import torch
        from stable_baselines3.common.callbacks import (
            BaseCallback,
            CallbackList,
            EvalCallback,
        )
        from stable_baselines3.common.utils import set_random_seed
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    except ImportError as exc:  # pragma: no cover
        raise ImportError("flutter-gym train needs the 'train' extra: pip install 'flutter_gym[train]'") from exc

    seed = integer("train: seed", seed, minimum=0)
    if ship is not None:
        check_ship_name(ship)  # before training, not after
    ship_to = (Path(ship_dir) if ship_dir is not None else default_ship_dir()) if ship else None  # fail before training
    env_id = hyperparams_env_id(hyperparams, algo)
    hp = load_hyperparams(algo, hyperparams, env_id)
    model_kwargs, run_cfg = split_hyperparams(hp)
    n_envs = int(n_envs if n_envs is not None else run_cfg.get("n_envs", 1))
    total = int(timesteps if timesteps is not None else float(run_cfg["n_timesteps"]))
    kwargs = task_kwargs(env_id)  # the version's registered defaults (e.g. the -v0 box)
    kwargs.update(run_cfg.get("env_kwargs") or {})
    kwargs.update(env_kwargs or {})
    check_training_seeds(env_id, seed, n_envs)  # names a validation or test seed
    validation = split_of(env_id).validation
    eval_episodes = integer("train: eval_episodes", eval_episodes, minimum=1)
    if eval_episodes > validation.size:
        raise InputError(
            f"train: eval_episodes={eval_episodes} exceeds the {validation.size} episodes of the "
            f"validation split of {env_id} (seeds {validation})"
        )
    run_dir = Path(out) if out is not None else RUNS_DIR / f"{algo}_s{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    ckpt_dir = run_dir / "checkpoints"
    torch.set_num_threads(max(1, int(threads)))
    set_random_seed(seed)
    logger.info(f"train: algo={algo} seed={seed} n_envs={n_envs} timesteps={total} out={run_dir}")

    shaping = _vec_wrappers(run_cfg.get("env_wrapper"))
    wrappers: list[tuple[Any, dict[str, Any]]] = []  # wrappers that change the actions, not the reward
    values = None
    if run_cfg.get("action_values") is not None:
        values = check_action_values(run_cfg["action_values"])
        if algo != "ppo":
            raise InputError(f"train: action_values (a categorical head) need --algo ppo, got {algo!r}")
        wrappers = wrappers + [(DiscreteActionsVecEnv, {"values": values})]
    expert_spec = _expert_spec(run_cfg.get("expert"), values)
    # the eval env gets a pass-through in place of each shaping wrapper: the same wrapper
    # depth (SB3's sync_envs_normalization walks both stacks together), no shaping
    eval_shaping: list[tuple[Any, dict[str, Any]]] = [(_pass_through, {}) for _ in shaping]
    # VecMonitor records the task's return: shaping (training only) goes on top of it
    lanes = make_sb3_vec_env(n_envs, seed=seed, env_id=env_id, **kwargs)
    env = _wrap(VecMonitor(_wrap(lanes, wrappers)), shaping)
    # the evaluation env has no shaping: "best" and every reported number are the task return;
    # it re-seeds at every reset, so each evaluation flies the same episodes
    eval_lanes = make_sb3_vec_env(min(eval_episodes, 32), seed=validation.start, reseed=True, env_id=env_id, **kwargs)
    eval_env = _wrap(VecMonitor(_wrap(eval_lanes, wrappers)), eval_shaping)
    repeat = run_cfg.get("action_repeat")
    if repeat is not None:
        repeat = check_action_repeat(repeat)
        env, eval_env = ActionRepeatVecEnv(env, repeat), ActionRepeatVecEnv(eval_env, repeat)
    frames = run_cfg.get("frame_stack")
    if frames:
        from stable_baselines3.common.vec_env import VecFrameStack

        frames = integer("train: frame_stack", frames, minimum=2)
        env, eval_env = VecFrameStack(env, frames), VecFrameStack(eval_env, frames)
    norm = run_cfg["normalize"]
    gamma = model_kwargs.get("gamma", 0.99)
    policy = model_kwargs.get("policy")
    if isinstance(policy, str) and policy in PACKAGE_POLICIES:
        needs, module = PACKAGE_POLICIES[policy]
        if algo != needs:
            raise InputError(f"train: policy {policy!r} is for --algo {needs}, got --algo {algo}")
        stacked = (model_kwargs.get("policy_kwargs") or {}).get("frames", 1)
        if stacked != (frames or 1):
            raise InputError(
                f"train: policy {policy!r} needs policy_kwargs frames equal to frame_stack "
                f"({frames or 1}), got frames={stacked!r}"
            )
        importlib.import_module(module)
    if ALGOS[algo] in CONTRIB_ALGOS:
        import sb3_contrib

        cls = getattr(sb3_contrib, ALGOS[algo])
    else:
        cls = getattr(sb3, ALGOS[algo])
    candidates = _checkpoints(ckpt_dir) if resume else []
    if resume and not candidates:
        logger.info(f"train: --resume: no checkpoint in {ckpt_dir}, starting fresh")
    base_env = env
    if norm is not False:
        eval_env = VecNormalize(
            eval_env,
            training=False,
            norm_reward=False,
            gamma=gamma,
            **{k: v for k, v in norm.items() if k != "norm_reward"},
        )
    noise = _action_noise(run_cfg)
    if noise is not None:
        model_kwargs["action_noise"] = noise
    latest = None
    model = None
    for ck, steps in candidates:  # newest first; a damaged one falls back to the previous
        try:
            env = base_env
            vn = ckpt_dir / f"model_vecnormalize_{steps}_steps.pkl"
            if norm is not False:
                env = (
                    VecNormalize.load(str(vn), base_env)
                    if vn.is_file()
                    else VecNormalize(base_env, gamma=gamma, **norm)
                )
            model = cls.load(str(ck), env=env, tensorboard_log=str(run_dir / "tb"), device="cpu")
            rb = ckpt_dir / f"model_replay_buffer_{steps}_steps.pkl"
            if rb.is_file() and hasattr(model, "load_replay_buffer"):
                model.load_replay_buffer(str(rb))
        except Exception as exc:
            msg = f"train: --resume: checkpoint {ck} is damaged ({type(exc).__name__}: {exc}); trying the previous one"
            warnings.warn(msg, stacklevel=2)
            logger.warning(msg)
            model = None
            continue
        latest = (ck, steps)
        logger.info(f"train: resumed from {ck} ({model.num_timesteps} steps)")
        break
    if model is None:
        if resume and candidates:
            logger.info("train: --resume: no loadable checkpoint, starting fresh")
        env = base_env if norm is False else VecNormalize(base_env, gamma=gamma, **norm)
        model = cls(
            env=env, seed=seed, tensorboard_log=str(run_dir / "tb"), device="cpu", verbose=verbose, **model_kwargs
        )
    state = _load_state(run_dir) if latest is not None else {}
    wall_before = float(state.get("wall_seconds", 0.0))

    t0 = time.perf_counter()
    stop: list[int] = []  # the signal that asked to stop

    def save_state() -> None:
        state.update(
            best_mean_reward=None if eval_cb.best_mean_reward == -float("inf") else eval_cb.best_mean_reward,
            wall_seconds=wall_before + time.perf_counter() - t0,
            timesteps=int(model.num_timesteps),
        )
        _save_state(run_dir, state)

    class SaveVecNormalizeOnBest(BaseCallback):
        def _on_step(self) -> bool:
            venv = self.model.get_vec_normalize_env()
            if venv is not None:
                _atomic_write(run_dir / "best_vecnormalize.pkl", lambda t: venv.save(str(t)))
            save_state()
            return True

    class AtomicCheckpoint(BaseCallback):
        """Checkpoints every ``freq`` calls (atomic files); stops training after a signal."""

        def __init__(self, freq: int) -> None:
            super().__init__()
            self.freq = freq

        def _on_step(self) -> bool:
            if self.n_calls % self.freq == 0:
                _save_checkpoint(self.model, ckpt_dir)
                save_state()
            return not stop

    n_eval = max(1, eval_freq // n_envs)
    eval_cb = EvalCallback(
        eval_env,
        n_eval_episodes=eval_episodes,
        eval_freq=n_eval,
        deterministic=True,
        best_model_save_path=str(run_dir),
        log_path=str(run_dir / "eval"),
        callback_on_new_best=SaveVecNormalizeOnBest(),
        verbose=verbose,
    )
    if latest is not None:
        _restore_eval_history(eval_cb, run_dir, latest[1], state)
    callbacks = CallbackList([AtomicCheckpoint(max(1, checkpoint_freq // n_envs)), eval_cb])
    bc_record = None
    if expert_spec is not None and latest is None:
        bc_record = _clone_expert(
            model,
            env,
            eval_env,
            eval_cb,
            expert_spec,
            kwargs,
            values,
            seed,
            n_envs,
            run_cfg.get("behaviour_cloning") or {},
            eval_episodes,
            run_dir,
        )
        save_state()
    elif expert_spec is not None and model.get_vec_normalize_env() is not None:
        model.get_vec_normalize_env().training = False  # resumed: keep the cloned statistics
    remaining = max(0, total - model.num_timesteps)
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, lambda signum, frame: stop.append(signum))
    try:
        model.learn(
            remaining,
            callback=callbacks,
            progress_bar=progress_bar,
            reset_num_timesteps=latest is None,
            tb_log_name=f"{algo}",
        )
    finally:
        for sig, old in handlers.items():
            signal.signal(sig, old)
    interrupted = signal.Signals(stop[0]).name if stop else None
    if interrupted:
        ck = _save_checkpoint(model, ckpt_dir)
        logger.info(f"train: {interrupted}: saved {ck} ({model.num_timesteps} steps)")
    else:
        _atomic_write(run_dir / "model.zip", lambda t: _save_zip(model, t))
        if model.get_vec_normalize_env() is not None:
            _atomic_write(run_dir / "vecnormalize.pkl", lambda t: model.get_vec_normalize_env().save(str(t)))
    save_state()
    wall = float(state["wall_seconds"])
    record = {
        "algo": ALGOS[algo],
        "env_id": env_id,
        "env_kwargs": kwargs,
        "frame_stack": frames or None,
        "action_repeat": repeat,
        "env_wrapper": run_cfg.get("env_wrapper"),
        "seed": seed,
        "n_envs": n_envs,
        "timesteps": int(model.num_timesteps),
        "wall_seconds": wall,
        "wall_seconds_this_run": time.perf_counter() - t0,
        "interrupted": interrupted,
        "threads": threads,
        "hyperparams": hp,
        "train_command": command or "flutter-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
        "out": str(run_dir),
        "resumed_from": str(latest[0]) if latest else None,
        "action_values": None if values is None else values.tolist(),
        "expert": expert_spec,
        "behaviour_cloning": bc_record,
    }
    if eval_cb.evaluations_timesteps:  # the whole curve, across resumes
        record["eval_curve"] = {
            "timesteps": [int(t) for t in eval_cb.evaluations_timesteps],
            "mean_return": [float(np.mean(np.asarray(r, dtype=np.float64))) for r in eval_cb.evaluations_results],
        }
        record["best_mean_return"] = float(eval_cb.best_mean_reward)
    _atomic_write(run_dir / "run.json", lambda t: t.write_text(json.dumps(record, indent=2, default=str)))
    if interrupted:
        logger.info(f"train: stopped by {interrupted} after {model.num_timesteps} steps; continue with --resume")
        return record
    logger.info(f"train: done, {model.num_timesteps} steps in {wall:.0f} s; saved {run_dir / 'model.zip'}")
    if ship:
        ship_policy(run_dir, ship, record, ship_to)
    return record


def check_ship_name(name: Any) -> str:
    """A ``--ship`` name: letters, digits, '_', '-', '.' (not '.' or '..'); ValueError otherwise."""
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name) or name in (".", ".."):
        raise InputError(f"train: --ship name must be letters, digits, '_', '-', '.', got {name!r}")
    return name


def ship_policy(run_dir: str | Path, name: str, record: dict[str, Any], policies_dir: str | Path | None = None) -> Path:
    """Copy a run's best model (else its final one) and VecNormalize into ``policies_dir``
    (default :func:`flutter_gym.paths.default_ship_dir`) as ``{name}.zip`` /
    ``{name}_vecnormalize.pkl`` and record it in ``manifest.json``."""
    check_ship_name(name)
    run_dir = Path(run_dir)
    dest = Path(policies_dir) if policies_dir is not None else default_ship_dir()
    dest.mkdir(parents=True, exist_ok=True)
    if (run_dir / "best_model.zip").is_file():
        src, vn = run_dir / "best_model.zip", run_dir / "best_vecnormalize.pkl"
    else:
        src, vn = run_dir / "model.zip", run_dir / "vecnormalize.pkl"
    shutil.copyfile(src, dest / f"{name}.zip")
    vn_name = None
    if vn.is_file():
        vn_name = f"{name}_vecnormalize.pkl"
        shutil.copyfile(vn, dest / vn_name)
    manifest_path = dest / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else []
    manifest = [m for m in manifest if m.get("file") != f"{name}.zip"]
    manifest.append(
        {
            "file": f"{name}.zip",
            "algo": record["algo"],
            "env_id": record["env_id"],
            "env_kwargs": record["env_kwargs"],
            "vecnormalize": vn_name,
            "train_command": record["train_command"],
            "seed": record["seed"],
            "flutter_gym_version": __version__,
            "train_env_wrapper": record.get("env_wrapper"),
            "timesteps": record["timesteps"],
            "wall_seconds": round(float(record["wall_seconds"]), 1),
            **({"frame_stack": record["frame_stack"]} if record.get("frame_stack") else {}),
            **({"action_repeat": record["action_repeat"]} if record.get("action_repeat") else {}),
            **({"action_values": record["action_values"]} if record.get("action_values") else {}),
            **({"expert": record["expert"]} if record.get("expert") else {}),
        }
    )
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")
    logger.info(f"train: shipped {dest / (name + '.zip')} (manifest {manifest_path})")
    return dest / f"{name}.zip"
