"""The learned landing policies against the scripted rows (and optionally the MPC references)
on the same held-out test episodes of ``PanelFlutterPullUpLanding-v0``, with the targets of
issue 20 item 3 checked.

Test episodes: seeds ``TEST_SEED_BASE + i`` (3 000 000 .., the landing task's test split of
the protocol; disjoint from the distillation's training seeds 10 000 .. and its validation
seeds 50 000 ..). The scripted rows: constant pull-ups (the grid of ``references.py``; the
best member is chosen on 64 training episodes from ``GRID_SEED_BASE``), the phase-timed rule
and the time-delayed feedback descent from the sensors. Rows are cached in
``results/learned_test.json`` (a rerun skips them) and every paired difference of landing
fraction has its 95 % bootstrap CI.

    NUMBA_NUM_THREADS=1 python experiments/landing/learned.py --policy runs/landing_dagger
    NUMBA_NUM_THREADS=1 python experiments/landing/learned.py --policy runs/landing_dagger --mpc oracle_mpc
    NUMBA_NUM_THREADS=1 python experiments/landing/learned.py --guided runs/landing_coaching/best_proposal.pt
    NUMBA_NUM_THREADS=1 python experiments/landing/learned.py --plan-value runs/landing_value/best_value.pt

``--guided`` flies a learned plan proposal (:class:`guided.PlanProposal`) two ways: alone, and
as the proposal of the guided MPC (:class:`guided.GuidedLandingMPC`) at each of
``--guided-plans`` plans per replan, each beside the adaptive MPC with the same number of plans
sampled at random (the matched ablation). A guided row's checks add whether the proposal lands
more than that ablation (paired CI above zero): the other targets the model check alone meets.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from guided import PlanProposal, ProposalController, guided_mpc
from plan_value import PlanValue, PlanValueController

from flutter_gym.controllers import landing_mpc
from flutter_gym.controllers.delayed_feedback import DelayedFeedbackDescent
from flutter_gym.cpu import cpu_description
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_learned import LearnedLandingController, bin_fractions, paired_difference
from flutter_gym.evaluation.landing_references import ConstantController, PhaseTimedController, fly_landing
from flutter_gym.evaluation.learned import LearnedPolicy, load_run_model, observation_kwargs
from flutter_gym.paths import GRID_SEED_BASE

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "learned_test.json"
#: First seed of the landing task's test split (flutter_gym/splits.py of the protocol branch).
TEST_SEED_BASE = 3_000_000
CONSTANTS = (1.3, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0)
MPCS = ("robust_mpc", "sensor_mpc", "adaptive_mpc", "oracle_mpc")
TARGETS = {"landing_fraction": 0.8, "bin_landing_fraction": 0.6, "turn_met_fraction": 0.97, "beats_by": 0.4}


def load_run(path: Path, name: str | None = None) -> LearnedPolicy:
    """The best model of a run directory (``distill``, ``flutter-gym train``, ``residual_rl.py``)."""
    if path.is_dir():
        return load_run_model(path, path / "best_model.zip", path / "best_vecnormalize.pkl", name=name)
    raise ValueError(f"learned.py: {str(path)!r} is not a run directory")


def load(path: Path) -> dict[str, Any]:
    if path.exists():
        return json.loads(path.read_text())
    return {"task": "PanelFlutterPullUpLanding-v0", "cpu": cpu_description(), "rows": {}}


def save(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def fly(data: dict[str, Any], key: str, ctrl: Any, seeds: list[int], venv: Any, out: Path) -> dict[str, Any]:
    row = data["rows"].get(key)
    if row is None or row["seeds"] != seeds:
        row = fly_landing(ctrl, seeds, venv=venv).as_dict() | {"cpu": cpu_description()}
        data["rows"][key] = row
        save(out, data)
        print(
            f"{key:34s} landed {row['landing_fraction']:.3f} turn {row['turn_met_fraction']:.3f} "
            f"({row['seconds']:.0f} s)",
            flush=True,
        )
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", type=Path, nargs="*", default=[], help="run directories (distill, train, residual_rl)")
    ap.add_argument("--episodes", type=int, default=256)
    ap.add_argument("--grid-episodes", type=int, default=64)
    ap.add_argument("--mpc", nargs="*", default=[], choices=MPCS)
    ap.add_argument("--guided", type=Path, nargs="*", default=[], help="plan proposals (best_proposal.pt of a run)")
    ap.add_argument("--plan-value", type=Path, nargs="*", default=[], help="plan values (best_value.pt of a run)")
    ap.add_argument("--guided-plans", type=int, nargs="*", default=[8, 16], help="plans per replan of the guided MPC")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument(
        "--rows-from",
        type=Path,
        nargs="*",
        default=[],
        help="other results files of this script whose rows (same seeds) join the table",
    )
    args = ap.parse_args()
    data = load(args.out)
    for other in args.rows_from:
        for key, row in load(other)["rows"].items():
            data["rows"].setdefault(key, row)
    seeds = list(range(TEST_SEED_BASE, TEST_SEED_BASE + args.episodes))
    grid = list(range(GRID_SEED_BASE, GRID_SEED_BASE + args.grid_episodes))
    data["test_seeds"] = [seeds[0], seeds[-1]]
    data["grid_seeds"] = [grid[0], grid[-1]]
    # the scripted constant chosen on training episodes
    gvenv = PanelFlutterPullUpLandingVectorEnv(len(grid))
    gridrows = {
        n: fly(data, f"grid:constant(n {n:g})", ConstantController(gvenv.cfg, n), grid, gvenv, args.out)
        for n in CONSTANTS
    }
    best_n = max(CONSTANTS, key=lambda n: (gridrows[n]["landing_fraction"], np.mean(gridrows[n]["returns"])))
    data["grid_best_constant"] = best_n
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    rows: dict[str, dict[str, Any]] = {}
    for n in CONSTANTS:
        rows[f"constant(n {n:g})"] = fly(
            data, f"test:constant(n {n:g})", ConstantController(venv.cfg, n), seeds, venv, args.out
        )
    rows["phase_timed(n_peak 2)"] = fly(data, "test:phase_timed", PhaseTimedController(venv.cfg), seeds, venv, args.out)
    # the scripted sensor rule: the best of its grid on the training episodes (sensor_rules.py and
    # flutter_gym.evaluation.landing.best_delayed_feedback both choose gain -3, rate 0.2)
    feedback = DelayedFeedbackDescent(venv.cfg, -3.0, 0.2)
    rows[feedback.name] = fly(data, "test:delayed_feedback", feedback, seeds, venv, args.out)
    mpcs = sorted(
        set(args.mpc)
        | {k.split(":", 1)[1] for k in data["rows"] if k.split(":", 1)[1] in MPCS and k.startswith("test:")}
    )
    for name in mpcs:
        rows[name] = fly(data, f"test:{name}", getattr(landing_mpc, name)(venv.cfg), seeds, venv, args.out)
    learned = []
    for p in args.policy:
        pol = load_run(p)
        key = f"test:learned:{pol.name}"
        data["rows"].pop(key, None)  # the run may have improved since
        # a policy trained with another observation layout (context_in_obs for an asymmetric
        # critic, which the actor ignores) flies the same episodes in lanes of that layout; every
        # other training kwarg (reward weights, noise, ranges) is left out: the rows are the task's
        layout = observation_kwargs(pol.env_kwargs)
        if set(pol.env_kwargs) - set(layout):
            print(
                f"{pol.name}: flown on the task itself, without its training kwargs "
                f"{sorted(set(pol.env_kwargs) - set(layout))}"
            )
        pvenv = PanelFlutterPullUpLandingVectorEnv(len(seeds), **layout) if layout else venv
        rows[pol.name] = fly(data, key, LearnedLandingController(pol), seeds, pvenv, args.out)
        learned.append(pol.name)
    matched: dict[str, str] = {}
    for path in args.guided:
        prop = PlanProposal.load(path)
        run = path.parent.name
        alone = f"proposal_alone[{run}]"
        rows[alone] = fly(data, f"test:learned:{alone}", ProposalController(prop, name=alone), seeds, venv, args.out)
        learned.append(alone)
        for plans in args.guided_plans:
            ctrl = guided_mpc(venv.cfg, prop, prop.frames, plans)
            ctrl.name = f"guided_mpc[{run},plans={plans}]"
            rows[ctrl.name] = fly(data, f"test:learned:{ctrl.name}", ctrl, seeds, venv, args.out)
            base = landing_mpc.adaptive_mpc(venv.cfg)
            rand = landing_mpc.adaptive_mpc(venv.cfg, dataclasses.replace(base.s, plans=plans))
            rand.name = f"adaptive_mpc[plans={plans}]"
            rows[rand.name] = fly(data, f"test:{rand.name}", rand, seeds, venv, args.out)
            learned.append(ctrl.name)
            matched[ctrl.name] = rand.name
    for path in args.plan_value:
        ctrl = PlanValueController(PlanValue.load(path))
        ctrl.name = f"plan_value[{path.parent.name}]"
        data["rows"].pop(f"test:learned:{ctrl.name}", None)  # the run may have improved since
        rows[ctrl.name] = fly(data, f"test:learned:{ctrl.name}", ctrl, seeds, venv, args.out)
        learned.append(ctrl.name)
    for key, row in data["rows"].items():  # learned rows of earlier calls, on the same seeds
        name = key.split(":", 2)[-1]
        if key.startswith("test:learned:") and name not in rows and row["seeds"] == seeds:
            rows[name] = row
            learned.append(name)
    scripted = [k for k, r in rows.items() if r["kind"] == "scripted"]
    best_test = max(scripted, key=lambda k: rows[k]["landing_fraction"])
    summary = {}
    for name in learned:
        r = rows[name]
        landed = np.asarray(r["landed"], dtype=float)
        bins = bin_fractions(np.asarray(r["lam"]), landed)
        paired = {
            k: paired_difference(landed, np.asarray(o["landed"], dtype=float)) for k, o in rows.items() if k != name
        }
        grid_row = f"constant(n {best_n:g})"
        worst_bin = min(b["landing_fraction"] for b in bins if b["landing_fraction"] is not None)
        checks = {
            "landing_fraction >= 0.8": r["landing_fraction"] >= TARGETS["landing_fraction"],
            "every 0.5 % bin >= 0.6": worst_bin >= TARGETS["bin_landing_fraction"],
            "turn met >= 0.97": r["turn_met_fraction"] >= TARGETS["turn_met_fraction"],
            "beats the grid-searched scripted row by >= 40 points, CI > 0": paired[grid_row]["mean"]
            >= TARGETS["beats_by"]
            and paired[grid_row]["low"] > 0,
            "beats the best scripted row on test by >= 40 points, CI > 0": paired[best_test]["mean"]
            >= TARGETS["beats_by"]
            and paired[best_test]["low"] > 0,
        }
        if name in matched:  # what the learned proposal adds over random plans at the same cost
            checks["lands more than its matched random-plan MPC, CI > 0"] = paired[matched[name]]["low"] > 0
        summary[name] = {
            "landing_fraction": r["landing_fraction"],
            "turn_met_fraction": r["turn_met_fraction"],
            "mean_return": float(np.mean(r["returns"])),
            "bins": bins,
            "worst_bin": worst_bin,
            "paired_landing_difference": paired,
            "grid_scripted_row": grid_row,
            "best_scripted_row_on_test": best_test,
            "checks": checks,
            "matched_random_row": matched.get(name),
        }
        print(
            f"\n{name}: landed {r['landing_fraction']:.3f}, turn {r['turn_met_fraction']:.3f}, worst bin "
            f"{worst_bin:.3f}"
        )
        for b in bins:
            print(f"  delta [{100 * b['lo']:+.1f}, {100 * b['hi']:+.1f}) %: {b['landing_fraction']}  ({b['episodes']})")
        for k, d in paired.items():
            print(f"  vs {k:28s} {d['mean']:+.3f}  [{d['low']:+.3f}, {d['high']:+.3f}]")
        for c, ok in checks.items():
            print(f"  {'PASS' if ok else 'FAIL'}  {c}")
    data["summary"] = summary
    data["table"] = [
        {
            "name": k,
            "kind": r["kind"],
            "observes": r["observes"],
            "landing_fraction": r["landing_fraction"],
            "turn_met_fraction": r["turn_met_fraction"],
            "mean_return": float(np.mean(r["returns"])),
        }
        for k, r in rows.items()
    ]
    save(args.out, data)


if __name__ == "__main__":
    main()
