"""Shim: the benchmark moved into the package (flutter_gym/benchmarks/bench_randomized.py)."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_randomized", run_name="__main__")
