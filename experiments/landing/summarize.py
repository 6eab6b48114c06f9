"""Tables and figures of ``results/references*.json`` (written by ``references.py``).

Prints, per window, each controller's landing fraction with its Wilson 95 % interval and
the turn met; the best constant pull-up of the grid (picked on these test episodes, so
optimistic for that family); the landing fraction in 0.5 % bins of ``delta = lam/150 - 1``;
paired comparisons on the same episodes (episodes one lands and the other misses, each way,
and the paired difference with a 95 % interval). Writes ``results/summary.json`` and
``figures/landing_vs_window.png``, ``figures/landing_vs_delta.png``.

    python experiments/landing/summarize.py
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "references.json"
BINS = np.round(np.arange(-0.02, 0.0201, 0.005), 4)
ORDER = ("oracle_mpc", "robust_mpc", "adaptive_mpc", "sensor_mpc", "phase_timed(n_peak 2)", "best constant")
PAIRS = (
    ("adaptive_mpc", "robust_mpc"),
    ("adaptive_mpc", "sensor_mpc"),
    ("robust_mpc", "phase_timed(n_peak 2)"),
    ("sensor_mpc", "phase_timed(n_peak 2)"),
    ("adaptive_mpc", "best constant"),
    ("sensor_mpc", "best constant"),
)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (c - h, c + h)


def paired(a: np.ndarray, b: np.ndarray) -> dict[str, Any]:
    """a lands and b misses, the reverse, and the mean paired difference with a 95 % interval."""
    d = a.astype(float) - b.astype(float)
    n = d.size
    half = 1.96 * float(np.std(d, ddof=1)) / math.sqrt(n) if n > 1 else math.nan
    return {
        "a_only": int(np.sum(a & ~b)),
        "b_only": int(np.sum(b & ~a)),
        "difference": float(d.mean()),
        "ci95": [float(d.mean() - half), float(d.mean() + half)],
        "episodes": n,
    }


def rows_by_window(data: dict[str, Any]) -> dict[float, dict[str, dict[str, Any]]]:
    out: dict[float, dict[str, dict[str, Any]]] = {}
    for r in data["runs"]:
        out.setdefault(r["window"], {})[r["name"]] = r
    for rows in out.values():
        consts = [r for name, r in rows.items() if name.startswith("constant(")]
        met = [r for r in consts if r["turn_met_fraction"] >= 0.97] or consts
        if met:
            best = max(met, key=lambda r: r["landing_fraction"])
            rows["best constant"] = {**best, "picked": best["name"]}
    return out


def load_all() -> dict[str, Any]:
    """``results/references*.json`` merged: rows of one (window, controller) on disjoint
    seeds are joined (seed order of the files)."""
    merged: dict[tuple[float, str], dict[str, Any]] = {}
    cpu = None
    for path in sorted(RESULTS.parent.glob("references*.json")):
        data = json.loads(path.read_text())
        cpu = cpu or data.get("cpu")
        for r in data["runs"]:
            key = (r["window"], r["name"])
            if key not in merged:
                merged[key] = dict(r)
                continue
            m = merged[key]
            if set(m["seeds"]) & set(r["seeds"]):
                raise ValueError(f"summarize: {key} has overlapping seeds in {path.name}")
            for k in ("seeds", "returns", "landed", "turn_met", "lam", "amplitude"):
                m[k] = m[k] + r[k]
            m["seconds"] += r["seconds"]
            m["landing_fraction"] = float(np.mean(m["landed"]))
            m["turn_met_fraction"] = float(np.mean(m["turn_met"]))
    return {"cpu": cpu, "runs": list(merged.values())}


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    data = load_all()
    by_w = rows_by_window(data)
    summary: dict[str, Any] = {"windows": {}, "cpu": data.get("cpu")}
    for window in sorted(by_w):
        rows = by_w[window]
        print(f"\n== window {window:g} tau ==")
        print(f"{'controller':32s} {'landed':>7s} {'95 % CI':>15s} {'turn met':>9s} {'episodes':>8s}")
        table = {}
        for name in ORDER:
            if name not in rows:
                continue
            r = rows[name]
            landed = np.array(r["landed"])
            lo, hi = wilson(int(landed.sum()), landed.size)
            label = f"{name} [{r['picked']}]" if "picked" in r else name
            print(
                f"{label:32s} {landed.mean():7.3f} [{lo:5.3f}, {hi:5.3f}] {r['turn_met_fraction']:9.3f} "
                f"{landed.size:8d}"
            )
            delta = np.array(r["lam"]) / 150.0 - 1.0
            idx = np.clip(np.digitize(delta, BINS) - 1, 0, len(BINS) - 2)
            per_bin = [float(landed[idx == i].mean()) if np.any(idx == i) else None for i in range(len(BINS) - 1)]
            counts = [int(np.sum(idx == i)) for i in range(len(BINS) - 1)]
            table[name] = {
                "picked": r.get("picked"),
                "landing_fraction": float(landed.mean()),
                "ci95": [lo, hi],
                "turn_met_fraction": r["turn_met_fraction"],
                "mean_return": float(np.mean(r["returns"])),
                "episodes": int(landed.size),
                "per_delta_bin": per_bin,
                "bin_counts": counts,
                "kind": r["kind"],
                "observes": r["observes"],
            }
        print(
            "landing by delta bin (%):",
            "  ".join(f"{100 * a:+.1f}..{100 * b:+.1f}" for a, b in zip(BINS[:-1], BINS[1:])),
        )
        for label, t in table.items():
            cells = "  ".join(
                "   -   " if v is None else f"{v:5.2f}({c:2d})" for v, c in zip(t["per_delta_bin"], t["bin_counts"])
            )
            print(f"  {label:28s} {cells}")
        pairs = {}
        for a, b in PAIRS:
            if a in rows and b in rows and rows[a]["seeds"] == rows[b]["seeds"]:
                p = paired(np.array(rows[a]["landed"]), np.array(rows[b]["landed"]))
                pairs[f"{a} - {b}"] = p
                print(
                    f"  paired {a} - {b}: {p['difference']:+.3f} [{p['ci95'][0]:+.3f}, {p['ci95'][1]:+.3f}], "
                    f"{p['a_only']} vs {p['b_only']} episodes"
                )
        summary["windows"][str(window)] = {"rows": table, "paired": pairs}
    (HERE / "results" / "summary.json").write_text(json.dumps(summary, indent=1))
    (HERE / "results" / "tables.md").write_text(_markdown(summary))
    _figures(by_w)


def _markdown(summary: dict[str, Any]) -> str:
    """The README's tables: landing fraction against the window, by delta bin at each
    window, and the paired comparisons."""
    ws = sorted(summary["windows"], key=float)
    names: list[str] = []
    for w in ws:
        names += [n for n in summary["windows"][w]["rows"] if n not in names]
    out = ["| controller | " + " | ".join(f"{float(w):g} tau" for w in ws) + " |", "|---|" + "---|" * len(ws)]
    for n in names:
        cells = []
        for w in ws:
            r = summary["windows"][w]["rows"].get(n)
            pick = f", {r['picked']}" if r and r.get("picked") else ""
            cells.append(
                "-"
                if r is None
                else f"{r['landing_fraction']:.2f} [{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}] ({r['episodes']}{pick})"
            )
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    heads = [f"{100 * a:+.1f}..{100 * b:+.1f} %" for a, b in zip(BINS[:-1], BINS[1:])]
    for w in ws:
        rows = summary["windows"][w]["rows"]
        out += [
            "",
            f"Window {float(w):g} tau (episodes per bin in parentheses):",
            "",
            "| controller | " + " | ".join(heads) + " |",
            "|---|" + "---|" * len(heads),
        ]
        for n, r in rows.items():
            cells = ["-" if v is None else f"{v:.2f} ({c})" for v, c in zip(r["per_delta_bin"], r["bin_counts"])]
            out.append(f"| {n} | " + " | ".join(cells) + " |")
    out += ["", "| window | a - b | difference [95 % CI] | a only | b only |", "|---|---|---|---|---|"]
    for w in ws:
        for pair, p in summary["windows"][w]["paired"].items():
            out.append(
                f"| {float(w):g} | {pair} | {p['difference']:+.3f} [{p['ci95'][0]:+.3f}, {p['ci95'][1]:+.3f}] "
                f"| {p['a_only']} | {p['b_only']} |"
            )
    return "\n".join(out) + "\n"


def _figures(by_w: dict[float, dict[str, dict[str, Any]]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = HERE / "figures"
    fig_dir.mkdir(exist_ok=True)
    windows = sorted(by_w)
    fig, ax = plt.subplots(figsize=(6, 4))
    for name in ORDER:
        ws = [w for w in windows if name in by_w[w]]
        if not ws:
            continue
        fr = [np.mean(by_w[w][name]["landed"]) for w in ws]
        ci = np.array([wilson(int(np.sum(by_w[w][name]["landed"])), len(by_w[w][name]["landed"])) for w in ws])
        err = [np.maximum(np.array(fr) - ci[:, 0], 0.0), np.maximum(ci[:, 1] - np.array(fr), 0.0)]
        ax.errorbar(ws, fr, yerr=err, marker="o", capsize=3, label=name)
    ax.set_xscale("log", base=2)
    ax.set_xticks(windows, [f"{w:g}" for w in windows])
    ax.set_xlabel("maneuver window (tau)")
    ax.set_ylabel("landing fraction")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    ax.set_title("PanelFlutterPullUpLanding-v0: references vs window")
    fig.tight_layout()
    fig.savefig(fig_dir / "landing_vs_window.png", dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(1, len(windows), figsize=(4 * len(windows), 3.5), sharey=True, squeeze=False)
    centres = 100 * 0.5 * (BINS[:-1] + BINS[1:])
    for ax, w in zip(axes[0], windows):
        for name in ORDER:
            if name not in by_w[w]:
                continue
            r = by_w[w][name]
            landed = np.array(r["landed"])
            idx = np.clip(np.digitize(np.array(r["lam"]) / 150.0 - 1.0, BINS) - 1, 0, len(BINS) - 2)
            fr = [landed[idx == i].mean() if np.any(idx == i) else np.nan for i in range(len(BINS) - 1)]
            ax.plot(centres, fr, marker="o", label=name)
        ax.set_title(f"window {w:g} tau")
        ax.set_xlabel("delta = lam/150 - 1 (%)")
    axes[0][0].set_ylabel("landing fraction")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(fig_dir / "landing_vs_delta.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
