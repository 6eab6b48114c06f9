"""Grid search of the scripted pull-up families on the training seeds.

    python experiments/scripted_grid/grid_search.py [--seeds 32]

Writes ``grid_{family}.json`` (every member with its metrics) and ``best.json`` (the best
member of each family by mean return; every member of a grid meets the turn requirement)
into ``--out`` (default: the package's ``flutter_gym/data/scripted/``, which ``flutter-gym
evaluate`` reads; run from a source checkout).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from flutter_gym.controllers.scripted import FAMILIES
from flutter_gym.evaluation.grid_search import grid_search
from flutter_gym.paths import scripted_dir


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=32, help="training seeds per member (default %(default)s)")
    ap.add_argument("--out", type=str, default=str(scripted_dir()))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    best = {}
    for fam in FAMILIES:
        t0 = time.perf_counter()
        res = grid_search(fam, n_seeds=args.seeds)
        res["wall_seconds"] = round(time.perf_counter() - t0, 1)
        (out / f"grid_{fam}.json").write_text(json.dumps(res, indent=1) + "\n")
        b = res["best"]
        best[fam] = b
        top = sorted(res["grid"], key=lambda r: -r["mean_return"])[:5]
        print(
            f"{fam}: {len(res['grid'])} members, {res['wall_seconds']} s; best {b['name']}: "
            f"return {b['mean_return']:.2f}, small LCO {b['small_lco_fraction']:.2f}, turn "
            f"{b['turn_met_fraction']:.2f}"
        )
        for r in top:
            print(f"    {r['name']:60s} {r['mean_return']:8.2f}  small {r['small_lco_fraction']:.2f}")
        best_small = max(res["grid"], key=lambda r: r["small_lco_fraction"])
        print(
            f"    (highest small-LCO fraction: {best_small['name']} {best_small['small_lco_fraction']:.2f}, "
            f"return {best_small['mean_return']:.2f})"
        )
    (out / "best.json").write_text(json.dumps(best, indent=1) + "\n")
    print(f"saved {out / 'best.json'}")


if __name__ == "__main__":
    main()
