"""``flutter-gym evaluate``: scripted pull-ups vs learned policies on held-out seeds (tables, plots, ``--json``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..envs.registration import ENV_ID, LANDING_ENV_ID, RANDOMIZED_ENV_ID
from ..evaluation.episodes import CHAOS_THRESHOLD, LEVEL_TIME, SMALL_LCO_THRESHOLD
from ..evaluation.fatigue import DEFAULT_SN, stress_per_unit_w
from ..evaluation.grid_search import load_best
from ..evaluation.harness import evaluate, format_table, overlapping_seed_ranges
from ..evaluation.landing import format_landing_table, landing_robustness_rows, landing_rows
from ..evaluation.learned import load_manifest, load_named_zip
from ..evaluation.plots import save_evaluation_plots
from ..evaluation.randomized import (
    evaluate_randomized,
    format_class_breakdown,
    format_randomized_table,
    load_randomized_scripted,
)
from ..evaluation.randomized_plots import save_randomized_plots
from ..evaluation.robustness import robustness_rows, save_robustness_plot
from ..paths import HELDOUT_SEED_BASE, RUNS_DIR
from ..splits import split_of

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``flutter-gym evaluate``."""
    p = subparsers.add_parser(
        "evaluate", help="scripted pull-ups vs shipped learned policies on held-out seeds (table, plots, --json)"
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="episodes (seeds) per policy (default: the task's test split, 30 nominal, 1024 randomized)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="first held-out seed; episode i uses seed + i (default: the task's test split, flutter_gym/splits.py)",
    )
    p.add_argument(
        "--scripted",
        type=str,
        default=None,
        help="best-member file of the grid search (default: the shipped data/scripted/best.json)",
    )
    p.add_argument("--no-scripted", action="store_true", help="skip the scripted families")
    p.add_argument(
        "--policy-dir",
        type=str,
        default=None,
        help="also evaluate the policies of this directory's manifest.json (you trust)",
    )
    p.add_argument(
        "--policy",
        action="append",
        default=[],
        metavar="ZIP[:VECNORMALIZE]",
        help="an extra SB3 zip you trust (and its VecNormalize pickle); repeatable. A zip of a "
        "`flutter-gym train` run directory flies as the run's run.json trained it",
    )
    p.add_argument("--no-shipped", action="store_true", help="skip the shipped learned policies")
    p.add_argument(
        "--expert",
        action="store_true",
        help="also fly the hand-designed closed-loop demonstrator that ppo_phase_timed was "
        "cloned from (flutter_gym/controllers/phase_timed.py, family 'phase_timed'; kind 'scripted' "
        "on the nominal task, 'reference' on the randomized one, where it reads the true state)",
    )
    p.add_argument(
        "--level-time",
        type=float,
        default=LEVEL_TIME,
        help="tau of level flight after the episode to judge the final cycle (default %(default)s)",
    )
    p.add_argument(
        "--plots",
        type=str,
        default=str(RUNS_DIR / "evaluate"),
        help="directory for the PNGs (default %(default)s); '' to skip",
    )
    p.add_argument("--json", action="store_true", help="print one JSON document ({'policies': [...]}) only")
    p.add_argument(
        "--task",
        choices=("nominal", "randomized", "landing", "both"),
        default="both",
        help="PanelFlutterPullUp-v0, PanelFlutterPullUpRandomized-v1, PanelFlutterPullUpLanding-v0, or "
        "both (default: nominal and randomized), one table each",
    )
    p.add_argument(
        "--mpc",
        action="store_true",
        help="also fly the MPCs: on the randomized task NominalMPC and OracleMPC (references: they "
        "read the true state), on the landing task the robust, sensor, adaptive and oracle MPCs",
    )
    p.add_argument(
        "--robustness",
        action="store_true",
        help="instead of the tables: every shipped policy against lam perturbations and sensor noise",
    )
    p.add_argument("--robustness-episodes", type=int, default=20)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``flutter-gym evaluate``."""
    if args.robustness:
        return _robustness(args)
    if args.task == "landing":
        return _landing(args)
    nominal_test, randomized_test = split_of(ENV_ID).test, split_of(RANDOMIZED_ENV_ID).test
    args.randomized_episodes = randomized_test.size if args.episodes is None else args.episodes
    args.randomized_seed = randomized_test.start if args.seed is None else args.seed
    args.episodes = nominal_test.size if args.episodes is None else args.episodes
    args.seed = nominal_test.start if args.seed is None else args.seed
    for env_id, first, n in (
        (ENV_ID, args.seed, args.episodes),
        (RANDOMIZED_ENV_ID, args.randomized_seed, args.randomized_episodes),
    ):
        if args.task in ("both", "nominal" if env_id == ENV_ID else "randomized"):
            _warn_overlap(env_id, first, n)
    scripted = [] if args.no_scripted else load_best(args.scripted)
    learned = _learned(args)
    nominal = [p for p in learned if p.entry.get("env_id", ENV_ID) == ENV_ID]
    rows: list[dict[str, Any]] = []
    plots: list[str] = []
    if args.task in ("nominal", "both"):
        rows, batches = evaluate(args.episodes, args.seed, None, scripted, nominal, args.level_time, expert=args.expert)
        for r in rows:
            r["task"] = "nominal"
        if args.plots:
            plots = save_evaluation_plots(rows, batches, args.plots)
    rrows: list[dict[str, Any]] = []
    if args.task in ("randomized", "both"):
        rscripted = [] if args.no_scripted else load_randomized_scripted()
        rrows, reps = evaluate_randomized(
            args.randomized_episodes,
            args.randomized_seed,
            rscripted,
            _pullup_policies(learned),
            None,
            expert=args.expert,
            mpc=args.mpc,
            level_time=args.level_time,
        )
        for r in rrows:
            if r.get("family") == "level_flight":
                args.level_reference = r  # the reference of the fatigue ratio, not a row of the table
        rrows = [r for r in rrows if r.get("family") != "level_flight"]
        if args.plots:
            plots += save_randomized_plots(rrows, reps, Path(args.plots) / "randomized")
    if args.json:
        print(json.dumps({"policies": rows + rrows}, indent=2))
        return 0
    if rrows and not rows:
        return _print_randomized(args, rrows, plots)
    print(
        f"flutter-gym evaluate: PanelFlutterPullUp-v0, {args.episodes} episodes per policy, "
        f"seeds {args.seed}..{args.seed + args.episodes - 1}"
    )
    print(format_table(rows))
    print(
        f"small LCO: max |w/h| < {SMALL_LCO_THRESHOLD} over the last 5 of {args.level_time:g} tau of level flight; "
        f"chaotic: Lyapunov EMA > {CHAOS_THRESHOLD}/tau; damage: rainflow + Miner, "
        f"sigma = {stress_per_unit_w() / 1e6:.1f} MPa x w/h, {DEFAULT_SN.name}"
    )
    if rrows:
        return _print_randomized(args, rrows, plots)
    for p in plots:
        print(f"  saved {p}")
    return 0


def _print_randomized(args: argparse.Namespace, rows: list[dict[str, Any]], plots: list[str]) -> int:
    n = args.randomized_episodes
    print(
        f"\nflutter-gym evaluate: {RANDOMIZED_ENV_ID}, {n} held-out episodes (contexts) per "
        f"policy, seeds {args.randomized_seed}..{args.randomized_seed + n - 1}"
    )
    print(format_randomized_table(rows))
    print("\nmean return per context class (the attractor level flight keeps in that context):")
    print(format_class_breakdown(rows))
    ref = getattr(args, "level_reference", None)
    if ref is not None:
        print(
            f"level flight (n = 1) on the same episodes: return {ref['mean_return']:.1f} "
            f"(IQM {ref['iqm_return']:.1f}); final classes {ref['final_class_fractions']}"
        )
    print(
        "final class after the episode and 30 tau of level flight; fatigue vs level: median over episodes of "
        "the damage relative to level flight in the same episode"
    )
    for p in plots:
        print(f"  saved {p}")
    return 0


def _warn_overlap(env_id: str, first: int, n: int) -> None:
    """Warn on stderr when the episodes ``first .. first + n - 1`` are not held out."""
    clash = overlapping_seed_ranges(first, n, env_id)
    if clash:
        print(
            f"flutter-gym evaluate: warning: {env_id} seeds {first}..{first + n - 1} overlap "
            f"{', '.join(clash)}; they are not held out",
            file=sys.stderr,
        )


def _pullup_policies(learned: list[Any], note: str = "its table is --task landing") -> list[Any]:
    """The policies of the nominal and randomized tasks: the landing task's are left out, with a
    note on stderr."""
    keep = []
    for p in learned:
        if p.entry.get("env_id") != LANDING_ENV_ID:
            keep.append(p)
        else:
            print(f"flutter-gym evaluate: {p.name} is a {p.entry['env_id']} policy, left out; {note}", file=sys.stderr)
    return keep


def _learned(args: argparse.Namespace) -> list[Any]:
    learned = [] if args.no_shipped else load_manifest()
    return learned + _named(args)


def _named(args: argparse.Namespace) -> list[Any]:
    """The policies the user named (``--policy-dir``, ``--policy``)."""
    named = load_manifest(args.policy_dir) if args.policy_dir else []
    for spec in args.policy:
        zp, _, vn = spec.partition(":")
        named.append(load_named_zip(zp, vn or None))
    return named


def _landing_policies(args: argparse.Namespace) -> list[Any]:
    """The landing task's policies: the shipped ones and those named; a named policy of
    another task (or a bare zip, which names no task) is left out with a note on stderr."""
    shipped = [] if args.no_shipped else [p for p in load_manifest() if p.entry.get("env_id") == LANDING_ENV_ID]
    keep = []
    for p in _named(args):
        env_id = p.entry.get("env_id")
        if env_id == LANDING_ENV_ID:
            keep.append(p)
        else:
            what = f"a {env_id} policy" if env_id else "a zip outside a flutter-gym train run (no run.json)"
            print(f"flutter-gym evaluate: {p.name} is {what}; left out of the {LANDING_ENV_ID} rows", file=sys.stderr)
    return shipped + keep


def _landing(args: argparse.Namespace) -> int:
    test = split_of(LANDING_ENV_ID).test
    n = test.size if args.episodes is None else args.episodes
    first = test.start if args.seed is None else args.seed
    _warn_overlap(LANDING_ENV_ID, first, n)
    rows = landing_rows(
        n, first, _landing_policies(args), mpc=args.mpc, log=lambda m: print(m, file=sys.stderr, flush=True)
    )
    if args.json:
        print(json.dumps({"policies": rows}, indent=2))
        return 0
    print(f"flutter-gym evaluate: {LANDING_ENV_ID}, {n} test episodes per policy, seeds {first}..{first + n - 1}")
    print(format_landing_table(rows))
    print(
        f"landed: max |w/h| < {SMALL_LCO_THRESHOLD} over the last 5 of 30 tau of level flight after the episode; "
        f"paired differences to {rows[0]['best_scripted']} on the same episodes (bootstrap over episodes)"
    )
    return 0


def _robustness(args: argparse.Namespace) -> int:
    if args.task == "landing":
        learned = _landing_policies(args)
        test = split_of(LANDING_ENV_ID).test
        first = test.start if args.seed is None else args.seed
        lrows = landing_robustness_rows(
            learned, args.robustness_episodes, first, mpc=args.mpc, log=lambda m: print(m, file=sys.stderr, flush=True)
        )
        if args.json:
            print(json.dumps({"robustness": lrows}, indent=2))
            return 0
        print("| policy | param | scale | landed | turn met | return |\n|---|---|---|---|---|---|")
        for r in lrows:
            print(
                f"| {r['policy']} | {r['param']} | {r['scale']:g} | {r['landing_fraction']:.2f} | "
                f"{r['turn_met_fraction']:.2f} | {r['mean_return']:.1f} |"
            )
        return 0
    learned = _learned(args)
    rows = robustness_rows(
        _pullup_policies(learned, note="its sweep is --robustness --task landing"),
        args.robustness_episodes,
        HELDOUT_SEED_BASE if args.seed is None else args.seed,
        log=lambda m: print(m, file=sys.stderr, flush=True),
    )
    if args.plots:
        path = save_robustness_plot(rows, str(Path(args.plots) / "robustness.png"))
        print(f"saved {path}", file=sys.stderr)
    if args.json:
        print(json.dumps({"robustness": rows}, indent=2))
        return 0
    head = "| policy | task | param | scale | return | small LCO | turn met |"
    print(head + "\n|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['policy']} | {r['task']} | {r['param']} | {r['scale']:g} | {r['mean_return']:.1f} | "
            f"{r['small_lco_fraction']:.2f} | {r['turn_met_fraction']:.2f} |"
        )
    return 0
