"""``benchmark.json``: its statistics, its Markdown table and its performance-profile figure.

The file holds per-episode test returns of every row (a learned row per training run,
``{algo}_s{seed}``); everything here is recomputed from those returns, so a reader can redo
it without retraining:

    flutter-gym benchmark --report DIR/benchmark.json   # prints the table and the claims
    flutter-gym benchmark --update-docs README.md       # rewrites its quoted benchmarks

A Markdown document quotes a benchmark between ``<!-- benchmark: PATH -->`` and
``<!-- /benchmark -->`` (PATH relative to the repository root); :func:`render_block` writes
what goes between them, and the repository's tests check every such block against its file.

The baseline of the paired comparisons is the best scripted row: the ``scripted`` row with the
highest mean test return (chosen on the test split, a choice that can only favour the
scripted side). "beats" means the paired interval of the mean difference excludes zero.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..validation import InputError
from .statistics import DEFAULT_REPS, aggregate, paired_difference, row_statistics, verdict

__all__ = [
    "BLOCK",
    "best_scripted",
    "claims",
    "load_benchmark",
    "markdown_table",
    "render_block",
    "reproductions",
    "save_profile",
    "summarize_benchmark",
    "update_document",
    "write_benchmark",
]

#: A quoted benchmark in a Markdown document: the file, and the generated text.
BLOCK = re.compile(r"(<!-- benchmark: (?P<path>\S+) -->\n)(?P<body>.*?)(<!-- /benchmark -->)", re.S)


def load_benchmark(path: str | Path) -> dict[str, Any]:
    """A ``benchmark.json``; ValueError when it lacks the documented keys."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"benchmark: {str(path)!r} does not exist")
    doc = json.loads(path.read_text())
    missing = [k for k in ("task", "env_id", "test_seeds", "rows") if k not in doc]
    if missing:
        raise InputError(f"benchmark: {str(path)!r} lacks {missing}")
    return doc


def best_scripted(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The scripted row with the highest mean return (None without scripted rows)."""
    scripted = [r for r in rows if r["kind"] == "scripted"]
    return max(scripted, key=lambda r: float(np.mean(r["returns"]))) if scripted else None


def summarize_benchmark(doc: dict[str, Any], reps: int = DEFAULT_REPS, seed: int = 0) -> dict[str, Any]:
    """Statistics of every row and of every learned algorithm over its runs, each paired with
    the best scripted row on the same test episodes."""
    rows = doc["rows"]
    base = best_scripted(rows)
    b = None if base is None else np.asarray(base["returns"], dtype=float)
    out: dict[str, Any] = {
        "baseline": None if base is None else base["name"],
        "reps": reps,
        "seed": seed,
        "confidence": 0.95,
        "rows": {},
        "algorithms": {},
    }
    for r in rows:
        out["rows"][r["name"]] = row_statistics(r["returns"], None if r is base else b, reps, seed)
    for algo, scores in aggregate(rows).items():
        if scores.shape[0] > 1:
            out["algorithms"][algo] = row_statistics(scores, b, reps, seed)
    return out


def _fmt(d: dict[str, float]) -> str:
    return f"{d['point']:.2f} [{d['low']:.2f}, {d['high']:.2f}]"


def _share(row: dict[str, Any], key: str, value: Any) -> str:
    vals = row.get("metrics", {}).get(key)
    return "-" if not vals else f"{np.mean([v == value for v in vals]):.2f}"


def markdown_table(doc: dict[str, Any], stats: dict[str, Any] | None = None) -> str:
    """The table of a benchmark: every row, then every algorithm over its runs."""
    stats = stats or doc.get("statistics") or summarize_benchmark(doc)
    randomized = any("final_class" in r.get("metrics", {}) for r in doc["rows"])
    head = [
        "row",
        "kind",
        "observes",
        "runs",
        "mean [95 % CI]",
        "IQM [95 % CI]",
        f"mean minus {stats['baseline']} [95 % CI]",
        "episodes won",
        "verdict (mean)",
        "turn met",
        "ends on the small cycle",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def line(name: str, kind: str, observes: str, s: dict[str, Any], row: dict[str, Any] | None) -> str:
        p = s.get("paired")
        small = (
            "-"
            if row is None
            else (_share(row, "final_class", "small_lco") if randomized else _share(row, "small_lco", 1))
        )
        turn = "-" if row is None else _share(row, "turn_met", 1)
        cells = [
            name,
            kind,
            observes,
            str(s["runs"]),
            _fmt(s["mean"]),
            _fmt(s["iqm"]),
            "(baseline)" if p is None else _fmt(p["mean"]),
            "-" if p is None else f"{p['win_fraction']:.2f}",
            "-" if p is None else p["verdict"],
            turn,
            small,
        ]
        return "| " + " | ".join(cells) + " |"

    for r in doc["rows"]:
        lines.append(line(r["name"], r["kind"], r["observes"], stats["rows"][r["name"]], r))
    for group, s in stats["algorithms"].items():
        obs = sorted({r["observes"] for r in doc["rows"] if r.get("group") == group})
        lines.append(line(f"{group}, all runs", "learned", "/".join(obs), s, None))
    return "\n".join(lines)


def claims(doc: dict[str, Any], stats: dict[str, Any] | None = None) -> list[str]:
    """One sentence per learned row or algorithm against the baseline, worded by the verdict."""
    stats = stats or doc.get("statistics") or summarize_benchmark(doc)
    words = {
        "beats": "ahead (the paired interval excludes zero)",
        "behind": "behind (the paired interval excludes zero)",
        "tie": "a tie (the paired interval covers zero)",
    }
    out = []
    items = [(r["name"], stats["rows"][r["name"]]) for r in doc["rows"] if r["kind"] == "learned"]
    items += [(f"{a} over its {s['runs']} runs", s) for a, s in stats["algorithms"].items()]
    for name, s in items:
        p = s.get("paired")
        if p is None:
            continue
        out.append(
            f"{name} against {stats['baseline']}: on the mean {words[p['verdict']]}, {_fmt(p['mean'])}; "
            f"on the IQM {words[p['verdict_iqm']]}, {_fmt(p['iqm'])}; better on {p['win_fraction']:.0%} of "
            f"{s['runs'] * s['episodes']} episodes."
        )
    for rep in reproductions(doc, stats.get("reps")):
        lo, hi, mine = min(rep["run_means"]), max(rep["run_means"]), rep["shipped_mean"]
        where = (
            "inside their spread"
            if rep["within_spread"]
            else (f"above their spread by {mine - hi:.3f}" if mine > hi else f"below their spread by {lo - mine:.3f}")
        )
        text = (
            f"Reproduction: the shipped {rep['shipped']} (seed {rep['seed']}) scores {mine:.3f} on the "
            f"mean; the {len(rep['runs'])} runs of its training command ({rep['group']}) score "
            f"{lo:.3f} .. {hi:.3f} on the same episodes: {where}."
        )
        if "rerun" in rep:
            d = rep["rerun_minus_shipped"]
            text += (
                f" The rerun of its seed ({rep['rerun']}) minus the shipped policy: {_fmt(d)} "
                f"(the paired interval {'covers' if d['verdict'] == 'tie' else 'excludes'} zero)."
            )
        out.append(text)
    return out


def _hyperparams(command: str) -> str | None:
    m = re.search(r"--hyperparams[= ](\S+)", command or "")
    return m.group(1) if m else None


def reproductions(doc: dict[str, Any], reps: int | None = None, seed: int = 0) -> list[dict[str, Any]]:
    """For every shipped learned row (one without a ``group``) whose ``train_command`` this
    benchmark reran: its mean test return against the spread of the reruns' per-run means on
    the same episodes, and the paired difference of the rerun with its own seed, if any."""
    reps = int(reps or doc.get("statistics", {}).get("reps") or DEFAULT_REPS)
    out = []
    for r in doc["rows"]:
        if r["kind"] != "learned" or r.get("group") or not r.get("train_command"):
            continue
        hp = _hyperparams(r["train_command"])
        runs = [
            q
            for q in doc["rows"]
            if q.get("group") and q.get("algo") == r.get("algo") and (hp is None or f"({hp})" in str(q["group"]))
        ]
        if len(runs) < 2:
            continue
        means = [float(np.mean(q["returns"])) for q in runs]
        mine = float(np.mean(r["returns"]))
        item: dict[str, Any] = {
            "shipped": r["name"],
            "seed": r.get("seed"),
            "group": runs[0]["group"],
            "runs": [q["name"] for q in runs],
            "run_means": means,
            "shipped_mean": mine,
            "within_spread": min(means) <= mine <= max(means),
        }
        twin = [q for q in runs if r.get("seed") is not None and q.get("seed") == r.get("seed")]
        if twin:
            d = paired_difference(twin[0]["returns"], r["returns"], reps, seed)["mean"]
            item["rerun"] = twin[0]["name"]
            item["rerun_minus_shipped"] = {**d.to_dict(), "verdict": verdict(d)}
        out.append(item)
    return out


def save_profile(doc: dict[str, Any], path: str | Path, reps: int = 200) -> str:
    """The performance profile (fraction of episodes above each return, rliable's) of every row."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly

    scores = {r["name"]: np.atleast_2d(np.asarray(r["returns"], dtype=float)) for r in doc["rows"]}
    for algo, s in aggregate(doc["rows"]).items():
        if s.shape[0] > 1:
            scores[f"{algo}, all runs"] = s
    allv = np.concatenate([s.ravel() for s in scores.values()])
    taus = np.linspace(np.percentile(allv, 1), np.percentile(allv, 99), 81)
    prof, prof_ci = rly.create_performance_profile(scores, taus, reps=reps)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    colors = plt.get_cmap("tab10")
    for i, name in enumerate(scores):
        ax.plot(taus, prof[name], color=colors(i % 10), lw=1.4, label=name)
        ax.fill_between(taus, prof_ci[name][0], prof_ci[name][1], color=colors(i % 10), alpha=0.15, lw=0)
    ax.set_xlabel("task return")
    ax.set_ylabel("fraction of test episodes above")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(f"{doc['env_id']}: {len(doc['test_seeds'])} test episodes")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def write_benchmark(doc: dict[str, Any], path: str | Path) -> None:
    """``benchmark.json`` with every list of numbers on one line (atomic)."""
    text = json.dumps(doc, indent=1)
    text = re.sub(
        r"\[\s*([-0-9.eE+,\s\"a-z_nul]*?)\s*\]",
        lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]" if m.group(1).strip() else "[]",
        text,
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text + "\n")
    tmp.replace(path)


def render_block(doc: dict[str, Any], path: str, link: str | None = None) -> str:
    """The generated text of a quoted benchmark: what was flown, the table, the claims (the
    statistics stored in the file, which the tests recompute from its returns); ``link`` is
    ``path`` relative to the quoting document."""
    link = link or path
    n = len(doc["test_seeds"])
    stats = doc["statistics"]
    head = (
        f"{doc['env_id']}, {n} test episodes (seeds {doc['test_seeds'][0]}..{doc['test_seeds'][-1]}), "
        f"every row on the same episodes; 95 % intervals from {stats['reps']} bootstrap replicates over "
        f"episodes (and runs); paired against {stats['baseline']}, the best scripted row. "
        f"Data: [{path}]({link}) (`{doc['commands']['benchmark']}`, {doc['versions'].get('cpu', '?')})."
    )
    return head + "\n\n" + markdown_table(doc, stats) + "\n\n" + "\n".join(f"- {c}" for c in claims(doc, stats)) + "\n"


def update_document(md: str | Path, root: str | Path = ".") -> bool:
    """Rewrite every quoted benchmark of ``md`` from its file; whether the text changed."""
    md = Path(md)
    text = md.read_text()

    def sub(m: re.Match[str]) -> str:
        target = Path(root) / m.group("path")
        link = os.path.relpath(target, md.parent)
        return m.group(1) + render_block(load_benchmark(target), m.group("path"), link) + m.group(4)

    new = BLOCK.sub(sub, text)
    if new != text:
        md.write_text(new)
    return new != text
