"""Shim: scripts/bench_randomized.py moved into the package (flutter_gym/benchmarks/bench_randomized.py); this file keeps the old command working."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_randomized", run_name="__main__")
