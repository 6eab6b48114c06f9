"""Landing fraction of the landing task's references against the maneuver window.

Every controller flies the same held-out episodes of ``PanelFlutterPullUpLanding-v0``
(seeds ``HELDOUT_SEED_BASE + i``, the default of ``flutter-gym evaluate``) for each window:
the robust MPC (true state, nominal model, lam ensemble), the sensor MPC, the adaptive
sensor MPC (lam fitted from the sensors), the oracle MPC (true lam and state), the
open-loop phase-timed rule and a grid of constant pull-ups. Per-episode returns, landed
flags, turn met and the hidden lam go to ``results/references.json`` after every
(window, controller) pair; a rerun skips the pairs already there (resume), and a rerun with
more ``--episodes`` flies only the missing ones and appends them.

    NUMBA_NUM_THREADS=1 python experiments/landing/references.py --windows 20 40 80 --episodes 64
    NUMBA_NUM_THREADS=1 python experiments/landing/references.py --windows 20 --controllers robust_mpc \
        --settings '{"replan": 0.5}' --out experiments/landing/results/variants.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path
from typing import Any

from flutter_gym.controllers import landing_mpc
from flutter_gym.cpu import cpu_description
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.evaluation.landing_references import ConstantController, PhaseTimedController, fly_landing
from flutter_gym.paths import HELDOUT_SEED_BASE

RESULTS = Path(__file__).resolve().parent / "results" / "references.json"
MPCS = ("robust_mpc", "sensor_mpc", "adaptive_mpc", "oracle_mpc")
CONSTANTS = (1.3, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0)


def load(path: Path) -> dict[str, Any]:
    if path.exists():
        return json.loads(path.read_text())
    return {"task": "PanelFlutterPullUpLanding-v0", "cpu": cpu_description(), "runs": []}


def save(path: Path, data: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def controllers(cfg: Any, names: list[str], settings: dict[str, Any] | None = None) -> list[Any]:
    out: list[Any] = []
    for name in names:
        if name in MPCS:
            if settings:  # a variant: the controller's own settings with these replaced, named by them
                ctrl = getattr(landing_mpc, name)(cfg)
                ctrl = getattr(landing_mpc, name)(cfg, dataclasses.replace(ctrl.s, **settings))
                ctrl.name += "[" + ",".join(f"{k}={v}" for k, v in sorted(settings.items())) + "]"
                out.append(ctrl)
            else:
                out.append(getattr(landing_mpc, name)(cfg))
        elif name == "phase_timed":
            out.append(PhaseTimedController(cfg))
        elif name == "constants":
            out.extend(ConstantController(cfg, n) for n in CONSTANTS)
        else:
            raise ValueError(f"references: unknown controller {name!r}; allowed: {[*MPCS, 'phase_timed', 'constants']}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=float, nargs="+", default=[20.0, 40.0, 80.0])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE)
    ap.add_argument("--controllers", nargs="+", default=["phase_timed", "constants", *MPCS])
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument(
        "--settings",
        type=json.loads,
        default=None,
        help="MPCSettings overrides of the MPCs, JSON (e.g. '{\"replan\": 0.5}'): a named variant",
    )
    args = ap.parse_args()
    data = load(args.out)
    seeds = list(range(args.seed, args.seed + args.episodes))
    for window in args.windows:
        venv = None
        for ctrl in controllers(
            PanelFlutterPullUpLandingVectorEnv(1, window=window).cfg, args.controllers, args.settings
        ):
            old = [r for r in data["runs"] if r["window"] == window and r["name"] == ctrl.name]
            have = old[0]["seeds"] if old else []
            if have == seeds[: len(have)] and len(have) >= len(seeds):
                continue
            todo = seeds[len(have) :] if have == seeds[: len(have)] else seeds
            if venv is None or venv.num_envs != len(todo):
                venv = PanelFlutterPullUpLandingVectorEnv(len(todo), window=window)
            res = fly_landing(ctrl, todo, venv=venv)
            row = {"window": window, **res.as_dict(), "settings": _settings(ctrl)}
            if old and todo is not seeds:  # extend the row with more episodes (flown as a separate batch)
                row = _extend(old[0], row)
            data["runs"] = [r for r in data["runs"] if r not in old] + [row]
            save(args.out, data)
            print(
                f"window {window:4g}  {ctrl.name:28s} landed {row['landing_fraction']:.3f}  turn met "
                f"{row['turn_met_fraction']:.3f}  {res.seconds / len(todo):.2f} s/episode "
                f"({len(todo)} episodes flown, {len(row['seeds'])} in all)",
                flush=True,
            )


def _extend(old: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    row = dict(new)
    for key in ("seeds", "returns", "landed", "turn_met", "lam", "amplitude"):
        row[key] = old[key] + new[key]
    row["seconds"] = old["seconds"] + new["seconds"]
    row["landing_fraction"] = sum(row["landed"]) / len(row["landed"])
    row["turn_met_fraction"] = sum(row["turn_met"]) / len(row["turn_met"])
    return row


def _settings(ctrl: Any) -> dict[str, Any]:
    s = getattr(ctrl, "s", None)
    if s is None:
        return {}
    out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(s).items()}
    out["identify_steps"] = getattr(ctrl, "identify_steps", 0)
    return out


if __name__ == "__main__":
    main()
