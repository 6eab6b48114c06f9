"""Shim: scripts/bench_analysis_sweeps.py moved into the package (flutter_gym/benchmarks/bench_analysis_sweeps.py); this file keeps the old command working."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_analysis_sweeps", run_name="__main__")
