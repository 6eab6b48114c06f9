"""Shim: scripts/bench_env.py moved into the package (flutter_gym/benchmarks/bench_env.py); this file keeps the old command working."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_env", run_name="__main__")
