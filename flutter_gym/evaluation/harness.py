"""The evaluation harness behind ``flutter-gym evaluate``.

Every policy (scripted family best members, shipped learned policies) flies the same K
episodes: lane i starts where ``PanelFlutterPullUp-v0`` reset with seed ``seed + i`` starts
(same generator, same start state), and all lanes of a policy are stepped by the env's own
compiled batch kernel (:class:`flutter_gym.envs.core.BatchCore`, the one the scalar env, the
vector env and the SB3 adapter call), so the returns are the env's returns.

Per episode: the return; turn met (``J/J_req >= 1`` at the end of the maneuver window);
*ended on the small limit cycle* -- the final panel state is flown on (the load factor
ramped back to 1 at the g-onset limit, then level flight) for ``level_time`` tau with
:func:`flutter_gym.simulate` (all lanes in one batch) and the amplitude ``max |w/h|`` over the
last 5 tau is compared with ``SMALL_LCO_THRESHOLD`` = 0.5 (the small cycle's is 0.365, the
large one's 0.641); the fraction of control steps whose online chaos estimate (the env's
Lyapunov EMA) exceeds ``CHAOS_THRESHOLD`` = 0.3 1/tau (limit cycles stay within -0.4 ..
+0.23), counted after the EMA's 5-tau warm-up; max ``|w/h|``; fatigue damage of the episode's sensor history (0.01 tau records) by
rainflow counting and Miner's rule (:mod:`flutter_gym.evaluation.fatigue`).

Safety: learned policies are SB3 zips and VecNormalize pickles. Both execute code when
loaded (pickle), so the harness loads only the files of the package's ``data/policies/manifest.json``
(shipped with the package) or paths the user names explicitly (``--policy``,
``--policy-dir``). Never load such files from an untrusted source.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .fatigue import DEFAULT_SN, miner_damage, stress_per_unit_w
from .scripted import ScriptedPolicy, load_best
from ..kernels import layout as L
from ..paths import EVAL_SEED_BASE, GRID_SEED_BASE, HELDOUT_SEED_BASE, RUNS_DIR, policies_dir
from .train import ENV_ID

__all__ = [
    "CHAOS_THRESHOLD",
    "LEVEL_TIME",
    "SMALL_LCO_THRESHOLD",
    "EpisodeBatch",
    "LearnedPolicy",
    "add_evaluate_arguments",
    "evaluate",
    "evaluate_scripted_batch",
    "load_learned",
    "run_episodes",
    "small_lco_amplitude",
    "summarize",
]

SMALL_LCO_THRESHOLD = 0.5
CHAOS_THRESHOLD = 0.3
LEVEL_TIME = 30.0
#: The chaos estimate is an EMA started at 0 with a 5 tau window: steps before this tau are
#: not counted in the chaotic-time fraction.
CHAOS_WARMUP = 5.0
#: env kwargs that belong to the task (reward, windows) and are set by the evaluation, not
#: by a learned policy's training kwargs.
_TASK_KEYS = ("w_deflection", "w_chaos", "w_effort", "w_turn", "w_termination", "required_turn",
              "structural_limit", "start", "params", "maneuver_window", "coast_window", "n_min", "n_max",
              "onset_rate_limit", "tau_seconds", "dt")

ActionFn = Callable[[np.ndarray, int, float], np.ndarray]


@dataclass
class EpisodeBatch:
    """Per-lane results of one policy on B episodes."""

    seeds: list[int]
    returns: np.ndarray          # (B,)
    turn_progress: np.ndarray    # (B,) J/J_req at the end of the maneuver window
    terminated: np.ndarray       # (B,) bool
    final_state: np.ndarray      # (B, 2N)
    final_load: np.ndarray       # (B,)
    load_factor: np.ndarray      # (B, steps) load factor at the end of each control step
    w: np.ndarray                # (B, steps * records) sensor w/h, NaN after termination
    chaos: np.ndarray            # (B, steps) online Lyapunov EMA
    t_w: np.ndarray              # (steps * records,)
    t_step: np.ndarray           # (steps,)
    small_amplitude: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (B,)
    damage: np.ndarray = field(default_factory=lambda: np.zeros(0))           # (B,)


def _start_states(cfg: Any, seeds: list[int]) -> np.ndarray:
    from gymnasium.utils import seeding

    from ..envs.core import start_state

    return np.stack([start_state(cfg, seeding.np_random(int(s))[0]) for s in seeds])


class EpisodeRecorder:
    """Per-lane records of B episodes stepped by a :class:`~flutter_gym.envs.core.BatchCore`,
    each lane up to its termination: return, turn progress at the end of the maneuver window,
    load factor, command, sensor w, chaos estimate, final state and load factor."""

    def __init__(self, cfg: Any, core: Any, x0: np.ndarray) -> None:
        b, steps, nrec = core.num, cfg.episode_steps, core.n_rec
        self.cfg, self.core = cfg, core
        self.ret = np.zeros(b)
        self.alive = np.ones(b, dtype=bool)
        self.terminated = np.zeros(b, dtype=bool)
        self.prog = np.zeros(b)
        self.load = np.full((b, steps), np.nan)
        self.cmd = np.full((b, steps), np.nan)
        self.w = np.full((b, steps * nrec), np.nan)
        self.chaos = np.full((b, steps), np.nan)
        self.final_x = np.array(x0, dtype=float)
        self.final_n = np.ones(b)

    def record(self, k: int) -> None:
        """Record control step k, just flown by the core."""
        core, alive, man = self.core, self.alive, self.cfg.maneuver_steps
        st, nrec = core.stats, core.n_rec
        self.ret += np.where(alive, st[:, L.ST_REWARD], 0.0)
        self.load[alive, k] = core.nload[alive]
        self.cmd[alive, k] = st[alive, L.ST_NCMD]
        self.w[alive, k * nrec:(k + 1) * nrec] = core.wrec[alive, :, 0]
        self.chaos[alive, k] = core.book[alive, L.BOOK_CHAOS]
        self.final_x[alive] = core.x[alive]
        self.final_n[alive] = core.nload[alive]
        if k == man - 1:
            self.prog = np.where(alive, st[:, L.ST_PROGRESS], self.prog)
        term = alive & (st[:, L.ST_TERMINATED] > 0.5)
        if k < man - 1:
            self.prog = np.where(term, st[:, L.ST_PROGRESS], self.prog)
        self.terminated |= term
        self.alive &= ~term


def chaotic_time_fraction(chaos: np.ndarray, t_step: np.ndarray) -> np.ndarray:
    """Per lane, the fraction of the recorded control steps after the chaos estimate's
    warm-up whose Lyapunov EMA exceeds ``CHAOS_THRESHOLD`` (steps after termination, NaN,
    do not count)."""
    c = chaos[:, t_step > CHAOS_WARMUP]
    return np.nanmean(np.where(np.isnan(c), np.nan, c > CHAOS_THRESHOLD), axis=1)


def run_episodes(action_fn: ActionFn, seeds: list[int], env_kwargs: dict[str, Any] | None = None,
                 level_time: float = LEVEL_TIME, x0: np.ndarray | None = None) -> EpisodeBatch:
    """Fly one episode per seed with ``action_fn(obs (B, d) float32, k, tau) -> actions (B,)``."""
    from ..envs.core import BatchCore
    from ..envs.panel_env import parse_config

    cfg = parse_config(dict(env_kwargs or {}))
    b = len(seeds)
    core = BatchCore(cfg, b)
    starts = _start_states(cfg, seeds) if x0 is None else np.asarray(x0, dtype=float)
    for i in range(b):
        core.reset_lane(i, starts[i])
    rec = EpisodeRecorder(cfg, core, starts)
    for k in range(cfg.episode_steps):
        # actions travel as float32, the action space's dtype (as through gym / SB3)
        act = np.asarray(action_fn(core.obs.copy(), k, k * cfg.control_interval), dtype=np.float32).reshape(b)
        core.step(np.clip(act.astype(np.float64), -1.0, 1.0))
        rec.record(k)
    steps, nrec = cfg.episode_steps, core.n_rec
    ret, prog, terminated, final_x, final_n = rec.ret, rec.prog, rec.terminated, rec.final_x, rec.final_n
    load, w, chaos = rec.load, rec.w, rec.chaos
    dt_rec = cfg.control_interval / nrec
    batch = EpisodeBatch(
        seeds=list(seeds), returns=ret, turn_progress=prog, terminated=terminated, final_state=final_x,
        final_load=final_n, load_factor=load, w=w, chaos=chaos,
        t_w=(np.arange(steps * nrec) + 1) * dt_rec, t_step=(np.arange(steps) + 1) * cfg.control_interval,
    )
    batch.small_amplitude = small_lco_amplitude(cfg, final_x, final_n, level_time)
    batch.small_amplitude[terminated] = np.inf
    k_sigma = stress_per_unit_w(nu=cfg.params.nu, h_over_a=cfg.params.h_over_a)
    batch.damage = np.array([miner_damage(row, DEFAULT_SN, k_sigma) for row in w])
    return batch


def small_lco_amplitude(cfg: Any, x: np.ndarray, n_final: np.ndarray, level_time: float = LEVEL_TIME,
                        window: float = 5.0) -> np.ndarray:
    """max |w/h| over the last ``window`` tau of ``level_time`` tau flown from states ``x``
    (B, 2N): the load factor ramps from ``n_final`` back to 1 at the g-onset limit, then level."""
    from ..maneuvers import ScheduledPullUp
    from ..simulate import simulate

    if level_time <= window:
        raise ValueError(f"evaluate: level_time must exceed {window} tau, got {level_time!r}")
    ok = np.all(np.isfinite(x), axis=1) & np.isfinite(n_final)
    out = np.full(x.shape[0], np.inf)
    if not np.any(ok):
        return out
    rate = cfg.rate_per_tau
    mans = []
    for n in n_final[ok]:
        t_down = max(abs(float(n) - 1.0) / rate, 1e-3)
        mans.append(ScheduledPullUp((0.0, t_down), (float(n), 1.0)))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = simulate([cfg.params] * int(ok.sum()), mans, level_time, dt=cfg.dt, x0=x[ok], record_dt=0.01)
    w = np.atleast_2d(tr.w)
    tail = tr.t >= tr.t[-1] - window
    amp = np.max(np.abs(w[:, tail]), axis=1)
    amp[~np.isfinite(amp)] = np.inf
    out[ok] = amp
    return out


def _t_quantile(k: int) -> float:
    if k < 2:
        return float("nan")
    try:
        from scipy.stats import t

        return float(t.ppf(0.975, k - 1))
    except ImportError:  # pragma: no cover
        return 1.96


def summarize(name: str, kind: str, batch: EpisodeBatch, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """One row of the evaluation table (the documented ``--json`` keys first)."""
    k = len(batch.seeds)
    r = batch.returns
    ci = _t_quantile(k) * float(np.std(r, ddof=1)) / math.sqrt(k) if k > 1 else float("nan")
    absw = np.nanmax(np.abs(batch.w), axis=1)
    chaotic = chaotic_time_fraction(batch.chaos, batch.t_step)
    row = {
        "name": name,
        "kind": kind,
        "mean_return": float(np.mean(r)),
        "small_lco_fraction": float(np.mean(batch.small_amplitude < SMALL_LCO_THRESHOLD)),
        "turn_met_fraction": float(np.mean((batch.turn_progress >= 1.0) & ~batch.terminated)),
        "return_ci95": ci,
        "return_std": float(np.std(r, ddof=1)) if k > 1 else 0.0,
        "chaotic_time_fraction": float(np.mean(chaotic)),
        "max_abs_w": float(np.max(absw)),
        "mean_max_abs_w": float(np.mean(absw)),
        "fatigue_damage": float(np.mean(batch.damage)),
        "terminated_fraction": float(np.mean(batch.terminated)),
        "mean_turn_progress": float(np.mean(batch.turn_progress)),
        "fatigue_model": f"rainflow + Miner, sigma = {stress_per_unit_w() / 1e6:.1f} MPa x w/h, {DEFAULT_SN.name}",
        "episodes": k,
        "seeds": [int(batch.seeds[0]), int(batch.seeds[-1])] if k else [],
    }
    if extra:
        row.update(extra)
    return row


# ---- scripted --------------------------------------------------------------------------------
def scripted_action_fn(policies: list[ScriptedPolicy], per_policy: int, cfg: Any) -> ActionFn:
    """Actions for lanes ``j * per_policy + s`` (policy j, seed s)."""

    def fn(obs: np.ndarray, k: int, tau: float) -> np.ndarray:
        a = np.array([p.action(tau, cfg.n_min, cfg.n_max) for p in policies])
        return np.repeat(a, per_policy)

    return fn


def evaluate_scripted_batch(policies: list[ScriptedPolicy], seeds: list[int], env_kwargs: dict[str, Any],
                            level_time: float = LEVEL_TIME, return_batches: bool = False):
    """Summaries of several scripted policies on the same seeds, all in one kernel batch."""
    from ..envs.panel_env import parse_config

    cfg = parse_config(dict(env_kwargs))
    s = len(seeds)
    starts = _start_states(cfg, seeds)
    big = run_episodes(scripted_action_fn(policies, s, cfg), list(seeds) * len(policies), env_kwargs,
                       level_time, x0=np.tile(starts, (len(policies), 1)))
    rows, batches = [], []
    for j, p in enumerate(policies):
        sl = slice(j * s, (j + 1) * s)
        sub = EpisodeBatch(seeds=list(seeds), returns=big.returns[sl], turn_progress=big.turn_progress[sl],
                           terminated=big.terminated[sl], final_state=big.final_state[sl],
                           final_load=big.final_load[sl], load_factor=big.load_factor[sl], w=big.w[sl],
                           chaos=big.chaos[sl], t_w=big.t_w, t_step=big.t_step,
                           small_amplitude=big.small_amplitude[sl], damage=big.damage[sl])
        rows.append(summarize(p.name, "scripted", sub, {"family": p.family, "params": dict(p.params)}))
        batches.append(sub)
    return (rows, batches) if return_batches else rows


# ---- learned ---------------------------------------------------------------------------------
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
        def fn(obs: np.ndarray, k: int, tau: float) -> np.ndarray:
            o = obs.astype(np.float32)
            if self.obs_mean is not None:
                o = np.clip((o - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon),
                            -self.clip_obs, self.clip_obs).astype(np.float32)
            a, _ = self.model.predict(o, deterministic=True)
            if self.action_values is not None:
                return self.action_values[np.asarray(a, dtype=np.int64).reshape(-1)]
            return np.asarray(a, dtype=np.float64).reshape(-1)

        return fn


def default_policy_dir() -> Path:
    return policies_dir()


def _decode_env_kwargs(kw: dict[str, Any]) -> dict[str, Any]:
    out = dict(kw)
    if isinstance(out.get("params"), dict):
        from ..params import PanelParams

        out["params"] = PanelParams(**out["params"])
    if isinstance(out.get("sensor_points"), list):
        out["sensor_points"] = tuple(out["sensor_points"])
    return out


def _guess_algo(path: Path) -> str:
    """The SB3 class of a saved model from the parameter names in its ``data`` (no unpickling)."""
    import zipfile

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
    raise ValueError(f"evaluate: cannot tell the SB3 algorithm of {str(path)!r}; name it in a manifest ('algo')")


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
    names = (f"{stem}_vecnormalize.pkl", f"{stem.replace('model', 'vecnormalize')}.pkl",  # ship / run dir
             f"{stem.replace('model_', 'model_vecnormalize_', 1)}.pkl")                     # SB3 checkpoints
    beside = [path.parent / n for n in dict.fromkeys(names) if n != f"{stem}.pkl"]
    found = [str(c) for c in beside if c.is_file()]
    if trained_normalized or found:
        hint = f" (e.g. --policy {path}:{found[0]})" if found else ""
        raise ValueError(f"evaluate: {str(path)!r} was trained with VecNormalize; name its pickle as "
                         f"ZIP:VECNORMALIZE{hint}: without the observation statistics the policy acts "
                         "on unscaled observations")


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
            raise ValueError(f"evaluate: algo {algo!r} needs sb3-contrib: pip install sb3-contrib") from exc
        return getattr(sb3_contrib, algo)
    raise ValueError(f"evaluate: algo must be one of {list(SB3_ALGOS + SB3_CONTRIB_ALGOS)}, got {algo!r}")


def _inside(d: Path, name: Any, what: str) -> Path:
    """``d / name`` when it resolves (symbolic links too) inside ``d``; ValueError otherwise."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"evaluate: manifest {what} must be a file name relative to {str(d)!r}, got {name!r}")
    path = d / name
    root = d.resolve()
    if Path(name).is_absolute() or not path.resolve().is_relative_to(root) or path.resolve() == root:
        raise ValueError(f"evaluate: manifest {what} must resolve inside {str(d)!r}, got {name!r}")
    return path


def load_learned(path: str | Path, vecnormalize: str | Path | None = None, name: str | None = None,
                 algo: str | None = None, env_kwargs: dict[str, Any] | None = None,
                 entry: dict[str, Any] | None = None) -> LearnedPolicy:
    """Load an SB3 zip (and its VecNormalize pickle) that the user named or the package ships.

    Warning: both files run code when unpickled; load them only from trusted sources."""
    try:
        from stable_baselines3.common.vec_env import VecNormalize
    except ImportError as exc:  # pragma: no cover
        raise ImportError("learned policies need the 'train' extra: pip install 'flutter_gym[train]'") from exc
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"evaluate: policy file {str(path)!r} does not exist")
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
            raise ValueError(f"evaluate: {str(path)!r} has a discrete action space; its action_values "
                             "(manifest entry or run.json beside it) are missing")
        from .wrappers import check_action_values

        pol.action_values = check_action_values(values)
        if len(pol.action_values) != model.action_space.n:
            raise ValueError(f"evaluate: {str(path)!r} has {model.action_space.n} actions, action_values {values!r}")
    if vecnormalize is not None:
        vn_path = Path(vecnormalize)
        if not vn_path.is_file():
            raise ValueError(f"evaluate: VecNormalize file {str(vn_path)!r} does not exist")
        import pickle

        with open(vn_path, "rb") as fh:
            vn = pickle.load(fh)
        if not isinstance(vn, VecNormalize):
            raise ValueError(f"evaluate: {str(vn_path)!r} is not a VecNormalize pickle")
        if vn.norm_obs:
            pol.obs_mean = np.asarray(vn.obs_rms.mean, dtype=np.float32)
            pol.obs_var = np.asarray(vn.obs_rms.var, dtype=np.float32)
            pol.clip_obs = float(vn.clip_obs)
            pol.epsilon = float(vn.epsilon)
    return pol


def load_manifest(policy_dir: str | Path | None = None) -> list[LearnedPolicy]:
    """Every policy of ``policy_dir/manifest.json`` (default: the shipped policies)."""
    d = Path(policy_dir) if policy_dir is not None else default_policy_dir()
    mf = d / "manifest.json"
    if not mf.is_file():
        if policy_dir is not None:
            raise ValueError(f"evaluate: {str(mf)!r} does not exist")
        return []
    try:
        entries = json.loads(mf.read_text())
    except ValueError as exc:
        raise ValueError(f"evaluate: {str(mf)!r} is not valid JSON ({exc})") from None
    if not isinstance(entries, list):
        raise ValueError(f"evaluate: {str(mf)!r} must hold a list of policies")  # noqa: TRY004 - file content
    out = []
    for e in entries:
        if not isinstance(e, dict):
            raise ValueError(f"evaluate: manifest entries must be objects, got {e!r}")
        for key in ("file", "algo", "env_id", "env_kwargs", "vecnormalize", "train_command", "seed"):
            if key not in e:
                raise ValueError(f"evaluate: manifest entry {e!r} lacks {key!r}")
        f = _inside(d, e["file"], "file")
        vn = _inside(d, e["vecnormalize"], "vecnormalize") if e["vecnormalize"] else None
        _algo_class(e["algo"])  # whitelisted before anything is unpickled
        out.append(load_learned(f, vn, name=f.stem, algo=e["algo"],
                                env_kwargs=_decode_env_kwargs(e["env_kwargs"]), entry=e))
    return out


def _policy_env_kwargs(task: dict[str, Any], policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The evaluation task with a learned policy's observation-side options."""
    kw = dict(task)
    for k, v in policy_kwargs.items():
        if k not in _TASK_KEYS:
            kw[k] = v
    return kw


# ---- the whole evaluation --------------------------------------------------------------------
def evaluate(episodes: int = 30, seed: int = HELDOUT_SEED_BASE, env_kwargs: dict[str, Any] | None = None,
             scripted: list[ScriptedPolicy] | None = None, learned: list[LearnedPolicy] | None = None,
             level_time: float = LEVEL_TIME, expert: bool = False) -> tuple[list[dict[str, Any]], dict[str, EpisodeBatch]]:
    """Rows of the table and the per-policy episode batches (scripted first, with
    ``expert=True`` the hand-designed closed-loop demonstrator of
    :mod:`~flutter_gym.evaluation.expert`, then learned)."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"evaluate: episodes must be an int >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"evaluate: seed must be an int >= 0, got {seed!r}")
    task = dict(env_kwargs or {})
    seeds = [seed + i for i in range(episodes)]
    scripted = load_best() if scripted is None else scripted
    learned = load_manifest() if learned is None else learned
    rows: list[dict[str, Any]] = []
    batches: dict[str, EpisodeBatch] = {}
    if scripted:
        srows, sb = evaluate_scripted_batch(scripted, seeds, task, level_time, return_batches=True)
        for p, r, b in zip(scripted, srows, sb):
            rows.append(r)
            batches[r["name"]] = b
    if expert:
        from .expert import PhaseTimedPullUp
        from ..envs.panel_env import parse_config

        try:
            demo = PhaseTimedPullUp(parse_config(dict(task)))
        except ValueError as exc:  # e.g. a sensor-only task, or no landing phase in it
            print(f"evaluate: no phase-timed demonstrator for this task ({exc})", file=sys.stderr)
        else:
            b = run_episodes(demo.action_fn(), seeds, task, level_time)
            r = summarize(f"phase_timed(n={demo.n_peak:g}, J={demo.impulse_factor:g} J_req, closed-loop)", "scripted", b,
                          {"family": "phase_timed", "params": {"n_peak": demo.n_peak, "impulse_factor": demo.impulse_factor,
                                                               "margin": demo.margin}})
            rows.append(r)
            batches[r["name"]] = b
    for pol in learned:
        kw = _policy_env_kwargs(task, pol.env_kwargs)
        b = run_episodes(pol.action_fn(), seeds, kw, level_time)
        r = summarize(pol.name, "learned", b, {"algo": pol.entry.get("algo"), "file": pol.entry.get("file")})
        rows.append(r)
        batches[pol.name] = b
    return rows, batches


def overlapping_seed_ranges(seed: int, episodes: int) -> list[str]:
    """Names of the reserved seed ranges that [seed, seed + episodes) touches."""
    ranges = {"training lanes (0..GRID_SEED_BASE)": (0, GRID_SEED_BASE),
              "grid search": (GRID_SEED_BASE, GRID_SEED_BASE + 10_000),
              "training EvalCallback": (EVAL_SEED_BASE, EVAL_SEED_BASE + 10_000)}
    return [k for k, (a, b) in ranges.items() if seed < b and seed + episodes > a]


def format_table(rows: list[dict[str, Any]]) -> str:
    head = ("policy", "kind", "return (mean ± 95% CI)", "turn met", "small LCO", "chaotic time",
            "max |w/h|", "damage/episode")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join((
            r["name"], r["kind"], f"{r['mean_return']:.1f} ± {r['return_ci95']:.1f}",
            f"{r['turn_met_fraction']:.2f}", f"{r['small_lco_fraction']:.2f}", f"{r['chaotic_time_fraction']:.3f}",
            f"{r['max_abs_w']:.3f}", f"{r['fatigue_damage']:.2e}")) + " |")
    return "\n".join(lines)


def add_evaluate_arguments(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "evaluate", help="scripted pull-ups vs shipped learned policies on held-out seeds (table, plots, --json)")
    p.add_argument("--episodes", type=int, default=None,
                   help="episodes (seeds) per policy (default 30 on the nominal task, 64 on the randomized one)")
    p.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE,
                   help="first held-out seed; episode i uses seed + i (default %(default)s)")
    p.add_argument("--scripted", type=str, default=None,
                   help="best-member file of the grid search (default: the shipped data/scripted/best.json)")
    p.add_argument("--no-scripted", action="store_true", help="skip the scripted families")
    p.add_argument("--policy-dir", type=str, default=None,
                   help="also evaluate the policies of this directory's manifest.json (you trust)")
    p.add_argument("--policy", action="append", default=[], metavar="ZIP[:VECNORMALIZE]",
                   help="an extra SB3 zip you trust (and its VecNormalize pickle); repeatable")
    p.add_argument("--no-shipped", action="store_true", help="skip the shipped learned policies")
    p.add_argument("--expert", action="store_true",
                   help="also fly the hand-designed closed-loop demonstrator that ppo_phase_timed was "
                        "cloned from (flutter_gym/evaluation/expert.py; kind 'scripted', family 'phase_timed')")
    p.add_argument("--level-time", type=float, default=LEVEL_TIME,
                   help="tau of level flight after the episode to judge the final cycle (default %(default)s)")
    p.add_argument("--plots", type=str, default=str(RUNS_DIR / "evaluate"),
                   help="directory for the PNGs (default %(default)s); '' to skip")
    p.add_argument("--json", action="store_true", help="print one JSON document ({'policies': [...]}) only")
    p.add_argument("--task", choices=("nominal", "randomized", "both"), default="both",
                   help="PanelFlutterPullUp-v0, PanelFlutterPullUpRandomized-v0 or both (default), one table each")
    p.add_argument("--mpc", action="store_true",
                   help="also fly the sampled-shooting MPC on the nominal model (randomized task)")
    p.add_argument("--robustness", action="store_true",
                   help="instead of the tables: every shipped policy against lam perturbations and sensor noise")
    p.add_argument("--robustness-episodes", type=int, default=20)
    p.set_defaults(func=_cmd_evaluate)


def _cmd_evaluate(args: Any) -> int:
    if args.robustness:
        return _cmd_robustness(args)
    args.randomized_episodes = 64 if args.episodes is None else args.episodes
    args.episodes = 30 if args.episodes is None else args.episodes
    clash = overlapping_seed_ranges(args.seed, args.episodes)
    if clash:
        print(f"flutter-gym evaluate: warning: seeds {args.seed}..{args.seed + args.episodes - 1} overlap "
              f"{', '.join(clash)}; they are not held out", file=sys.stderr)
    scripted = [] if args.no_scripted else load_best(args.scripted)
    learned = [] if args.no_shipped else load_manifest()
    if args.policy_dir:
        learned += load_manifest(args.policy_dir)
    for spec in args.policy:
        zp, _, vn = spec.partition(":")
        learned.append(load_learned(zp, vn or None))
    nominal = [p for p in learned if p.entry.get("env_id", ENV_ID) == ENV_ID]
    rows: list[dict[str, Any]] = []
    plots: list[str] = []
    if args.task in ("nominal", "both"):
        rows, batches = evaluate(args.episodes, args.seed, None, scripted, nominal, args.level_time,
                                 expert=args.expert)
        for r in rows:
            r["task"] = "nominal"
        if args.plots:
            from .plots import save_evaluation_plots

            plots = save_evaluation_plots(rows, batches, args.plots)
    rrows: list[dict[str, Any]] = []
    if args.task in ("randomized", "both"):
        from .randomized import evaluate_randomized, load_randomized_scripted

        rscripted = [] if args.no_scripted else load_randomized_scripted()
        rrows, reps = evaluate_randomized(args.randomized_episodes, args.seed, rscripted, learned, None,
                                          expert=args.expert, mpc=args.mpc, level_time=args.level_time)
        for r in rrows:
            if r.get("family") == "level_flight":
                args.level_reference = r  # the reference of the fatigue ratio, not a row of the table
        rrows = [r for r in rrows if r.get("family") != "level_flight"]
        if args.plots:
            from .randomized_plots import save_randomized_plots

            plots += save_randomized_plots(rrows, reps, Path(args.plots) / "randomized")
    if args.json:
        print(json.dumps({"policies": rows + rrows}, indent=2))
        return 0
    if rrows and not rows:
        return _print_randomized(args, rrows, plots)
    print(f"flutter-gym evaluate: PanelFlutterPullUp-v0, {args.episodes} episodes per policy, "
          f"seeds {args.seed}..{args.seed + args.episodes - 1}")
    print(format_table(rows))
    print(f"small LCO: max |w/h| < {SMALL_LCO_THRESHOLD} over the last 5 of {args.level_time:g} tau of level flight; "
          f"chaotic: Lyapunov EMA > {CHAOS_THRESHOLD}/tau; damage: rainflow + Miner, "
          f"sigma = {stress_per_unit_w() / 1e6:.1f} MPa x w/h, {DEFAULT_SN.name}")
    if rrows:
        return _print_randomized(args, rrows, plots)
    for p in plots:
        print(f"  saved {p}")
    return 0


def _print_randomized(args: Any, rows: list[dict[str, Any]], plots: list[str]) -> int:
    from .randomized import format_class_breakdown, format_randomized_table

    n = args.randomized_episodes
    print(f"\nflutter-gym evaluate: PanelFlutterPullUpRandomized-v0, {n} held-out episodes (contexts) per "
          f"policy, seeds {args.seed}..{args.seed + n - 1}")
    print(format_randomized_table(rows))
    print("\nmean return per context class (the attractor level flight keeps in that context):")
    print(format_class_breakdown(rows))
    ref = getattr(args, "level_reference", None)
    if ref is not None:
        print(f"level flight (n = 1) on the same episodes: return {ref['mean_return']:.1f} "
              f"(IQM {ref['iqm_return']:.1f}); final classes {ref['final_class_fractions']}")
    print("final class after the episode and 30 tau of level flight; fatigue vs level: median over episodes of "
          "the damage relative to level flight in the same episode")
    for p in plots:
        print(f"  saved {p}")
    return 0


def _cmd_robustness(args: Any) -> int:
    from .robustness import robustness_rows, save_robustness_plot

    learned = [] if args.no_shipped else load_manifest()
    for spec in args.policy:
        zp, _, vn = spec.partition(":")
        learned.append(load_learned(zp, vn or None))
    rows = robustness_rows(learned, args.robustness_episodes, args.seed,
                           log=lambda m: print(m, file=sys.stderr, flush=True))
    if args.plots:
        path = save_robustness_plot(rows, str(Path(args.plots) / "robustness.png"))
        print(f"saved {path}", file=sys.stderr)
    if args.json:
        print(json.dumps({"robustness": rows}, indent=2))
        return 0
    head = "| policy | task | param | scale | return | small LCO | turn met |"
    print(head + "\n|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['policy']} | {r['task']} | {r['param']} | {r['scale']:g} | {r['mean_return']:.1f} | "
              f"{r['small_lco_fraction']:.2f} | {r['turn_met_fraction']:.2f} |")
    return 0
