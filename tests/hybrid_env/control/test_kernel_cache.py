"""The numba kernel cache: a second process loads the compiled controller instead of compiling
it, the cache directory follows ``$HYBRID_ENV_KERNEL_CACHE``, and a kernel still works (uncached,
with a warning) where no directory is writable."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import pytest
from numba.core import caching

from hybrid_env.control import cartesian_kernel
from hybrid_env.control.kernel_cache import (
    CACHE_ENV,
    SHARED_SOURCES,
    KernelCacheWarning,
    compile_kernel,
    configured_cache_dir,
    default_cache_dir,
)

REPO = Path(__file__).resolve().parents[3]
PROBE = (
    "import json\n"
    "from hybrid_env.control.cartesian_kernel import cartesian_kernel\n"
    "stats = cartesian_kernel().stats\n"
    "print(json.dumps([sum(stats.cache_hits.values()), sum(stats.cache_misses.values()),"
    " stats.cache_path]))\n"
)


def test_a_second_process_loads_the_kernel_from_the_cache() -> None:
    stats = cartesian_kernel.cartesian_kernel().stats
    assert sum(stats.cache_hits.values()) + sum(stats.cache_misses.values()) == 1
    files = sorted(
        p.name for p in Path(stats.cache_path).glob("cartesian_kernel.cartesian_cycle-*")
    )
    assert any(name.endswith(".nbi") for name in files), files
    assert any(name.endswith(".nbc") for name in files), files

    env = {**os.environ, "PYTHONPATH": str(REPO)}
    result = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    hits, misses, path = json.loads(result.stdout.strip().splitlines()[-1])
    assert (hits, misses) == (1, 0), result.stderr
    assert Path(path) == Path(stats.cache_path)


def test_configured_directory_holds_the_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The entry's folder is named by the source's content, not its path, so every checkout
    and installed copy of the same source shares it."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "kernels"))
    assert configured_cache_dir() == (tmp_path / "kernels").resolve()
    cache = caching.FunctionCache(cartesian_kernel.cartesian_cycle)
    stamp = hashlib.sha256(Path(cartesian_kernel.__file__).read_bytes())
    for shared in SHARED_SOURCES:
        stamp.update(shared.read_bytes())
    digest = stamp.hexdigest()[:16]
    assert Path(cache.cache_path) == (tmp_path / "kernels").resolve() / f"cartesian_kernel-{digest}"
    assert Path(cache.cache_path).is_dir()


def test_default_directory_is_the_users_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path.resolve() / "hybrid_env" / "kernels"
    assert configured_cache_dir() == default_cache_dir()


def test_unwritable_configured_directory_falls_back_with_a_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    monkeypatch.setenv(CACHE_ENV, str(blocker / "kernels"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home_cache"))
    with pytest.warns(KernelCacheWarning, match=r"is not a writable directory.*default location"):
        assert configured_cache_dir() == default_cache_dir()
    with pytest.warns(KernelCacheWarning):
        cache = caching.FunctionCache(cartesian_kernel.cartesian_cycle)
    assert Path(cache.cache_path).is_relative_to(tmp_path / "home_cache")


def test_off_compiles_without_a_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(CACHE_ENV, "off")
    assert configured_cache_dir() is False

    def twice(x: float) -> float:
        return 2.0 * x

    kernel = compile_kernel(twice, "float64(float64)")
    assert kernel(1.5) == 3.0
    assert isinstance(kernel._cache, caching.NullCache)


def test_nowhere_writable_compiles_uncached_with_a_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A read-only install without a writable home: the kernel works, uncached."""
    source = tmp_path / "readonly_kernels.py"
    source.write_text(
        textwrap.dedent(
            """
            def triple(x: float) -> float:
                return 3.0 * x
            """
        )
    )
    (tmp_path / "__pycache__").write_text("blocks numba's in-tree cache\n")
    (tmp_path / "home_cache").write_text("blocks numba's user-wide cache\n")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home_cache"))
    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    spec = importlib.util.spec_from_file_location("readonly_kernels", source)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.warns(KernelCacheWarning, match=r"no writable cache directory.*without a cache"):
        kernel = compile_kernel(module.triple, "float64(float64)")
    assert kernel(2.0) == 6.0
    assert isinstance(kernel._cache, caching.NullCache)
