"""The results dataset: every committed ``benchmark.json`` is self-consistent (its statistics
recompute from its per-episode returns, its episodes are its task's test split, its rows are
labelled), and every benchmark a Markdown document quotes is the text generated from its file.
Regenerate a quoting document with ``flutter-gym benchmark --update-docs FILE``."""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from flutter_gym.evaluation.benchmark_report import BLOCK, load_benchmark, render_block, summarize_benchmark
from flutter_gym.evaluation.labels import KINDS, OBSERVES
from flutter_gym.paths import source_checkout
from flutter_gym.splits import split_of

ROOT = source_checkout()
pytestmark = pytest.mark.skipif(ROOT is None, reason="needs the source checkout")


def _committed() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return sorted(p for p in out.split("\0") if p)


def _benchmarks() -> list[str]:
    return [p for p in _committed() if p.endswith("benchmark.json")]


def test_the_results_dataset_exists_and_is_quoted():
    assert "docs/results/randomized_sac/benchmark.json" in _benchmarks()
    readme = (ROOT / "README.md").read_text()
    assert "<!-- benchmark: docs/results/randomized_sac/benchmark.json -->" in readme


@pytest.mark.parametrize("path", _benchmarks() if ROOT else [])
def test_benchmark_file_is_self_consistent(path):
    doc = load_benchmark(ROOT / path)
    test = split_of(doc["env_id"]).test
    assert doc["test_seeds"] == test.seeds(len(doc["test_seeds"]))
    assert len(doc["test_seeds"]) >= 256 or doc["env_id"] == "PanelFlutterPullUp-v0"
    for r in doc["rows"]:
        assert r["kind"] in KINDS and r["observes"] in OBSERVES, r["name"]
        assert len(r["returns"]) == len(doc["test_seeds"]), r["name"]
        for values in r.get("metrics", {}).values():
            assert len(values) == len(doc["test_seeds"]), r["name"]
    # a privileged row is a reference, whatever else it is
    for r in doc["rows"]:
        if r["observes"] != "sensors" and doc["env_id"] != "PanelFlutterPullUp-v0":
            assert r["kind"] == "reference", r["name"]
    st = doc["statistics"]
    assert summarize_benchmark(doc, st["reps"], st["seed"]) == json.loads(json.dumps(st))


def test_every_quoted_benchmark_is_the_generated_text():
    stale = []
    for md in (p for p in _committed() if p.endswith(".md")):
        text = (ROOT / md).read_text()
        for m in BLOCK.finditer(text):
            path = m.group("path")
            link = os.path.relpath(ROOT / path, (ROOT / md).parent)
            if m.group("body") != render_block(load_benchmark(ROOT / path), path, link):
                stale.append(f"{md}: {path}")
    assert stale == [], "regenerate with flutter-gym benchmark --update-docs FILE"


def test_no_beats_without_a_paired_interval_above_zero():
    """Every "beats" in a generated block is a verdict whose paired interval excludes zero."""
    for md in (p for p in _committed() if p.endswith(".md")):
        for m in BLOCK.finditer((ROOT / md).read_text()):
            doc = load_benchmark(ROOT / m.group("path"))
            st = doc["statistics"]
            for name, s in list(st["rows"].items()) + list(st["algorithms"].items()):
                p = s.get("paired")
                if p and p["verdict"] == "beats":
                    assert p["mean"]["low"] > 0.0, name
