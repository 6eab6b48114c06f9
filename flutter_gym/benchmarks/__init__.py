"""The speed benchmarks behind every speed claim (``flutter-gym bench``, or
``python -m flutter_gym.benchmarks.bench``); each section module exposes ``run(quick)``."""
