"""Scripted pull-ups, the evaluation harness and SB3 training for ``PanelFlutterPullUp-v0``
(``flutter-gym evaluate`` / ``flutter-gym train``; see ``agents/README.md``)."""

from __future__ import annotations
