"""The CPU a measurement ran on, named finely enough to tell apart the machines whose float32
kernels round differently: ``/proc/cpuinfo``'s model name, family, model and vector width."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_description(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """For example ``"2 x AMD EPYC (family 25, model 1, AVX2)"``; the platform's processor
    string where ``/proc/cpuinfo`` cannot be read."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return f"{os.cpu_count()} x {platform.processor() or platform.machine()}"
    fields: dict[str, str] = {}
    n = 0
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        n += key == "processor"
        fields.setdefault(key, value.strip())
    flags = fields.get("flags", "").split()
    width = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "no AVX2"
    name = fields.get("model name") or platform.processor() or platform.machine()
    detail = f"family {fields['cpu family']}, model {fields['model']}, " if "cpu family" in fields else ""
    return f"{n or os.cpu_count()} x {name} ({detail}{width})"
