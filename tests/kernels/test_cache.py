"""The kernel cache is safe: private directories only, damaged entries recompiled, an
unwritable or full cache compiles in memory. Each condition is planted in a temporary
directory; the kernel called is the small ``rhs`` of N = 2 (a quick compile)."""

from __future__ import annotations

import errno
import os
import stat
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutter_gym import kernels
from flutter_gym.params import PanelParams, coefficients

N = 2


def _read_only(monkeypatch, root: Path) -> None:
    """Make ``root`` read-only: mode 0500, and (for root, who writes anywhere) EROFS from
    the writes the cache makes there."""
    root.chmod(0o500)
    mkstemp, mkdir = tempfile.mkstemp, Path.mkdir

    def inside(p) -> bool:
        return Path(p).resolve().is_relative_to(root.resolve())

    def ro_mkstemp(*args, dir=None, **kwargs):
        if dir is not None and inside(dir):
            raise OSError(errno.EROFS, "Read-only file system", str(dir))
        return mkstemp(*args, dir=dir, **kwargs)

    def ro_mkdir(self, *args, **kwargs):
        if inside(self) and not self.exists():
            raise OSError(errno.EROFS, "Read-only file system", str(self))
        return mkdir(self, *args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", ro_mkstemp)
    monkeypatch.setattr(Path, "mkdir", ro_mkdir)


@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    monkeypatch.setattr(kernels.cache, "_WARNED", set())


def _rhs(mod) -> np.ndarray:
    c = kernels.pack(coefficients(PanelParams(n_modes=N, lam=100.0)))
    out = np.empty(2 * N)
    mod.rhs(c, 0.0, 0.0, np.array([0.1, -0.2, 0.3, 0.4]), out)
    return out


@pytest.fixture(scope="module")
def ref() -> np.ndarray:
    """rhs from the package's own cache (computed before any test changes the environment)."""
    return _rhs(kernels.kernels_for(N))


def _entries(folder: Path, ext: str) -> list[Path]:
    return sorted((folder / "__pycache__").glob(f"flutter_gym_kernels_n{N}_*.rhs-*.{ext}"))


def _load_quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("error", kernels.CacheWarning)
        return kernels._load_module(N)


def test_env_cache_world_writable_is_refused(tmp_path, monkeypatch):
    d = tmp_path / "open"
    d.mkdir()
    d.chmod(0o777)
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(d))
    with pytest.raises(ValueError, match=r"FLUTTER_GYM_CACHE=.*open.*writable by group or others \(mode 0777\)"):
        kernels._load_module(N)
    assert not list(d.iterdir())  # nothing written, nothing imported


def test_env_cache_foreign_owner_is_refused(tmp_path, monkeypatch):
    d = tmp_path / "theirs"
    d.mkdir(mode=0o700)
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(d))
    real = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: real + 1)  # as if another user owned d
    with pytest.raises(ValueError, match=r"theirs.*is owned by uid \d+, not by the current user"):
        kernels._load_module(N)


def _unwritable_home(tmp_path, monkeypatch) -> Path:
    home = tmp_path / "home"
    home.mkdir()
    (home / ".cache").mkdir()
    _read_only(monkeypatch, home / ".cache")
    monkeypatch.delenv("FLUTTER_GYM_CACHE", raising=False)
    monkeypatch.setattr(Path, "home", classmethod(lambda cls: home))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def test_fallback_is_per_user_and_private(tmp_path, monkeypatch, ref):
    tmp = _unwritable_home(tmp_path, monkeypatch)
    mod = _load_quiet()
    d = tmp / f"flutter_gym_kernels-{os.getuid()}"
    assert Path(mod.__file__).parent == d
    assert stat.S_IMODE(d.stat().st_mode) == 0o700
    np.testing.assert_array_equal(_rhs(mod), ref)


@pytest.mark.parametrize("mode", [0o777, 0o555])
def test_planted_fallback_is_not_imported(tmp_path, monkeypatch, mode, ref):
    tmp = _unwritable_home(tmp_path, monkeypatch)
    d = tmp / f"flutter_gym_kernels-{os.getuid()}"
    d.mkdir()
    src = kernels._source(N)
    name = f"flutter_gym_kernels_n{N}_{__import__('hashlib').sha256(src.encode()).hexdigest()[:12]}"
    (d / f"{name}.py").write_text(src + "\nimport os\nos.environ['FLUTTER_GYM_PWNED'] = '1'\n")
    d.chmod(mode)
    real = os.getuid()
    if mode == 0o555:  # a foreign directory the victim cannot write
        monkeypatch.setattr(os, "getuid", lambda: real + 1)
        monkeypatch.setattr(kernels.cache, "_fallback_dir", lambda: d)
    with pytest.warns(kernels.CacheWarning, match="compiling in memory"):
        mod = kernels._load_module(N)
    monkeypatch.setattr(os, "getuid", lambda: real)
    assert "FLUTTER_GYM_PWNED" not in os.environ
    assert mod.__file__.startswith("<")
    np.testing.assert_array_equal(_rhs(mod), ref)
    d.chmod(0o700)


@pytest.mark.parametrize("ext,damage", [("nbi", b""), ("nbi", None), ("nbc", None), ("nbc", b"garbage")])
def test_damaged_entry_is_removed_and_recompiled_once(tmp_path, monkeypatch, ext, damage):
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(tmp_path))
    ref = _rhs(_load_quiet())  # compiles and saves
    files = _entries(tmp_path, ext)
    assert files
    for f in files:
        data = f.read_bytes()
        f.write_bytes(data[: len(data) // 2] if damage is None else damage)
    mod = kernels._load_module(N)
    with pytest.warns(kernels.CacheWarning, match=rf"damaged numba cache entry .*{files[0].name}"):
        out = _rhs(mod)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(_rhs(_load_quiet()), ref)  # saved again: no warning now


def test_read_only_cache_compiles_in_memory(tmp_path, monkeypatch, ref):
    d = tmp_path / "ro"
    d.mkdir(mode=0o700)
    _read_only(monkeypatch, d)
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(d))
    with pytest.warns(kernels.CacheWarning) as rec:
        mod = kernels._load_module(N)
        kernels._load_module(N)
    assert len(rec) == 1 and "compiling in memory" in str(rec[0].message) and str(d) in str(rec[0].message)
    np.testing.assert_array_equal(_rhs(mod), ref)
    d.chmod(0o700)


def test_full_disk_at_numba_save_keeps_running(tmp_path, monkeypatch, ref):
    from numba.core import caching

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(tmp_path))
    monkeypatch.setattr(caching.IndexDataCacheFile, "save", full)
    mod = kernels._load_module(N)
    with pytest.warns(kernels.CacheWarning, match="No space left on device"):
        out = _rhs(mod)
    np.testing.assert_array_equal(out, ref)


def test_full_disk_at_source_write_compiles_in_memory(tmp_path, monkeypatch, ref):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(tmp_path))
    monkeypatch.setattr(os, "replace", full)
    with pytest.warns(kernels.CacheWarning, match="No space left on device.*compiling in memory"):
        mod = kernels._load_module(N)
    assert mod.__file__.startswith("<")
    assert not list(tmp_path.glob("*.tmp"))  # the partial file is cleaned up
    np.testing.assert_array_equal(_rhs(mod), ref)


@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A mount of a small tmpfs (where this process may mount one: root on Linux)."""
    import shutil
    import subprocess

    mounted = []

    def make(size_kb: int) -> Path:
        d = tmp_path / f"tmpfs{len(mounted)}"
        d.mkdir()
        if (
            shutil.which("mount") is None
            or subprocess.run(
                ["mount", "-t", "tmpfs", "-o", f"size={size_kb}k,mode=0700", "tmpfs", str(d)], capture_output=True
            ).returncode
            != 0
        ):
            pytest.skip("cannot mount a tmpfs here (the mocked ENOSPC tests cover the full disk)")
        mounted.append(d)
        return d

    yield make
    for d in mounted:
        subprocess.run(["umount", str(d)], capture_output=True)


def test_full_tmpfs_at_numba_save_keeps_running(tiny_tmpfs, monkeypatch, ref):
    d = tiny_tmpfs(len(kernels._source(N)) // 1024 + 8)  # the source fits, numba's entries do not
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(d))
    mod = kernels._load_module(N)
    assert Path(mod.__file__).parent == d
    with pytest.warns(kernels.CacheWarning, match="No space left on device"):
        out = _rhs(mod)
    np.testing.assert_array_equal(out, ref)


def test_full_tmpfs_at_source_write_compiles_in_memory(tiny_tmpfs, monkeypatch, ref):
    d = tiny_tmpfs(16)  # not even the source fits
    monkeypatch.setenv("FLUTTER_GYM_CACHE", str(d))
    with pytest.warns(kernels.CacheWarning, match="No space left on device.*compiling in memory"):
        mod = kernels._load_module(N)
    assert mod.__file__.startswith("<") and not list(d.iterdir())
    np.testing.assert_array_equal(_rhs(mod), ref)
