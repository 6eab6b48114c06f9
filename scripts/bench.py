"""Shim: scripts/bench.py moved into the package (flutter_gym/benchmarks/bench.py); this file keeps the old command working."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench", run_name="__main__")
