"""Learned (Stable-Baselines3) policies for the evaluation: loading a zip and its VecNormalize.

Safety: learned policies are SB3 zips and VecNormalize pickles. Both execute code when
loaded (pickle), so the evaluation loads only the files of the package's
``data/policies/manifest.json`` (shipped with the package) or paths the user names explicitly
(``--policy``, ``--policy-dir``). Never load such files from an untrusted source.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..params import PanelParams
from ..paths import policies_dir
from ..validation import InputError, check_action_values
from .episodes import ActionFn
from .labels import observes_of_kwargs

__all__ = [
    "SB3_ALGOS",
    "SB3_CONTRIB_ALGOS",
    "LearnedPolicy",
    "PolicyActions",
    "load_learned",
    "load_manifest",
    "load_named_zip",
    "load_run_model",
    "observation_kwargs",
    "policy_env_kwargs",
]

#: env kwargs that belong to the task (reward, windows) and are set by the evaluation, not
#: by a learned policy's training kwargs.
_TASK_KEYS = (
    "w_deflection",
    "w_chaos",
    "w_effort",
    "w_turn",
    "w_termination",
    "required_turn",
    "structural_limit",
    "start",
    "params",
    "maneuver_window",
    "coast_window",
    "n_min",
    "n_max",
    "onset_rate_limit",
    "tau_seconds",
    "dt",
)


@dataclass
class LearnedPolicy:
    """An SB3 model with the observation statistics of its VecNormalize (if any)."""

    name: str
    model: Any
    env_kwargs: dict[str, Any]
    obs_mean: np.ndarray | None = None
    obs_var: np.ndarray | None = None
    clip_obs: float = 10.0
    epsilon: float = 1e-8
    entry: dict[str, Any] = field(default_factory=dict)
    #: Box action of each index of a categorical policy (``DiscreteActionsVecEnv``), else None.
    action_values: np.ndarray | None = None

    def action_fn(self) -> ActionFn:
        """A batched ``action_fn(obs, k, tau)`` flying this policy as it was trained: its
        observation statistics, frame stack, recurrent state and decision rate
        (``action_repeat``); its state restarts at ``k == 0``."""
        return PolicyActions(self)

    def observes(self, env_kwargs: dict[str, Any], default_observation: str) -> str:
        """What the actor reads flying an env built with ``env_kwargs`` (``observes`` of
        :mod:`~flutter_gym.evaluation.labels`): the modal state or the sensors, and an
        appended context unless the actor is blind to it (``policy.hides_context``)."""
        observation = str(env_kwargs.get("observation", default_observation))
        blind = bool(getattr(self.model.policy, "hides_context", False))
        return observes_of_kwargs(observation, bool(env_kwargs.get("context_in_obs")) and not blind)


class PolicyActions:
    """The per-episode state of a learned policy in flight (see :meth:`LearnedPolicy.action_fn`)."""

    def __init__(self, pol: LearnedPolicy) -> None:
        self.pol = pol
        self.frames = int(pol.entry.get("frame_stack") or 1)
        self.repeat = int(pol.entry.get("action_repeat") or 1)
        self.recurrent = hasattr(pol.model.policy, "lstm_actor")
        self._stack: np.ndarray | None = None
        self._state: Any = None
        self._start: np.ndarray | None = None
        self._held: np.ndarray | None = None

    def __call__(self, obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        if k == 0:
            self._stack, self._state, self._held = None, None, None
            self._start = np.ones(obs.shape[0], dtype=bool)
        if k % self.repeat and self._held is not None:  # a held decision (action_repeat)
            return self._held
        self._held = self._decide(self._observe(obs))
        return self._held

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        if self.frames > 1:  # as SB3's VecFrameStack: zeros, newest frame last
            d = obs.shape[1]
            if self._stack is None:
                self._stack = np.zeros((obs.shape[0], d * self.frames), dtype=np.float32)
            self._stack[:, :-d] = self._stack[:, d:]
            self._stack[:, -d:] = obs
            obs = self._stack
        p = self.pol
        o = obs.astype(np.float32)
        if p.obs_mean is not None and p.obs_var is not None:
            o = np.clip((o - p.obs_mean) / np.sqrt(p.obs_var + p.epsilon), -p.clip_obs, p.clip_obs).astype(np.float32)
        return o

    def _decide(self, o: np.ndarray) -> np.ndarray:
        if self.recurrent:
            a, self._state = self.pol.model.predict(o, state=self._state, episode_start=self._start, deterministic=True)
            self._start = np.zeros_like(self._start)
        else:
            a, _ = self.pol.model.predict(o, deterministic=True)
        if self.pol.action_values is not None:
            return self.pol.action_values[np.asarray(a, dtype=np.int64).reshape(-1)]
        return np.asarray(a, dtype=np.float64).reshape(-1)


def _decode_env_kwargs(kw: dict[str, Any]) -> dict[str, Any]:
    out = dict(kw)
    if isinstance(out.get("params"), dict):
        out["params"] = PanelParams(**out["params"])
    if isinstance(out.get("sensor_points"), list):
        out["sensor_points"] = tuple(out["sensor_points"])
    return out


def _guess_algo(path: Path) -> str:
    """The SB3 class of a saved model from the parameter names in its ``data`` (no unpickling)."""
    with zipfile.ZipFile(path) as z:
        keys = set(json.loads(z.read("data")))
    if "clip_range" in keys and "n_epochs" in keys:
        return "PPO"
    if "policy_delay" in keys:
        return "TD3"
    if "target_entropy" in keys:
        return "SAC"
    if "n_steps" in keys and "gae_lambda" in keys:
        return "A2C"
    raise InputError(f"evaluate: cannot tell the SB3 algorithm of {str(path)!r}; name it in a manifest ('algo')")


def _run_record(path: Path) -> dict[str, Any]:
    """The ``run.json`` of ``flutter-gym train`` beside a zip ({} if there is none)."""
    run_json = path.parent / "run.json"
    return json.loads(run_json.read_text()) if run_json.is_file() else {}


def _refuse_missing_vecnormalize(path: Path, run: dict[str, Any]) -> None:
    """A zip whose run was trained with VecNormalize (its run record ``run``, or a pickle of
    ``flutter-gym train``'s names beside it) sees raw observations without its statistics
    and acts on garbage: ValueError naming the pickle to pass. Not loaded automatically --
    a pickle runs code, so the user names it."""
    trained_normalized = run.get("normalize", False) not in (False, None, "False")
    stem = path.stem
    names = (
        f"{stem}_vecnormalize.pkl",
        f"{stem.replace('model', 'vecnormalize')}.pkl",  # ship / run dir
        f"{stem.replace('model_', 'model_vecnormalize_', 1)}.pkl",
    )  # SB3 checkpoints
    beside = [path.parent / n for n in dict.fromkeys(names) if n != f"{stem}.pkl"]
    found = [str(c) for c in beside if c.is_file()]
    if trained_normalized or found:
        hint = f" (e.g. --policy {path}:{found[0]})" if found else ""
        raise InputError(
            f"evaluate: {str(path)!r} was trained with VecNormalize; name its pickle as "
            f"ZIP:VECNORMALIZE{hint}: without the observation statistics the policy acts "
            "on unscaled observations"
        )


#: Algorithm classes a manifest or ``--algo`` may name: Stable-Baselines3's, then sb3-contrib's.
SB3_ALGOS = ("A2C", "DDPG", "DQN", "PPO", "SAC", "TD3")
SB3_CONTRIB_ALGOS = ("ARS", "CrossQ", "MaskablePPO", "QRDQN", "RecurrentPPO", "TQC", "TRPO")


def _algo_class(algo: str) -> Any:
    """The SB3 / sb3-contrib class named ``algo`` (only names of :data:`SB3_ALGOS` and
    :data:`SB3_CONTRIB_ALGOS`; ValueError otherwise)."""
    if algo in SB3_ALGOS:
        import stable_baselines3 as sb3

        return getattr(sb3, algo)
    if algo in SB3_CONTRIB_ALGOS:
        try:
            import sb3_contrib
        except ImportError as exc:
            raise InputError(f"evaluate: algo {algo!r} needs sb3-contrib: pip install sb3-contrib") from exc
        return getattr(sb3_contrib, algo)
    raise InputError(f"evaluate: algo must be one of {list(SB3_ALGOS + SB3_CONTRIB_ALGOS)}, got {algo!r}")


def _inside(d: Path, name: Any, what: str) -> Path:
    """``d / name`` when it resolves (symbolic links too) inside ``d``; ValueError otherwise."""
    if not isinstance(name, str) or not name:
        raise InputError(f"evaluate: manifest {what} must be a file name relative to {str(d)!r}, got {name!r}")
    path = d / name
    root = d.resolve()
    if Path(name).is_absolute() or not path.resolve().is_relative_to(root) or path.resolve() == root:
        raise InputError(f"evaluate: manifest {what} must resolve inside {str(d)!r}, got {name!r}")
    return path


def load_learned(
    path: str | Path,
    vecnormalize: str | Path | None = None,
    name: str | None = None,
    algo: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    entry: dict[str, Any] | None = None,
) -> LearnedPolicy:
    """Load an SB3 zip (and its VecNormalize pickle) that the user named or the package ships.

    Warning: both files run code when unpickled; load them only from trusted sources."""
    try:
        from stable_baselines3.common.vec_env import VecNormalize
    except ImportError as exc:  # pragma: no cover
        raise ImportError("learned policies need the 'train' extra: pip install 'flutter_gym[train]'") from exc
    path = Path(path)
    if not path.is_file():
        raise InputError(f"evaluate: policy file {str(path)!r} does not exist")
    run = _run_record(path)
    if vecnormalize is None:
        _refuse_missing_vecnormalize(path, run)
    cls = _algo_class(algo if algo is not None else _guess_algo(path))
    model = cls.load(str(path), device="cpu")
    pol = LearnedPolicy(name or path.stem, model, dict(env_kwargs or {}), entry=dict(entry or {}))
    if getattr(model.action_space, "n", None) is not None:  # categorical head
        values = (entry or {}).get("action_values")
        if values is None:
            values = run.get("action_values")
        if values is None:
            raise InputError(
                f"evaluate: {str(path)!r} has a discrete action space; its action_values "
                "(manifest entry or run.json beside it) are missing"
            )
        pol.action_values = check_action_values(values)
        if len(pol.action_values) != model.action_space.n:
            raise InputError(f"evaluate: {str(path)!r} has {model.action_space.n} actions, action_values {values!r}")
    if vecnormalize is not None:
        vn_path = Path(vecnormalize)
        if not vn_path.is_file():
            raise InputError(f"evaluate: VecNormalize file {str(vn_path)!r} does not exist")
        with open(vn_path, "rb") as fh:
            vn = pickle.load(fh)
        if not isinstance(vn, VecNormalize):
            raise InputError(f"evaluate: {str(vn_path)!r} is not a VecNormalize pickle")
        if vn.norm_obs:
            rms = vn.obs_rms
            if isinstance(rms, dict):  # a Dict observation space: one RunningMeanStd per key
                raise InputError(f"evaluate: {str(vn_path)!r} normalizes a Dict observation; the env's is a Box")
            pol.obs_mean = np.asarray(rms.mean, dtype=np.float32)
            pol.obs_var = np.asarray(rms.var, dtype=np.float32)
            pol.clip_obs = float(vn.clip_obs)
            pol.epsilon = float(vn.epsilon)
    return pol


def load_run_model(
    run_dir: str | Path, model: str | Path, vecnormalize: str | Path | None = None, name: str | None = None
) -> LearnedPolicy:
    """A saved model of a ``flutter-gym train`` run directory (its best, final or a checkpoint
    zip), with the algorithm, env kwargs and decider settings of the run's ``run.json``
    (named ``name``, default the run directory's name)."""
    run_dir = Path(run_dir)
    rec = json.loads((run_dir / "run.json").read_text())
    entry = {
        "algo": rec["algo"],
        "env_id": rec["env_id"],
        "frame_stack": rec.get("frame_stack"),
        "action_repeat": rec.get("action_repeat"),
        "action_values": rec.get("action_values"),
        "file": str(model),
        "seed": rec["seed"],
        **({"residual": rec["residual"]} if rec.get("residual") else {}),
    }
    return load_learned(
        model,
        vecnormalize,
        name=name or run_dir.name,
        algo=rec["algo"],
        env_kwargs=dict(rec.get("env_kwargs") or {}),
        entry=entry,
    )


def load_named_zip(path: str | Path, vecnormalize: str | Path | None = None) -> LearnedPolicy:
    """A zip the user named (``--policy ZIP[:VECNORMALIZE]``). Inside a ``flutter-gym train``
    run directory (``run.json`` beside the zip, or one level up for a checkpoint) it flies as
    the run trained it: the run's algorithm, env kwargs (e.g. a sensor observation), frame
    stack, action repeat and discrete action values; named after the run (and the zip, unless
    it is the run's ``best_model.zip``). Elsewhere it loads as a bare zip."""
    p = Path(path)
    for d in (p.parent, p.parent.parent):
        if (d / "run.json").is_file():
            name = d.name if p.name == "best_model.zip" else f"{d.name}/{p.stem}"
            return load_run_model(d, p, vecnormalize, name=name)
    return load_learned(p, vecnormalize)


def load_manifest(policy_dir: str | Path | None = None) -> list[LearnedPolicy]:
    """Every policy of ``policy_dir/manifest.json`` (default: the shipped policies)."""
    d = Path(policy_dir) if policy_dir is not None else policies_dir()
    mf = d / "manifest.json"
    if not mf.is_file():
        if policy_dir is not None:
            raise InputError(f"evaluate: {str(mf)!r} does not exist")
        return []
    try:
        entries = json.loads(mf.read_text())
    except ValueError as exc:
        raise InputError(f"evaluate: {str(mf)!r} is not valid JSON ({exc})") from None
    if not isinstance(entries, list):
        raise InputError(f"evaluate: {str(mf)!r} must hold a list of policies")  # noqa: TRY004 - file content
    out = []
    for e in entries:
        if not isinstance(e, dict):
            raise InputError(f"evaluate: manifest entries must be objects, got {e!r}")
        for key in ("file", "algo", "env_id", "env_kwargs", "vecnormalize", "train_command", "seed"):
            if key not in e:
                raise InputError(f"evaluate: manifest entry {e!r} lacks {key!r}")
        f = _inside(d, e["file"], "file")
        vn = _inside(d, e["vecnormalize"], "vecnormalize") if e["vecnormalize"] else None
        _algo_class(e["algo"])  # whitelisted before anything is unpickled
        out.append(
            load_learned(f, vn, name=f.stem, algo=e["algo"], env_kwargs=_decode_env_kwargs(e["env_kwargs"]), entry=e)
        )
    return out


#: Training kwargs that shape only a policy's observation (its layout), not the task it is judged on.
OBSERVATION_KEYS = ("context_in_obs", "observation")


def observation_kwargs(policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The part of a policy's training kwargs that shapes its observation: the lanes it flies
    in on a task's own episodes need these, and none of its reward weights, noise or ranges."""
    return {k: v for k, v in policy_kwargs.items() if k in OBSERVATION_KEYS}


def policy_env_kwargs(task: dict[str, Any], policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The evaluation task with a learned policy's observation-side options."""
    kw = dict(task)
    for k, v in policy_kwargs.items():
        if k not in _TASK_KEYS:
            kw[k] = v
    return kw
