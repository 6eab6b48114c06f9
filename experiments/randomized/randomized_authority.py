"""What a pull-up can change on PanelFlutterPullUpRandomized-v0, and what a policy could
learn from the hidden flight condition.

Three measurements, on training episodes (seeds ``--train-seed`` + i) and held-out episodes
(seeds ``--seed`` + i) of a task variant:

1. **Per context class.** The class of an episode is the attractor level flight keeps the
   panel on in it (fixed point, small or large cycle, chaos); the panel's sensors show it
   within a few tau. For every member of the constant grid the mean return per class, the
   best constant of each class chosen on the training episodes, and that class-switching
   rule flown on the held-out episodes against the best single constant; and which classes
   make up the middle half of the episodes, the part the IQM averages.
2. **The exact context.** A k-nearest-neighbour rule on the true ``(lam, Rx, P)`` (which no
   policy sees): each held-out episode flies the constant with the best mean return over
   its k nearest training contexts. An upper bound for any policy that picks a constant from
   what it infers about the flight condition.
3. **Authority.** Steady constant pull-ups up to ``--n-max`` g with the g-onset limit lifted:
   per context class, the mean ``(w/h)^2`` and the median of ``max |w/h|`` over the held part
   of the window, and the final classes (after the episode and 30 tau of level flight).

    python experiments/randomized/randomized_authority.py [--train 1024] [--episodes 256] [--n-max 12]
        [--task '{"lam_range": [120, 220]}']   # a task variant: env kwargs as JSON
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flutter_gym.controllers.scripted import family_grid
from flutter_gym.envs.randomized import parse_randomized
from flutter_gym.evaluation.randomized import CLASSES, FnController, iqm, member_returns, run_randomized
from flutter_gym.paths import GRID_SEED_BASE, HELDOUT_SEED_BASE


def _constant(name: str, action: float) -> FnController:
    return FnController(name, "scripted", lambda: lambda obs, k, tau: np.full(len(obs), action))


def _level_classes(seeds: list[int], task: dict) -> np.ndarray:
    """Context class per episode: the final class of level flight (-1 = terminated)."""
    return run_randomized(_constant("level", -1.0), seeds, task).final_class


def _row(name: str, r: np.ndarray) -> None:
    print(f"  {name:<64s} mean {r.mean():7.1f}   IQM {iqm(r):7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", type=int, default=1024, help="training episodes")
    ap.add_argument("--episodes", type=int, default=256, help="held-out episodes")
    ap.add_argument("--train-seed", type=int, default=GRID_SEED_BASE)
    ap.add_argument("--seed", type=int, default=HELDOUT_SEED_BASE)
    ap.add_argument("--neighbours", type=int, nargs="+", default=[5, 20, 50])
    ap.add_argument("--n-max", type=float, default=12.0, help="largest load factor of the authority sweep")
    ap.add_argument("--task", type=json.loads, default={}, help="env kwargs of a task variant, as JSON")
    args = ap.parse_args()
    t0 = time.perf_counter()
    task = dict(args.task)
    _, cfg = parse_randomized(task)
    train = [args.train_seed + i for i in range(args.train)]
    test = [args.seed + i for i in range(args.episodes)]
    members = family_grid("constant", cfg)
    ns = np.array([m.params["n"] for m in members])
    r_tr, _, c_tr = member_returns(members, train, task)
    r_te, _, c_te = member_returns(members, test, task)
    k_tr, k_te = _level_classes(train, task), _level_classes(test, task)
    best = int(r_tr.mean(axis=1).argmax())
    print(
        f"task {json.dumps(task)}; {args.train} training episodes (seeds {train[0]}..), "
        f"{args.episodes} held-out (seeds {test[0]}..)"
    )

    print("1. mean return per context class (training episodes), constant n = " + " ".join(f"{n:g}" for n in ns[::2]))
    switch = r_te[best].copy()
    for c, cname in enumerate(CLASSES):
        m_tr, m_te = k_tr == c, k_te == c
        if not m_tr.any():
            continue
        per_n = r_tr[:, m_tr].mean(axis=1)
        b = int(per_n.argmax())
        switch[m_te] = r_te[b, m_te]
        print(
            f"  {cname:<12s} {m_tr.mean():5.1%} of draws, best n {ns[b]:g} ({per_n[b]:.1f}, "
            f"n = {ns[best]:g}: {per_n[best]:.1f}); " + " ".join(f"{v:.0f}" for v in per_n[::2])
        )
    print("held-out episodes:")
    _row(f"best single constant on the training episodes: n = {ns[best]:g}", r_te[best])
    _row("best constant per context class (class known)", switch)
    order = np.argsort(r_te[best], kind="stable")
    q = len(test) // 4
    middle = np.bincount(k_te[order[q : len(test) - q]] + 1, minlength=len(CLASSES) + 1)
    print(
        "  the IQM's middle half (best single constant), episodes per context class: "
        + ", ".join(f"{c} {m}" for c, m in zip(("terminated", *CLASSES), middle) if m)
    )

    print("2. constant chosen from the exact context (k nearest training contexts):")
    lo, hi = c_tr.min(axis=0), c_tr.max(axis=0)
    scale = np.where(hi > lo, hi - lo, 1.0)
    d2 = ((((c_te - lo) / scale)[:, None, :] - ((c_tr - lo) / scale)[None, :, :]) ** 2).sum(axis=-1)
    order = np.argsort(d2, axis=1)
    for k in args.neighbours:
        pick = np.array([r_tr[:, order[i, :k]].mean(axis=1).argmax() for i in range(len(test))])
        _row(f"k = {k} (mean chosen n {ns[pick].mean():.2f})", r_te[pick, np.arange(len(test))])
    _row("per-episode best constant (knows the episode's outcome)", r_te.max(axis=0))

    print(f"3. authority: steady pull-ups, onset limit lifted, n_max {args.n_max:g} (first 128 held-out episodes)")
    sweep = {**task, "n_max": args.n_max, "onset_rate_limit": 1e3}
    seeds = test[:128]
    k_sw = k_te[:128]
    _, cfg_sw = parse_randomized(sweep)
    held = slice(cfg_sw.maneuver_steps // 2, cfg_sw.maneuver_steps)
    for n in sorted({1.0, 2.0, 3.0, 4.0, 6.0, 8.0, args.n_max}):
        if n > args.n_max:
            continue
        a = cfg_sw.action_of(n)
        ep = run_randomized(_constant(f"n={n:g}", a), seeds, sweep)
        nrec = ep.w.shape[1] // cfg_sw.episode_steps
        w_held = ep.w[:, held.start * nrec : held.stop * nrec]
        w2, peak = np.nanmean(w_held**2, axis=1), np.nanmax(np.abs(w_held), axis=1)
        parts = []
        for c, cname in enumerate(CLASSES):
            m = k_sw == c
            if m.any():
                fin = np.bincount(ep.final_class[m] + 1, minlength=len(CLASSES) + 1)[1:]
                parts.append(
                    f"{cname} (w/h)^2 {w2[m].mean():.3f}, max |w/h| {np.median(peak[m]):.2f}, "
                    f"final {'/'.join(map(str, fin))}"
                )
        print(f"  n = {n:4.1f}: " + "; ".join(parts))
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
