"""DAgger with MPC labels: distil a privileged landing MPC into a sensor-only SB3 policy.

The teacher (:mod:`flutter_gym.controllers.landing_mpc`, by default the oracle MPC: true
panel state and true ``lam``) flies or watches a batch of episodes of
``PanelFlutterPullUpLanding-v0`` in one native vector env, replanning for every lane in one
batched rollout. The student sees only what a policy of the task sees: a stack of the last
``frames`` sensor observations (SB3's ``VecFrameStack`` convention: zeros before the first,
newest last), scaled by frozen observation statistics (a ``VecNormalize`` pickle). It is the
mean of an SB3 PPO ``MlpPolicy``, fitted by least squares to the teacher's labels:

1. DAgger iteration 0: the teacher flies every lane (behaviour cloning data);
2. iterations 1, 2, ...: each step the student's action is flown, or the teacher's with
   probability ``beta`` (``beta`` of round r is ``beta0 ** r``); the teacher labels every
   state visited (Ross, Gordon & Bagnell 2011). The data of all rounds is kept and the fit
   resumed.

The label is the teacher's load-factor command saturated to ``label_margin`` of the current
load factor, ``n + clip(n_cmd - n, -m, m)``, and ``n - m`` where the teacher flies level: a
command further than one step's g-onset change from ``n`` acts the same whatever its value,
so the saturation keeps the least-squares fit off averages of far-apart commands, and a
level command lands below ``n_min`` (clipped to exactly level flight). Only the maneuver
window's steps are labelled (the env flies level afterwards).

After each round the student flies the validation episodes alone; the best round by landing
fraction is kept as ``best_model.zip`` + ``best_vecnormalize.pkl``. Every round saves the
data, the model and ``distill_state.json``; a rerun with the same ``--out`` resumes after the
last finished round. Run::

    NUMBA_NUM_THREADS=1 python -m flutter_gym.training.distill --out runs/landing_dagger
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pickle
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..controllers import landing_mpc
from ..envs import make_sb3_vec_env
from ..envs.landing import PanelFlutterPullUpLandingVectorEnv
from ..envs.registration import LANDING_ENV_ID
from ..evaluation.landing_learned import FrameStack, fly_student
from ..evaluation.landing_references import note_landings
from ..kernels.layout import ST_PROGRESS
from ..paths import EVAL_SEED_BASE
from ..validation import InputError, integer, positive
from .wrappers import DiscreteActionsVecEnv

__all__ = [
    "TEACHERS",
    "DistillConfig",
    "FrameStack",
    "distill",
    "label_commands",
    "main",
    "mixed_rollout",
    "normalizer",
]

#: Teachers the pipeline can ask: factory names of :mod:`flutter_gym.controllers.landing_mpc`.
TEACHERS = ("oracle_mpc", "robust_mpc")
#: First training seed of the distillation (inside the train split, below the grid search's).
TRAIN_SEED_BASE = 10_000


@dataclass(frozen=True)
class DistillConfig:
    """Settings of :func:`distill` (episodes per round, the student's memory and fit)."""

    teacher: str = "oracle_mpc"
    teacher_plans: int = 128
    teacher_replan: float = 1.0
    frames: int = 30
    first_episodes: int = 128
    episodes: int = 96
    rounds: int = 5
    beta0: float = 0.3
    label_margin: float = 0.3
    epochs: int = 30
    later_epochs: int = 10
    batch_size: int = 512
    lr: float = 1e-3
    net_arch: tuple[int, ...] = (256, 256)
    log_std_init: float = -2.0
    var_floor: float = 1e-2
    validation_episodes: int = 64
    train_seed: int = TRAIN_SEED_BASE
    validation_seed: int = EVAL_SEED_BASE
    seed: int = 0
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    #: load factors of a categorical student (empty: a Gaussian one); the teacher's plans
    #: then command only these values
    command_grid: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.teacher not in TEACHERS:
            raise InputError(f"DistillConfig: teacher must be one of {TEACHERS}, got {self.teacher!r}")
        for name in (
            "teacher_plans",
            "frames",
            "first_episodes",
            "episodes",
            "epochs",
            "batch_size",
            "validation_episodes",
        ):
            integer(f"DistillConfig: {name}", getattr(self, name), minimum=1)
        integer("DistillConfig: rounds", self.rounds, minimum=0)
        integer("DistillConfig: later_epochs", self.later_epochs, minimum=0)
        for name in ("train_seed", "validation_seed", "seed"):
            integer(f"DistillConfig: {name}", getattr(self, name), minimum=0)
        if not 0.0 <= self.beta0 <= 1.0:
            raise InputError(f"DistillConfig: beta0 must be in [0, 1], got {self.beta0!r}")
        for name in ("label_margin", "lr", "var_floor", "teacher_replan"):
            positive(f"DistillConfig: {name}", getattr(self, name))
        if not self.net_arch or any(int(h) < 1 for h in self.net_arch):
            raise InputError(f"DistillConfig: net_arch must be a non-empty tuple of widths >= 1, got {self.net_arch!r}")
        train = range(self.train_seed, self.train_seed + self.first_episodes + self.rounds * self.episodes)
        val = range(self.validation_seed, self.validation_seed + self.validation_episodes)
        if train.start < val.stop and val.start < train.stop:
            raise InputError(
                f"DistillConfig: training seeds {train.start}..{train.stop - 1} overlap the validation "
                f"seeds {val.start}..{val.stop - 1}"
            )

    def action_values(self) -> np.ndarray | None:
        """Box actions of the categorical student's classes (None for a Gaussian student)."""
        if not self.command_grid:
            return None
        cfg = PanelFlutterPullUpLandingVectorEnv(1, **self.kwargs()).cfg
        n = np.asarray(sorted(set(float(v) for v in self.command_grid)))
        if n[0] != cfg.n_min or n[-1] > cfg.n_max:
            raise InputError(
                f"DistillConfig: command_grid must start at n_min={cfg.n_min} (level flight) and stay "
                f"within n_max={cfg.n_max}, got {self.command_grid!r}"
            )
        return cfg.action_of(n)

    def round_seeds(self, r: int) -> list[int]:
        """The training episodes of round ``r`` (disjoint across rounds)."""
        if r == 0:
            return list(range(self.train_seed, self.train_seed + self.first_episodes))
        lo = self.train_seed + self.first_episodes + (r - 1) * self.episodes
        return list(range(lo, lo + self.episodes))

    def beta(self, r: int) -> float:
        """Probability that the teacher's action is flown at a step of round ``r``."""
        return 1.0 if r == 0 else self.beta0**r

    def kwargs(self) -> dict[str, Any]:
        return dict(self.env_kwargs)


def label_commands(cmd: np.ndarray, n: np.ndarray, cfg: Any, margin: float) -> np.ndarray:
    """Box actions labelling teacher commands ``cmd`` at load factors ``n`` (module docstring)."""
    n_lab = n + np.clip(cmd - n, -margin, margin)
    n_lab = np.where(cmd <= cfg.n_min + 1e-12, n - margin, n_lab)
    return cfg.action_of(n_lab).astype(np.float32)


def _teacher(cfg: Any, conf: DistillConfig) -> Any:
    settings = dataclasses.replace(landing_mpc.MPCSettings(), plans=conf.teacher_plans, replan=conf.teacher_replan)
    teacher = getattr(landing_mpc, conf.teacher)(cfg, settings)
    if conf.command_grid:
        snap_plans(teacher, np.asarray(sorted(set(float(v) for v in conf.command_grid))))
    return teacher


def snap_plans(teacher: Any, grid: np.ndarray) -> None:
    """Make a :class:`~flutter_gym.controllers.landing_mpc.LandingMPC` sample only plans whose
    two commands are values of ``grid`` (nearest; its level flight is ``grid[0] = n_min``)."""
    sample = teacher._sample

    def snapped(active: np.ndarray, k: int, n: np.ndarray, j_now: np.ndarray) -> np.ndarray:
        plans = sample(active, k, n, j_now)
        for i in (1, 3):
            plans[..., i] = grid[np.abs(plans[..., i][..., None] - grid).argmin(-1)]
        return plans

    teacher._sample = snapped


def mixed_rollout(
    teacher: Any,
    student: Any,
    seeds: list[int],
    frames: int,
    beta: float,
    margin: float,
    rng: np.random.Generator,
    env_kwargs: dict[str, Any] | None = None,
    venv: Any = None,
    values: np.ndarray | None = None,
) -> dict[str, Any]:
    """Fly ``seeds``: each step the teacher's action with probability ``beta`` (``student``
    None: always), else ``student(stack) -> actions``. Returns the stacked observations and
    labels of the maneuver window's steps (with ``values``, the Box actions of a categorical
    student: the index of the teacher's action among them) and the episodes' landed and
    turn-met flags."""
    b = len(seeds)
    if venv is None:
        venv = PanelFlutterPullUpLandingVectorEnv(b, **dict(env_kwargs or {}))
    cfg, core = venv.cfg, venv.core
    obs, _ = venv.reset(seed=[int(s) for s in seeds])
    teacher.reset(venv)
    stack = FrameStack(b, obs.shape[1], frames)
    xs, ys = [], []
    landed = np.zeros(b, dtype=bool)
    alive = np.ones(b, dtype=bool)
    for k in range(cfg.episode_steps):
        s = stack.push(obs)
        a_t = np.asarray(teacher.act(obs, k, k * cfg.control_interval), dtype=np.float32)
        if k < cfg.maneuver_steps:
            xs.append(s[alive].copy())
            if values is None:
                ys.append(label_commands(np.asarray(teacher.cmd, dtype=float), core.nload.copy(), cfg, margin)[alive])
            else:
                idx = np.abs(a_t[:, None] - values[None, :]).argmin(1)
                if not np.allclose(values[idx], a_t, atol=1e-6):
                    raise InputError(f"mixed_rollout: the teacher's actions {a_t} are not among values {values}")
                ys.append(idx[alive].astype(np.float32))
        if student is None or beta >= 1.0:
            act = a_t
        else:
            act = np.asarray(student(s), dtype=np.float32).reshape(b)
            take = rng.random(b) < beta
            act = np.where(take, a_t, act)
        obs, _, term, trunc, info = venv.step(act.reshape(b, 1))
        alive &= ~note_landings(info, alive, term, trunc, landed)
        if not alive.any():
            break
    turn = core.stats[:, ST_PROGRESS] >= 1.0
    return {"obs": np.concatenate(xs), "act": np.concatenate(ys)[:, None], "landed": landed, "turn_met": turn}


# ---- the student (SB3) -------------------------------------------------------------------


def _sb3_env(frames: int, env_kwargs: dict[str, Any], values: np.ndarray | None = None) -> Any:
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    venv = make_sb3_vec_env(1, seed=0, env_id=LANDING_ENV_ID, **env_kwargs)
    if values is not None:
        venv = DiscreteActionsVecEnv(venv, values)
    return VecNormalize(VecFrameStack(venv, frames), norm_obs=True, norm_reward=False, training=False)


def new_student(conf: DistillConfig) -> tuple[Any, Any]:
    """A PPO ``MlpPolicy`` on the frame-stacked task and its (frozen) ``VecNormalize``."""
    from stable_baselines3 import PPO

    values = conf.action_values()
    vn = _sb3_env(conf.frames, conf.kwargs(), values)
    arch = [int(h) for h in conf.net_arch]
    kw: dict[str, Any] = {"net_arch": {"pi": arch, "vf": arch}}
    if values is None:
        kw["log_std_init"] = conf.log_std_init
    model = PPO("MlpPolicy", vn, seed=conf.seed, device="cpu", verbose=0, policy_kwargs=kw)
    setattr(model, "action_values", values)  # noqa: B010 - not an attribute SB3 declares
    return model, vn


def set_statistics(vn: Any, obs: np.ndarray, var_floor: float) -> None:
    """Freeze ``vn``'s observation statistics at those of ``obs`` (variance floored)."""
    vn.obs_rms.mean = obs.mean(0).astype(np.float64)
    vn.obs_rms.var = np.maximum(obs.var(0), var_floor).astype(np.float64)
    vn.obs_rms.count = float(len(obs))


def normalizer(vn: Any) -> Any:
    """``obs -> scaled obs`` with ``vn``'s statistics in float32, the arithmetic of
    :class:`~flutter_gym.evaluation.learned.PolicyActions`."""
    mean = np.asarray(vn.obs_rms.mean, dtype=np.float32)
    var = np.asarray(vn.obs_rms.var, dtype=np.float32)
    clip, eps = float(vn.clip_obs), float(vn.epsilon)

    def scale(obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        return np.clip((o - mean) / np.sqrt(var + eps), -clip, clip).astype(np.float32)

    return scale


def student_fn(model: Any, vn: Any) -> Any:
    """``stack -> Box actions`` of the student (deterministic, as the evaluation flies it)."""
    scale = normalizer(vn)

    values = getattr(model, "action_values", None)

    def act(stack: np.ndarray) -> np.ndarray:
        a, _ = model.predict(scale(stack), deterministic=True)
        if values is not None:
            return values[np.asarray(a, dtype=np.int64).reshape(-1)]
        return np.asarray(a, dtype=np.float64).reshape(-1)

    return act


def fit(
    model: Any, vn: Any, obs: np.ndarray, act: np.ndarray, epochs: int, lr: float, batch_size: int, seed: int
) -> float:
    """Least squares of the policy's mean on ``act``; returns the last epoch's mean loss."""
    import torch

    torch.manual_seed(seed)
    policy = model.policy
    x = torch.as_tensor(normalizer(vn)(obs))
    discrete = getattr(model, "action_values", None) is not None
    y = torch.as_tensor(act[:, 0].astype(np.int64)) if discrete else torch.as_tensor(act)
    params = [p for name, p in policy.named_parameters() if "value" not in name and "log_std" not in name]
    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(epochs, 1))
    loss = torch.zeros(())
    n = len(x)
    for _ in range(epochs):
        perm = torch.randperm(n)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = perm[i : i + batch_size]
            dist = policy.get_distribution(x[idx]).distribution
            if discrete:
                loss = torch.nn.functional.cross_entropy(dist.logits, y[idx])
            else:
                loss = torch.mean((dist.mean - y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        sched.step()
        last = total / n
    return float(last) if epochs else float("nan")


def validate(model: Any, vn: Any, conf: DistillConfig) -> dict[str, float]:
    """The student alone on the validation episodes: landing and turn-met fractions."""

    seeds = list(range(conf.validation_seed, conf.validation_seed + conf.validation_episodes))
    res = fly_student(student_fn(model, vn), conf.frames, seeds, conf.kwargs())
    return {
        "landing_fraction": float(np.mean(res.landed)),
        "turn_met_fraction": float(np.mean(res.turn_met)),
        "mean_return": float(np.mean(res.returns)),
    }


# ---- the loop: save as it goes, resume, keep the best -------------------------------------


def _atomic_json(path: Path, data: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n")
    os.replace(tmp, path)


def _save(model: Any, vn: Any, out: Path, stem: str) -> None:
    model.save(str(out / f"{stem}_model.tmp.zip"))
    os.replace(out / f"{stem}_model.tmp.zip", out / f"{stem}_model.zip" if stem != "final" else out / "model.zip")
    name = f"{stem}_vecnormalize.pkl" if stem != "final" else "vecnormalize.pkl"
    vn.save(str(out / (name + ".tmp")))
    os.replace(out / (name + ".tmp"), out / name)


def _write_run(out: Path, conf: DistillConfig, state: dict[str, Any], command: str) -> None:
    """``run.json``: what the evaluation loader and the manifest need, and the rounds so far."""
    episodes = conf.first_episodes + conf.episodes * (len(state["rounds"]) - 1) if state["rounds"] else 0
    run = {
        "algo": "PPO",
        "env_id": LANDING_ENV_ID,
        "env_kwargs": conf.kwargs(),
        "frame_stack": conf.frames,
        "action_repeat": 1,
        "seed": conf.seed,
        "command": state.get("command") or command,
        "normalize": True,
        "method": f"DAgger with MPC labels (teacher {conf.teacher}, privileged: true state"
        f"{' and lam' if conf.teacher == 'oracle_mpc' else ''})",
        "episodes": episodes,
        "timesteps": episodes * 500,
        "rounds": state["rounds"],
        "best_round": state["best"]["round"] if state["best"] else None,
        "wall_seconds": state["wall_seconds"],
    }
    values = conf.action_values()
    if values is not None:
        run["action_values"] = values.tolist()
    _atomic_json(out / "run.json", run)


def distill(conf: DistillConfig, out: str | Path, command: str = "", log: Any = print) -> dict[str, Any]:
    """Run (or resume) the DAgger loop of the module docstring into ``out``."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state_path = out / "distill_state.json"
    conf_dict = {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(conf).items()}
    state: dict[str, Any] = {"config": conf_dict, "rounds": [], "best": None, "wall_seconds": 0.0}
    model, vn = new_student(conf)
    data: dict[str, np.ndarray] = {}
    if state_path.is_file():
        old = json.loads(state_path.read_text())
        same = {k: v for k, v in json.loads(json.dumps(conf_dict)).items() if k != "rounds"}
        defaults = json.loads(json.dumps(dataclasses.asdict(DistillConfig()), default=list))
        was = {**defaults, **old["config"]}  # a setting added since that run: its default
        if {k: v for k, v in was.items() if k != "rounds"} != same:
            raise InputError(
                f"distill: {str(out)!r} holds a run with other settings (only --rounds may change on "
                "resume); use a new --out"
            )
        state = old
        state["config"] = conf_dict
        if state["rounds"]:
            model = PPO.load(str(out / "model.zip"), env=vn, device="cpu")
            setattr(model, "action_values", conf.action_values())  # noqa: B010
            with np.load(out / "data.npz") as z:
                data = {"obs": z["obs"], "act": z["act"]}

            with open(out / "vecnormalize.pkl", "rb") as fh:
                vn.obs_rms = pickle.load(fh).obs_rms
            log(f"distill: resuming after round {len(state['rounds']) - 1}")
    rng = np.random.default_rng([conf.seed, len(state["rounds"])])
    for r in range(len(state["rounds"]), conf.rounds + 1):
        t0 = time.perf_counter()
        venv = PanelFlutterPullUpLandingVectorEnv(len(conf.round_seeds(r)), **conf.kwargs())
        teacher = _teacher(venv.cfg, conf)
        student = None if r == 0 else student_fn(model, vn)
        roll = mixed_rollout(
            teacher,
            student,
            conf.round_seeds(r),
            conf.frames,
            conf.beta(r),
            conf.label_margin,
            rng,
            venv=venv,
            values=conf.action_values(),
        )
        t_roll = time.perf_counter() - t0
        if r == 0:
            set_statistics(vn, roll["obs"], conf.var_floor)
            data = {"obs": roll["obs"], "act": roll["act"]}
        else:
            data = {key: np.concatenate([data[key], roll[key]]) for key in ("obs", "act")}
        epochs = conf.epochs if r == 0 else conf.later_epochs
        lr = conf.lr if r == 0 else conf.lr * 0.5
        loss = fit(model, vn, data["obs"], data["act"], epochs, lr, conf.batch_size, conf.seed + r)
        val = validate(model, vn, conf)
        wall = time.perf_counter() - t0
        row = {
            "round": r,
            "beta": conf.beta(r),
            "seeds": [conf.round_seeds(r)[0], conf.round_seeds(r)[-1]],
            "samples": int(len(data["obs"])),
            "loss": loss,
            "flown_landing_fraction": float(roll["landed"].mean()),
            "flown_turn_met_fraction": float(roll["turn_met"].mean()),
            "validation": val,
            "rollout_seconds": t_roll,
            "seconds": wall,
        }
        np.savez(out / "data.tmp.npz", obs=data["obs"], act=data["act"])
        os.replace(out / "data.tmp.npz", out / "data.npz")
        _save(model, vn, out, "final")
        best = state["best"]
        if best is None or val["landing_fraction"] > best["validation"]["landing_fraction"]:
            _save(model, vn, out, "best")
            state["best"] = row
        state["rounds"].append(row)
        state["wall_seconds"] += wall
        state.setdefault("command", command)
        _atomic_json(state_path, state)
        _write_run(out, conf, state, command)
        log(
            f"distill: round {r} beta {conf.beta(r):.3f}: {row['samples']} samples, loss {loss:.5f}, flown landed "
            f"{row['flown_landing_fraction']:.3f}, validation landed {val['landing_fraction']:.3f} turn "
            f"{val['turn_met_fraction']:.3f} ({wall:.0f} s, rollout {t_roll:.0f} s)"
        )
    _write_run(out, conf, state, command)
    return state


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m flutter_gym.training.distill", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    d = DistillConfig()
    for f in dataclasses.fields(DistillConfig):
        if f.name in ("env_kwargs", "net_arch", "command_grid"):
            continue
        ap.add_argument("--" + f.name.replace("_", "-"), type=type(getattr(d, f.name)), default=getattr(d, f.name))
    ap.add_argument("--net-arch", type=int, nargs="+", default=list(d.net_arch))
    ap.add_argument(
        "--command-grid",
        type=float,
        nargs="*",
        default=[],
        help="load factors of a categorical student (its teacher commands only these)",
    )
    ap.add_argument("--window", type=float, default=None, help="the task's maneuver window (default: the env's)")
    ap.add_argument(
        "--env-kwargs",
        type=json.loads,
        default={},
        help='more task kwargs as JSON, e.g. \'{"observation": "full"}\' (a diagnostic)',
    )
    args = ap.parse_args(argv)
    kw = {f.name: getattr(args, f.name) for f in dataclasses.fields(DistillConfig) if f.name != "env_kwargs"}
    kw["net_arch"] = tuple(args.net_arch)
    kw["command_grid"] = tuple(args.command_grid)
    env_kwargs = dict(args.env_kwargs) | ({"window": args.window} if args.window is not None else {})
    kw["env_kwargs"] = tuple(sorted(env_kwargs.items()))
    conf = DistillConfig(**kw)
    cmd = " ".join(shlex.quote(a) for a in ["python", "-m", "flutter_gym.training.distill", *(argv or sys.argv[1:])])
    distill(conf, args.out, command=cmd)


if __name__ == "__main__":
    main()
