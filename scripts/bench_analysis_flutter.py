"""Shim: the benchmark lives in the package (flutter_gym/benchmarks/bench_analysis_flutter.py);
this file keeps the old command working."""

import runpy

runpy.run_module("flutter_gym.benchmarks.bench_analysis_flutter", run_name="__main__")
