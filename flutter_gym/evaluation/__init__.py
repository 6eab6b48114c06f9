"""Flying policies on the tasks and scoring them (``flutter-gym evaluate``): episodes and
their metrics, the grid search of the scripted families, the harness, robustness sweeps and
their plots."""

from __future__ import annotations
