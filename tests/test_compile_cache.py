"""Every compiled function of the package caches under the kernel cache policy
(``FLUTTER_GYM_CACHE``), never beside the source; numba's private caching API is used only
in ``kernels/numba_internals.py``, checked here so that a numba release that moves it fails
loudly, and the fallback to numba's ``cache=True`` keeps the same guards."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numba
import numpy as np
import pytest

from flutter_gym import kernels
from flutter_gym.kernels import cache, numba_internals

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "flutter_gym"
#: numba's decorators that compile (``numba.X`` or ``from numba import X``).
JIT_DECORATORS = {"jit", "njit", "vectorize", "guvectorize", "cfunc", "stencil", "jitclass", "generated_jit"}


@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    monkeypatch.setattr(cache, "_WARNED", set())


def test_numba_caching_internals_are_where_we_use_them():
    assert numba_internals.PROBLEM is None, (
        f"numba {numba.__version__} moved the caching internals flutter_gym relies on "
        f"({numba_internals.PROBLEM}): compare flutter_gym/kernels/numba_internals.py with numba/core/caching.py, "
        "fix it and widen the numba pin in pyproject.toml (the package falls back to numba's cache=True meanwhile)"
    )
    lo, hi = "0.59", "0.69"
    version = tuple(int(p) for p in numba.__version__.split(".")[:2])
    assert (0, 59) <= version < (0, 69), f"numba {numba.__version__} is outside the pinned, checked range [{lo}, {hi})"


def test_problem_names_what_moved(monkeypatch):
    from numba.core import caching

    class Index:
        def __init__(self, path, base, stamp):
            pass

    monkeypatch.setattr(caching, "IndexDataCacheFile", Index)
    assert "IndexDataCacheFile(path, base, stamp) instead of (cache_path, filename_base, source_stamp)" in (
        numba_internals.problem() or ""
    )
    monkeypatch.delattr(caching, "_CacheLocator")
    assert numba_internals.problem() == "missing numba.core.caching._CacheLocator"


def _double(x):
    return 2.0 * x


def test_cached_njit_saves_to_the_policy_folder_and_loads(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(tmp_path))
    with warnings.catch_warnings():
        warnings.simplefilter("error", kernels.CacheWarning)
        assert cache.cached_njit(_double)(1.5) == 3.0
        files = sorted(p.name for p in (tmp_path / "__pycache__").iterdir())
        assert files == [
            f"test_compile_cache._double-{_double.__code__.co_firstlineno}.py"
            f"{sys.version_info[0]}{sys.version_info[1]}{ext}"
            for ext in (".1.nbc", ".nbi")
        ]
        again = cache.cached_njit(_double)
        assert again(1.5) == 3.0
        assert sum(again.stats.cache_hits.values()) == 1
    with pytest.raises(TypeError, match="do not pass cache="):
        cache.cached_njit(cache=True)


def test_fallback_when_internals_move_keeps_cache_and_guards(tmp_path, monkeypatch):
    monkeypatch.setattr(numba_internals, "PROBLEM", "missing numba.core.caching._CacheLocator")
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(tmp_path))
    with pytest.warns(kernels.CacheWarning, match=r"caching internals are not as expected \(missing numba"):
        fn = cache.cached_njit(_double)
    assert fn(2.0) == 4.0
    entries = sorted((tmp_path / "numba").rglob("*.nbi"))
    assert len(entries) == 1 and "_double" in entries[0].name  # numba's cache=True, in the policy's folder
    assert isinstance(numba_internals.cache_of(fn), numba_internals.GuardedCache)
    again = cache.cached_njit(_double)
    assert again(2.0) == 4.0 and sum(again.stats.cache_hits.values()) == 1
    entries[0].write_bytes(b"")  # a damaged index: removed, recompiled, with a warning
    damaged = cache.cached_njit(_double)
    with pytest.warns(kernels.CacheWarning, match=r"damaged numba cache entry .*_double"):
        assert damaged(2.0) == 4.0
    # the kernels per N: compiled in memory, the same numbers, nothing of theirs on disk
    ref = kernels.kernels_for(2)
    mod = kernels._load_module(2)
    c = kernels.pack(kernels_coefficients())
    x, out, out_ref = np.array([0.1, -0.2, 0.3, 0.4]), np.empty(4), np.empty(4)
    mod.rhs(c, 0.0, 0.0, x, out)
    ref.rhs(c, 0.0, 0.0, x, out_ref)
    np.testing.assert_array_equal(out, out_ref)
    assert not list(tmp_path.glob("__pycache__/flutter_gym_kernels_*"))


def kernels_coefficients():
    from flutter_gym.params import PanelParams, coefficients

    return coefficients(PanelParams(n_modes=2, lam=100.0))


def _compile_calls(tree: ast.AST) -> list[str]:
    """numba's compiling decorators a module uses: ``numba.njit``, ``from numba import jit``, ..."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "numba":
            found += [a.name for a in node.names if a.name in JIT_DECORATORS]
        elif (
            isinstance(node, ast.Attribute)
            and node.attr in JIT_DECORATORS
            and isinstance(node.value, ast.Name)
            and node.value.id == "numba"
        ):
            found.append(f"numba.{node.attr}")
    return found


def test_only_kernels_compile_and_only_numba_internals_touch_numba_caching():
    outside, private, beside = {}, {}, []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        tree = ast.parse(path.read_text(), filename=str(path))
        if rel != "kernels/cache.py":  # its fallback points numba's cache=True at the policy's folder
            beside += [
                f"{rel}:{n.lineno}"
                for n in ast.walk(tree)
                if isinstance(n, ast.keyword)
                and n.arg == "cache"
                and isinstance(n.value, ast.Constant)
                and n.value.value is True
            ]
        if not rel.startswith("kernels/") and _compile_calls(tree):
            outside[rel] = _compile_calls(tree)
        if rel != "kernels/numba_internals.py":
            uses = [
                n.module
                for n in ast.walk(tree)
                if isinstance(n, ast.ImportFrom)
                and n.module
                and n.module.startswith(("numba.core.caching", "numba.core.dispatcher"))
            ]
            uses += [f".{n.attr}" for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "_cache"]
            if uses:
                private[rel] = uses
    assert not outside, f"compiled outside flutter_gym/kernels (move it there, use cache.cached_njit): {outside}"
    assert not private, f"numba's caching internals outside kernels/numba_internals.py: {private}"
    assert not beside, f"numba's cache=True caches beside the source: {beside}"


def _tree_state(root: Path) -> dict[str, tuple[int, int]]:
    return {
        p.relative_to(root).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file()
    }


def test_compiling_writes_nothing_under_the_package(tmp_path):
    script = textwrap.dedent("""
        import numpy as np
        from flutter_gym import kernels
        from flutter_gym.kernels import arrays, baselines, flutter
        from flutter_gym.params import PanelParams, coefficients
        c = kernels.pack(coefficients(PanelParams(n_modes=2, lam=100.0)))
        kernels.kernels_for(2).rhs(c, 0.0, 0.0, np.array([0.1, -0.2, 0.3, 0.4]), np.empty(4))
        assert arrays.in_unit_box(np.zeros(3)) and arrays.rgb_channels(np.zeros((2, 2, 4), np.uint8)).shape == (2, 2, 3)
        assert np.isfinite(flutter._max_real(np.eye(2), 0.1))
        z = np.zeros(1)
        baselines.plain_numba_rk4(np.eye(1), z, z, z, z, z, 0.0, 0.0, 0.0, z.repeat(2), 0.1, 2, np.zeros((6, 2)))
    """)
    before = _tree_state(PACKAGE)
    env = dict(os.environ, FLUTTER_GYM_CACHE=str(tmp_path), PYTHONDONTWRITEBYTECODE="1", PYTHONPATH=str(ROOT))
    run = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    after = _tree_state(PACKAGE)
    changed = sorted(k for k in after if before.get(k) != after[k])
    assert not changed, f"compiling wrote under the package directory: {changed}"
    saved = {p.name.split("-")[0] for p in (tmp_path / "__pycache__").glob("*.nbi")}
    assert saved >= {
        "flutter_gym.kernels.arrays.in_unit_box",
        "flutter_gym.kernels.arrays.rgb_channels",
        "flutter_gym.kernels.baselines.plain_numba_rk4",
        "flutter_gym.kernels.flutter._max_real",
        f"{kernels.kernels_for(2).__name__}.rhs",
    }, saved
