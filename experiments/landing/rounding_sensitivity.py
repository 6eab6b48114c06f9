"""How much of a learned landing row is the rounding of its network: each shipped landing
policy flown on the 256 test episodes as shipped, then with its observation means perturbed
by a relative ``--size`` (default 1e-6, below float32's resolution of the statistics' last
digits on another CPU), ``--draws`` times. Prints the landing fraction of every draw and how
many episodes flip against the unperturbed flight; writes ``results/rounding_sensitivity.json``.
With ``--against``, the unperturbed flight is also paired episode by episode with the same
run's row in a ``learned.py`` results file, flown on another CPU (the file's ``cpu``).

    NUMBA_NUM_THREADS=1 python experiments/landing/rounding_sensitivity.py
    NUMBA_NUM_THREADS=1 python experiments/landing/rounding_sensitivity.py \
        --out experiments/landing/results/rounding_sensitivity_family25.json \
        --against experiments/landing/results/learned_test.json
"""

from __future__ import annotations

import argparse
import copy
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from flutter_gym.cpu import cpu_description
from flutter_gym.envs.landing import PanelFlutterPullUpLandingVectorEnv
from flutter_gym.envs.registration import LANDING_ENV_ID
from flutter_gym.evaluation.landing_learned import LearnedLandingController
from flutter_gym.evaluation.landing_references import fly_landing
from flutter_gym.evaluation.learned import load_manifest

HERE = Path(__file__).resolve().parent
TEST_SEED_BASE = 3_000_000


def cross_cpu(other: dict[str, Any], command: str, seeds: list[int], landed: np.ndarray) -> dict[str, Any] | None:
    """The episodes of ``landed`` that the same run's row in ``other`` (``learned.py``'s file)
    lands differently; the run is the last ``--out runs/NAME`` of its training command."""
    runs = re.findall(r"--out runs/(\S+)", command)
    row = other["rows"].get(f"test:learned:{runs[-1]}") if runs else None
    if row is None or row["seeds"][: len(seeds)] != seeds:
        return None
    theirs = np.asarray(row["landed"][: len(seeds)], dtype=bool)
    return {
        "run": runs[-1],
        "cpu": row.get("cpu", other.get("cpu")),
        "landing_fraction": float(np.mean(theirs)),
        "flipped": int(np.sum(theirs != landed)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=8)
    ap.add_argument("--size", type=float, default=1e-6, help="relative size of the perturbation")
    ap.add_argument("--episodes", type=int, default=256)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rounding_sensitivity.json")
    ap.add_argument("--against", type=Path, default=None, help="a learned.py results file to pair with")
    args = ap.parse_args()
    other = json.loads(args.against.read_text()) if args.against else None
    seeds = list(range(TEST_SEED_BASE, TEST_SEED_BASE + args.episodes))
    venv = PanelFlutterPullUpLandingVectorEnv(len(seeds))
    out = {"cpu": cpu_description(), "seeds": [seeds[0], seeds[-1]], "size": args.size, "policies": {}}
    for pol in (p for p in load_manifest() if p.entry.get("env_id") == LANDING_ENV_ID):
        base = fly_landing(LearnedLandingController(pol), seeds, venv=venv).landed
        against = None if other is None else cross_cpu(other, pol.entry["train_command"], seeds, base)
        rng = np.random.default_rng(0)
        draws = []
        for _ in range(args.draws):
            p2 = copy.copy(pol)
            assert pol.obs_mean is not None
            noise = 1.0 + args.size * rng.standard_normal(pol.obs_mean.shape)
            p2.obs_mean = (pol.obs_mean * noise).astype(np.float32)
            landed = fly_landing(LearnedLandingController(p2), seeds, venv=venv).landed
            draws.append({"landing_fraction": float(np.mean(landed)), "flipped": int(np.sum(landed != base))})
        fr = np.array([d["landing_fraction"] for d in draws])
        out["policies"][pol.name] = {
            "as_shipped": float(np.mean(base)),
            "as_shipped_landed": base.astype(bool).tolist(),
            "draws": draws,
            "mean": float(fr.mean()),
            "min": float(fr.min()),
            "max": float(fr.max()),
        }
        if against is not None:
            out["policies"][pol.name]["against"] = against
            print(
                f"{pol.name}: {against['landing_fraction']:.3f} in {args.against.name} ({against['cpu']}), "
                f"{against['flipped']} episodes differ"
            )
        print(
            f"{pol.name}: as shipped {np.mean(base):.3f}; perturbed {fr.min():.3f}-{fr.max():.3f} "
            f"(mean {fr.mean():.3f}), {min(d['flipped'] for d in draws)}-{max(d['flipped'] for d in draws)} "
            f"of {len(seeds)} episodes flip",
            flush=True,
        )
    args.out.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
