"""Grid search of the scripted pull-up families on the randomized task's training contexts.

Five disjoint sets of 64 training episodes (seeds GRID_SEED_BASE + 1000 j + i, j = 0..4)
give five "runs" per family, so the scripted rows carry a run-to-run spread as the
learned ones do over training seeds. Writes ``randomized.json`` into the package's
``flutter_gym/data/scripted/`` (``--out`` elsewhere; run from a source checkout).

    python experiments/scripted_grid/grid_search_randomized.py [--n-seeds 64] [--runs 5]
        [--task '{"pressure_range": [0, 40]}' --runs 3 --out runs/scripted_variant.json]   # a task variant
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from flutter_gym.controllers.scripted import FAMILIES
from flutter_gym.evaluation.randomized import grid_search_randomized
from flutter_gym.paths import GRID_SEED_BASE, scripted_randomized_file


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-seeds", type=int, default=64)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", default=str(scripted_randomized_file()))
    ap.add_argument("--task", type=json.loads, default={}, help="env kwargs of a task variant, as JSON")
    args = ap.parse_args()
    out: dict[str, list] = {"task": [args.task]} if args.task else {}
    for family in FAMILIES:
        out[family] = []
        for j in range(args.runs):
            t0 = time.perf_counter()
            res = grid_search_randomized(family, args.n_seeds, GRID_SEED_BASE + 1000 * j, env_kwargs=args.task)
            res["seconds"] = round(time.perf_counter() - t0, 1)
            print(
                f"{family} run {j}: best {res['best']['name']} {res['best']['mean_return']:.2f} "
                f"({len(res['grid'])} members, {res['seconds']} s)",
                flush=True,
            )
            out[family].append(res)
            Path(args.out).write_text(json.dumps(out, indent=1) + "\n")  # saved as it goes


if __name__ == "__main__":
    main()
