"""Shim: the benchmark moved into the package (flutter_gym/benchmarks/bench_render.py); this keeps the old command."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_render", run_name="__main__")
