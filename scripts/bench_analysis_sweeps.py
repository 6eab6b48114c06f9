"""Shim: the benchmark moved into the package (flutter_gym/benchmarks/bench_analysis_sweeps.py)."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_analysis_sweeps", run_name="__main__")
