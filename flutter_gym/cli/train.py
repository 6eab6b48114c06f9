"""``flutter-gym train``: an SB3 agent on the batched VecEnv of ``PanelFlutterPullUp-v0``
(:mod:`flutter_gym.training.train`)."""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys

from ..training.train import ALGOS, train

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``flutter-gym train``."""
    p = subparsers.add_parser("train", help="train an SB3 agent (ppo/sac/td3) on PanelFlutterPullUp-v0")
    p.add_argument("--algo", choices=sorted(ALGOS), default="ppo")
    p.add_argument("--seed", type=int, default=0, help="training seed, printed and saved (default %(default)s)")
    p.add_argument(
        "--hyperparams",
        type=str,
        default=None,
        help="RL-Zoo yml file, or the name of a shipped one (e.g. ppo_expert; default {algo})",
    )
    p.add_argument("--timesteps", type=int, default=None, help="override n_timesteps of the yml")
    p.add_argument("--n-envs", type=int, default=None, help="override n_envs of the yml")
    p.add_argument("--out", type=str, default=None, help="run directory (default ./runs/{algo}_s{seed})")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in the run directory")
    p.add_argument("--eval-freq", type=int, default=100_000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=32)
    p.add_argument("--checkpoint-freq", type=int, default=250_000)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--no-progress-bar", action="store_true")
    p.add_argument(
        "--ship",
        type=str,
        default=None,
        metavar="NAME",
        help="copy the best model to NAME.zip in --ship-dir and update its manifest.json",
    )
    p.add_argument(
        "--ship-dir",
        type=str,
        default=None,
        metavar="DIR",
        help="directory of --ship (default: flutter_gym/data/policies of a source checkout; "
        "required for an installed package); evaluate it with --policy-dir DIR",
    )
    p.add_argument("--json", action="store_true", help="print the run record as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym train``."""
    with contextlib.redirect_stdout(sys.stderr):  # status lines, SB3 logs and the progress bar
        rec = train(
            args.algo,
            seed=args.seed,
            hyperparams=args.hyperparams,
            out=args.out,
            timesteps=args.timesteps,
            n_envs=args.n_envs,
            resume=args.resume,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            progress_bar=not args.no_progress_bar,
            threads=args.threads,
            ship=args.ship,
            ship_dir=args.ship_dir,
        )
    if args.json:
        print(json.dumps({k: v for k, v in rec.items() if k != "eval_curve"}, indent=2, default=str))
    if rec.get("interrupted"):
        return 128 + signal.Signals[rec["interrupted"]].value
    return 0
