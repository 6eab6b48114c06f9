"""The CPU named in measurement records: family, model and vector width from /proc/cpuinfo."""

import os
import platform
from pathlib import Path

from flutter_gym.cpu import cpu_description

CPUINFO = """processor\t: {i}
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
flags\t\t: fpu sse2 avx avx2 {extra}

"""


def test_names_family_model_and_avx512(tmp_path: Path) -> None:
    f = tmp_path / "cpuinfo"
    f.write_text("".join(CPUINFO.format(i=i, extra="avx512f avx512bw") for i in range(2)))
    assert cpu_description(f) == "2 x AMD EPYC (family 26, model 2, AVX-512)"


def test_avx2_only(tmp_path: Path) -> None:
    f = tmp_path / "cpuinfo"
    f.write_text(CPUINFO.format(i=0, extra=""))
    assert cpu_description(f) == "1 x AMD EPYC (family 26, model 2, AVX2)"


def test_unreadable_cpuinfo_falls_back(tmp_path: Path) -> None:
    expected = f"{os.cpu_count()} x {platform.processor() or platform.machine()}"
    assert cpu_description(tmp_path / "missing") == expected
