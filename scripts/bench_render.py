"""Shim: scripts/bench_render.py moved into the package (flutter_gym/benchmarks/bench_render.py); this file keeps the old command working."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_render", run_name="__main__")
