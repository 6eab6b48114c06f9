"""The whole benchmark protocol behind ``flutter-gym benchmark`` (training, then evaluation:
it imports both, neither imports it).

1. Train N seeds of an algorithm (:func:`flutter_gym.training.train.train`, one run
   directory ``DIR/runs/{algo}_s{seed}`` each), in parallel processes (``executor="local"``)
   or as tasks of a Dask cluster (``executor="dask"``).
2. Pick each run's model on the validation split only: its EvalCallback's best model and its
   final model each fly the validation episodes; the higher mean task return wins.
3. Fly every run's pick, the scripted rows (best members of a grid search on the train
   split) and the references on the test split (:mod:`.evaluation.benchmark_rows`).
4. Write ``DIR/benchmark.json`` (per-episode returns and metrics of every row, the commands,
   versions and seeds), ``DIR/benchmark.md`` (the table, :mod:`.benchmark_report`) and
   ``DIR/performance_profile.png``.

Every step saves as it goes: a run's ``result.json`` (its pick and test row) is written when
the run is done, and a rerun of the same command reuses it; an interrupted training resumes
from its newest checkpoint; the scripted and reference rows are kept in
``DIR/baselines.json``. Training is deterministic per seed (torch on one thread on the CPU),
so the executors give the same per-episode results.
"""

from __future__ import annotations

import importlib.metadata as md
import json
import logging
import multiprocessing
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .cpu import cpu_description
from .evaluation.benchmark_report import markdown_table, save_profile, summarize_benchmark, write_benchmark
from .evaluation.benchmark_rows import Task, baseline_rows, fly_learned, resolve_task, scripted_members
from .evaluation.learned import LearnedPolicy, load_run_model
from .evaluation.statistics import DEFAULT_REPS
from .paths import RUNS_DIR
from .training.train import hyperparams_env_id, load_hyperparams, split_hyperparams, train
from .validation import InputError, integer

__all__ = ["EXECUTORS", "BenchmarkConfig", "run_benchmark", "run_seed"]

logger = logging.getLogger(__name__)

EXECUTORS = ("local", "dask")
#: Seconds between progress lines while runs train.
POLL_SECONDS = 30.0


@dataclass(frozen=True)
class BenchmarkConfig:
    """The arguments of ``flutter-gym benchmark`` (None: the task's or the file's default)."""

    task: str
    algo: str | None = None
    hyperparams: str | None = None
    seeds: int = 5
    timesteps: int | None = None
    out: str | None = None
    executor: str = "local"
    scheduler: str | None = None
    validation_episodes: int | None = None
    test_episodes: int | None = None
    eval_freq: int | None = None
    workers: int | None = None
    references: bool = True
    reps: int = DEFAULT_REPS

    def out_dir(self) -> Path:
        return Path(self.out) if self.out else RUNS_DIR / f"benchmark_{self.task}_{self.algo or 'shipped'}"


def _atomic_json(path: Path, data: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n")
    tmp.replace(path)


def _shown(path: str | Path) -> str:
    """``path`` as a record shows it: relative to the working directory when inside it, so a
    committed result names no machine's absolute paths."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def _train_command(job: dict[str, Any]) -> str:
    parts = [
        "flutter-gym",
        "train",
        "--algo",
        job["algo"],
        "--seed",
        str(job["seed"]),
        "--out",
        _shown(job["run_dir"]),
        "--resume",
        "--eval-freq",
        str(job["eval_freq"]),
        "--eval-episodes",
        str(job["eval_episodes"]),
        "--checkpoint-freq",
        str(job["checkpoint_freq"]),
        "--no-progress-bar",
    ]
    if job["hyperparams"]:
        parts += ["--hyperparams", str(job["hyperparams"])]
    if job["timesteps"]:
        parts += ["--timesteps", str(job["timesteps"])]
    return " ".join(shlex.quote(p) for p in parts)


def _trained(job: dict[str, Any]) -> dict[str, Any]:
    """The run record of a finished training (reused), else train (resuming a checkpoint)."""
    run_dir = Path(job["run_dir"])
    rec_path = run_dir / "run.json"
    if rec_path.is_file() and (run_dir / "model.zip").is_file():
        rec = json.loads(rec_path.read_text())
        if not rec.get("interrupted") and int(rec.get("timesteps", 0)) >= int(job["target_timesteps"]):
            return {**rec, "reused": True}
    return train(
        job["algo"],
        seed=job["seed"],
        hyperparams=job["hyperparams"],
        out=run_dir,
        timesteps=job["timesteps"],
        resume=True,
        eval_freq=job["eval_freq"],
        eval_episodes=job["eval_episodes"],
        checkpoint_freq=job["checkpoint_freq"],
        progress_bar=False,
        threads=1,
        command=_train_command(job),
    )


def _seeds(span: list[int]) -> list[int]:
    return list(range(int(span[0]), int(span[0]) + int(span[1])))


def run_seed(job: dict[str, Any]) -> dict[str, Any]:
    """One training seed of the protocol, in a worker: train (or reuse), pick the model on the
    validation episodes, fly it on the test episodes; the result is saved as ``result.json``."""
    run_dir = Path(job["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    res_path = run_dir / "result.json"
    if res_path.is_file():
        old = json.loads(res_path.read_text())
        if old.get("job") == job:
            return {**old, "reused": True}
    t0 = time.perf_counter()
    rec = _trained(job)
    if rec.get("interrupted"):
        return {"job": job, "interrupted": rec["interrupted"]}
    task = resolve_task(job["env_id"])
    val = _seeds(job["validation_seeds"])
    candidates: list[dict[str, Any]] = []
    for model, vn in (("best_model.zip", "best_vecnormalize.pkl"), ("model.zip", "vecnormalize.pkl")):
        if (run_dir / model).is_file():
            pol = load_run_model(run_dir, run_dir / model, run_dir / vn if (run_dir / vn).is_file() else None)
            r = fly_learned(pol, task, val, classify=False)
            candidates.append(
                {
                    "model": model,
                    "vecnormalize": vn if (run_dir / vn).is_file() else None,
                    "validation_mean_return": float(np.mean(r["returns"])),
                }
            )
    if not candidates:
        raise RuntimeError(f"benchmark: run {run_dir} has no model.zip after training")
    pick = max(candidates, key=lambda c: c["validation_mean_return"])  # the first on a tie
    vn_path = run_dir / pick["vecnormalize"] if pick["vecnormalize"] else None
    pol = load_run_model(run_dir, run_dir / pick["model"], vn_path)
    name = f"{job['algo']}_s{job['seed']}"
    row = fly_learned(pol, task, _seeds(job["test_seeds"]), name=name, seed=job["seed"])
    hp = Path(str(job["hyperparams"])).stem if job["hyperparams"] else job["algo"]
    row["group"] = f"{row['algo']} ({hp})"  # the runs of one algorithm, pooled by the statistics
    row["selection"] = {
        "split": "validation",
        "validation_seeds": job["validation_seeds"],
        "candidates": candidates,
        "picked": pick["model"],
    }
    row["train"] = {
        "timesteps": rec.get("timesteps"),
        "wall_seconds": rec.get("wall_seconds"),
        "train_command": rec.get("train_command"),
        "run_dir": _shown(run_dir),
        "best_mean_return_eval_callback": rec.get("best_mean_return"),
    }
    result = {"job": job, "row": row, "seconds": round(time.perf_counter() - t0, 1)}
    _atomic_json(res_path, result)
    return result


def _progress(job: dict[str, Any]) -> int:
    """Steps a run has reached (its saved state, newest checkpoint or evaluation)."""
    d = Path(job["run_dir"])
    steps = 0
    try:
        steps = int(json.loads((d / "train_state.json").read_text()).get("timesteps", 0))
    except (OSError, ValueError, TypeError):
        pass
    for p in (d / "checkpoints").glob("model_*_steps.zip"):
        try:
            steps = max(steps, int(p.name.split("_")[1]))
        except (IndexError, ValueError):
            continue
    return steps


def _execute(jobs: list[dict[str, Any]], cfg: BenchmarkConfig, say: Callable[[str], None]) -> list[dict[str, Any]]:
    """Run ``run_seed`` on every job with the configured executor, reporting progress per run."""
    if not jobs:
        return []
    workers = cfg.workers or max(1, min(len(jobs), os.cpu_count() or 1))
    old_env = {k: os.environ.get(k) for k in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")}
    os.environ.update({"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})  # one core per worker
    client: Any = None
    pool: Any = None
    try:
        if cfg.executor == "dask":
            try:
                from distributed import Client, LocalCluster
            except ImportError as exc:  # pragma: no cover
                raise ImportError("--executor dask needs the 'dask' extra: pip install 'flutter_gym[dask]'") from exc
            if cfg.scheduler:
                client = Client(cfg.scheduler)
            else:
                client = Client(
                    LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
                )
            say(
                f"dask: {client.scheduler_info().get('address', cfg.scheduler)} "
                f"({len(client.scheduler_info().get('workers', {}))} workers)"
            )
            futures = [
                client.submit(
                    run_seed, j, pure=False, key=f"flutter-gym-benchmark-{Path(j['run_dir']).name}-{time.time_ns()}"
                )
                for j in jobs
            ]
        else:
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
            futures = [pool.submit(run_seed, j) for j in jobs]
        say(f"{len(jobs)} run(s) on {cfg.executor} ({workers} worker(s))")
        return _collect(jobs, futures, say)
    finally:
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        if pool is not None:
            pool.shutdown(wait=True)
        if client is not None:
            cluster = client.cluster if not cfg.scheduler else None
            client.close()
            if cluster is not None:
                cluster.close()


def _collect(jobs: list[dict[str, Any]], futures: list[Any], say: Callable[[str], None]) -> list[dict[str, Any]]:
    results: list[dict[str, Any] | None] = [None] * len(jobs)
    shown = [-1] * len(jobs)
    last = time.monotonic()
    while any(r is None for r in results):
        for i, f in enumerate(futures):
            if results[i] is None and f.done():
                res = f.result()
                results[i] = res
                name = Path(jobs[i]["run_dir"]).name
                if res.get("interrupted"):
                    say(f"[{name}] interrupted ({res['interrupted']}); rerun the same command to resume")
                else:
                    row = res["row"]
                    say(
                        f"[{name}] {'reused' if res.get('reused') else 'done'}: picked {row['selection']['picked']} "
                        f"on validation, test mean return {np.mean(row['returns']):.2f}"
                    )
        if time.monotonic() - last >= POLL_SECONDS:
            last = time.monotonic()
            for i, j in enumerate(jobs):
                steps = _progress(j)
                if results[i] is None and steps != shown[i]:
                    shown[i] = steps
                    say(f"[{Path(j['run_dir']).name}] {steps}/{j['target_timesteps']} steps")
        time.sleep(0.5)
    return [r for r in results if r is not None]


def _versions() -> dict[str, Any]:
    out: dict[str, Any] = {
        "flutter_gym": __version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    for pkg in ("numpy", "numba", "gymnasium", "stable_baselines3", "sb3_contrib", "torch", "rliable"):
        try:
            out[pkg] = md.version(pkg.replace("_", "-"))
        except md.PackageNotFoundError:
            out[pkg] = None
    out["cpu"] = cpu_description()
    return out


def _baselines(
    task: Task, test: list[int], out: Path, references: bool, say: Callable[[str], None]
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The scripted and reference rows on the test seeds (kept in ``baselines.json``)."""
    path = out / "baselines.json"
    key = {
        "env_id": task.env_id,
        "test_seeds": [test[0], len(test)],
        "references": references,
        "flutter_gym_version": __version__,
    }
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("key") == key:
            say("scripted and reference rows: reused baselines.json")
            return old["rows"], old["scripted_source"]
    members, source = scripted_members(task)
    rows = baseline_rows(task, test, members, references, log=say)
    _atomic_json(path, {"key": key, "rows": rows, "scripted_source": source})
    return rows, source


def _jobs(cfg: BenchmarkConfig, task: Task, val: list[int], test: list[int], out: Path) -> list[dict[str, Any]]:
    if cfg.algo is None:
        return []
    env_id = hyperparams_env_id(cfg.hyperparams, cfg.algo)
    if env_id != task.env_id:
        raise InputError(
            f"benchmark: --hyperparams {cfg.hyperparams or cfg.algo!r} trains on {env_id}, not on "
            f"--task {cfg.task} ({task.env_id}); name a hyperparameter file of that task"
        )
    _, run_cfg = split_hyperparams(load_hyperparams(cfg.algo, cfg.hyperparams, env_id))
    target = int(cfg.timesteps if cfg.timesteps is not None else float(run_cfg["n_timesteps"]))
    eval_freq = cfg.eval_freq or max(1, target // 20)
    return [
        {
            "algo": cfg.algo,
            "hyperparams": cfg.hyperparams,
            "seed": s,
            "timesteps": cfg.timesteps,
            "target_timesteps": target,
            "run_dir": str((out / "runs" / f"{cfg.algo}_s{s}").resolve()),
            "env_id": task.env_id,
            "validation_seeds": [val[0], len(val)],
            "test_seeds": [test[0], len(test)],
            "eval_freq": eval_freq,
            "eval_episodes": min(32, len(val)),
            "checkpoint_freq": max(1, target // 10),
            "flutter_gym_version": __version__,
        }
        for s in range(cfg.seeds)
    ]


def run_benchmark(
    cfg: BenchmarkConfig,
    shipped: list[LearnedPolicy] | None = None,
    command: str | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the protocol (module docstring); ``shipped`` policies join as learned rows (flown as
    they are, no training). Returns the ``benchmark.json`` document."""
    say = log or (lambda m: logger.info(f"benchmark: {m}"))
    if cfg.executor not in EXECUTORS:
        raise InputError(f"benchmark: executor must be one of {EXECUTORS}, got {cfg.executor!r}")
    integer("benchmark: seeds", cfg.seeds, minimum=1)
    if cfg.scheduler and cfg.executor != "dask":
        raise InputError(f"benchmark: --scheduler {cfg.scheduler!r} needs --executor dask")
    if cfg.algo is None and not shipped:
        raise InputError("benchmark: name --algo (train and compare) or shipped policies (--shipped NAME)")
    task = resolve_task(cfg.task)
    val = task.splits.validation.seeds(cfg.validation_episodes, "benchmark: --validation-episodes")
    test = task.splits.test.seeds(cfg.test_episodes, "benchmark: --test-episodes")
    out = cfg.out_dir()
    out.mkdir(parents=True, exist_ok=True)
    jobs = _jobs(cfg, task, val, test, out)
    say(
        f"{task.env_id}: {len(jobs)} training run(s), validation seeds {val[0]}..{val[-1]}, "
        f"test seeds {test[0]}..{test[-1]}; writing {out}"
    )
    results = _execute(jobs, cfg, say)
    interrupted = [r for r in results if r.get("interrupted")]
    rows = [r["row"] for r in results if not r.get("interrupted")]
    for pol in shipped or []:
        say(f"flying shipped {pol.name}")
        row = fly_learned(pol, task, test)
        row["file"] = pol.entry.get("file")
        row["train_command"] = pol.entry.get("train_command")
        rows.append(row)
    base, source = _baselines(task, test, out, cfg.references, say)
    contexts = None
    for r in base + rows:  # the same test episodes fly the same contexts in every row: kept once
        ctx = r.get("metrics", {}).pop("context", None)
        contexts = contexts or ctx
    doc: dict[str, Any] = {
        "task": cfg.task,
        "env_id": task.env_id,
        "flutter_gym_version": __version__,
        "test_seeds": test,
        "validation_seeds": val,
        "splits": task.splits.to_dict(),
        "test_contexts": {"names": ["lam", "rx_over_pi2", "pressure"], "values": contexts} if contexts else None,
        "rows": base + rows,
        "scripted_source": source,
        "config": asdict(cfg),
        "commands": {
            "benchmark": command or "flutter-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
            "train": [r["train"]["train_command"] for r in rows if "train" in r],
        },
        "training_seeds": [j["seed"] for j in jobs],
        "versions": _versions(),
        "complete": not interrupted,
    }
    doc["statistics"] = summarize_benchmark(doc, cfg.reps)
    write_benchmark(doc, out / "benchmark.json")
    (out / "benchmark.md").write_text(f"# {task.env_id}: {len(test)} test episodes\n\n" + markdown_table(doc) + "\n")
    save_profile(doc, out / "performance_profile.png")
    say(f"wrote {out / 'benchmark.json'}, {out / 'benchmark.md'}, {out / 'performance_profile.png'}")
    return doc
