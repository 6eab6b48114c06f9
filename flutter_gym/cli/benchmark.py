"""``flutter-gym benchmark``: the whole protocol in one command (:mod:`flutter_gym.protocol`)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys

from ..evaluation.benchmark_report import claims, load_benchmark, markdown_table, update_document
from ..evaluation.learned import load_manifest
from ..protocol import EXECUTORS, BenchmarkConfig, run_benchmark
from ..training.train import ALGOS
from ..validation import InputError

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``flutter-gym benchmark``."""
    p = subparsers.add_parser(
        "benchmark",
        help="train N seeds, select on the validation split, fly everything on the test split "
        "(benchmark.json, table, performance profile)",
    )
    p.add_argument(
        "--task",
        default="randomized",
        help="nominal, randomized or a registered env id with splits, e.g. "
        "PanelFlutterPullUpRandomized-v0 (default %(default)s)",
    )
    p.add_argument("--algo", choices=sorted(ALGOS), default=None, help="algorithm to train (omit with --shipped)")
    p.add_argument(
        "--hyperparams", default=None, help="RL-Zoo yml file or shipped name (default {algo}; it must train on --task)"
    )
    p.add_argument("--seeds", type=int, default=5, help="training seeds 0..N-1 (default %(default)s)")
    p.add_argument("--timesteps", type=int, default=None, help="override n_timesteps of the yml")
    p.add_argument("--out", default=None, help="output directory (default ./runs/benchmark_{task}_{algo})")
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local: parallel processes, one per core; dask: one task per seed on a Dask cluster",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler (default: a LocalCluster on this machine)",
    )
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: min(seeds, cores))")
    p.add_argument(
        "--validation-episodes",
        type=int,
        default=None,
        help="episodes of the validation split for model selection (default: the split's size)",
    )
    p.add_argument(
        "--test-episodes", type=int, default=None, help="episodes of the test split (default: the split's size)"
    )
    p.add_argument(
        "--eval-freq",
        type=int,
        default=None,
        help="env steps between the EvalCallback's evaluations (default timesteps / 20)",
    )
    p.add_argument(
        "--shipped",
        action="append",
        default=[],
        metavar="NAME",
        help="also fly this shipped policy (flutter_gym/data/policies) as a learned row; repeatable",
    )
    p.add_argument(
        "--no-references",
        action="store_true",
        help="skip the reference rows (phase-timed demonstrator, nominal and oracle MPC)",
    )
    p.add_argument("--reps", type=int, default=2000, help="bootstrap replicates of the intervals")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.add_argument(
        "--report",
        metavar="BENCHMARK_JSON",
        default=None,
        help="instead of running: print the table and claims of a benchmark.json",
    )
    p.add_argument(
        "--update-docs",
        nargs="+",
        metavar="MARKDOWN",
        default=None,
        help="instead of running: rewrite the quoted benchmarks (<!-- benchmark: PATH --> blocks) "
        "of these files from their benchmark.json, paths relative to the current directory",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym benchmark``."""
    if args.update_docs:
        for md in args.update_docs:
            print(f"{md}: {'rewritten' if update_document(md) else 'up to date'}")
        return 0
    if args.report:
        doc = load_benchmark(args.report)
        print(
            json.dumps(doc["statistics"], indent=2)
            if args.json
            else markdown_table(doc) + "\n\n" + "\n".join(claims(doc))
        )
        return 0
    shipped = []
    if args.shipped:
        have = {p.name: p for p in load_manifest()}
        missing = [n for n in args.shipped if n not in have]
        if missing:
            raise InputError(f"benchmark: --shipped {missing}: no such policy; the package ships {sorted(have)}")
        shipped = [have[n] for n in args.shipped]
    cfg = BenchmarkConfig(
        task=args.task,
        algo=args.algo,
        hyperparams=args.hyperparams,
        seeds=args.seeds,
        timesteps=args.timesteps,
        out=args.out,
        executor=args.executor,
        scheduler=args.scheduler,
        validation_episodes=args.validation_episodes,
        test_episodes=args.test_episodes,
        eval_freq=args.eval_freq,
        workers=args.workers,
        references=not args.no_references,
        reps=args.reps,
    )
    command = (
        "flutter-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["benchmark"] else None
    )
    try:
        doc = run_benchmark(
            cfg,
            shipped,
            command=command,
            log=lambda m: print(f"flutter-gym benchmark: {m}", file=sys.stderr, flush=True),
        )
    except KeyboardInterrupt:
        print(
            "flutter-gym benchmark: interrupted; rerun the same command to resume (finished runs are kept)",
            file=sys.stderr,
        )
        return 130
    if args.json:
        print(json.dumps(doc["statistics"], indent=2))
    else:
        print(markdown_table(doc))
        print()
        print("\n".join(claims(doc)))
    return 0 if doc["complete"] else 130
