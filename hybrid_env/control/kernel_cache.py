"""Compiling the controllers' numba kernels once per machine, not once per process.

A kernel is compiled ahead of its first use for one explicit signature and cached on disk
(``numba``'s ``cache=True``), so a second process — a test worker, a ``SubprocVecEnv`` worker,
a benchmark's episode pool — loads the machine code (0.02–0.6 s, the first kernel of a process
paying numba's start-up) instead of compiling it again (2–27 s per kernel on a 2-core
machine). Processes that start together wait for the first one's compilation behind a file
lock in the cache directory, then load its result.

Where the cache lives, first match wins:

1. ``$HYBRID_ENV_KERNEL_CACHE`` (:data:`CACHE_ENV`): a directory (created if missing), or
   ``off`` to compile in every process without caching. A directory that cannot be written
   falls through to 2. with a :class:`KernelCacheWarning`.
2. The user's cache, ``$XDG_CACHE_HOME/hybrid_env/kernels`` (default
   ``~/.cache/hybrid_env/kernels``, :func:`default_cache_dir`), if writable.
3. numba's own choice: ``$NUMBA_CACHE_DIR`` if set, else the ``__pycache__`` folder next to the
   kernel's source file if writable, else ``~/.cache/numba``. numba's own entries are stamped by
   the kernel's file only, not by :data:`SHARED_SOURCES`: after editing
   :mod:`hybrid_env.control.kernel_math` or :mod:`hybrid_env.control.rigid_body` in such a
   setup, delete them.
4. Nowhere writable: the kernel is compiled without a cache (a :class:`KernelCacheWarning`
   says so) and works as usual.

A read-only install therefore caches in the user's home. In 1. and 2. a kernel's entry lives in
a folder named by its source file's name and the content hash of that file and of
:data:`SHARED_SOURCES`, not its path: every checkout, fresh clone and installed wheel of the
same source shares one compilation, and different versions of the source keep separate
entries. numba keys each entry by the CPU as well, so a directory
shared between machines holds one entry per CPU model.

Kernels must reach no C library through ``ctypes`` function-pointer globals: numba then
silently writes no cache. The controllers' kernels call no library at all (their 6 × 6 linear
algebra is written out in :mod:`hybrid_env.control.cartesian_kernel`); a kernel that needs one
must bind it by symbol name (``llvmlite.binding.add_symbol`` and
``numba.types.ExternalFunction``), which caches.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numba
from numba.core import caching

CACHE_ENV = "HYBRID_ENV_KERNEL_CACHE"
"""Environment variable naming the kernel cache directory, or ``off`` for no cache."""

SHARED_SOURCES: tuple[Path, ...] = (
    Path(__file__).with_name("kernel_math.py"),
    Path(__file__).with_name("rigid_body.py"),
)
"""Source files of numba functions that the kernels inline (part of every entry's stamp): the
kernels' shared math and the arm's rigid-body dynamics."""

_KERNEL_SOURCES: dict[Path, tuple[Path, ...]] = {}
"""Further source files stamped into the entries of the kernels of a source file (the
``sources`` of :func:`compile_kernel`), by that file's resolved path."""

LOCK_NAME = "hybrid_env_kernels.lock"
"""The lock file, in the cache directory, that serialises first compilations."""


class KernelCacheWarning(UserWarning):
    """The kernel cache directory could not be used; the message says which one and what
    happens instead."""


def _writable(path: Path) -> bool:
    """Whether ``path`` exists or can be created, and a file can be written into it."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def default_cache_dir() -> Path:
    """The user's kernel cache: ``$XDG_CACHE_HOME/hybrid_env/kernels``, by default
    ``~/.cache/hybrid_env/kernels``."""
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or Path.home() / ".cache"
    return Path(base).expanduser().resolve() / "hybrid_env" / "kernels"


def configured_cache_dir() -> Path | bool | None:
    """Where this package's kernels are cached: a writable :class:`Path`
    (``$HYBRID_ENV_KERNEL_CACHE`` or :func:`default_cache_dir`), ``False`` for ``off``, ``None``
    when neither is writable (numba's own locations are then tried)."""
    value = os.environ.get(CACHE_ENV, "").strip()
    if value.lower() == "off":
        return False
    if value:
        path = Path(value).expanduser().resolve()
        if _writable(path):
            return path
        warnings.warn(
            f"{CACHE_ENV}={value!r} is not a writable directory; the numba kernels are cached "
            f"in the default location instead ({default_cache_dir()}, else numba's own)",
            KernelCacheWarning,
            stacklevel=3,
        )
    path = default_cache_dir()
    return path if _writable(path) else None


class _ConfiguredLocator(caching.UserProvidedCacheLocator):
    """numba cache locator for the kernels of this package in :func:`configured_cache_dir`,
    in a folder named by the source file's name and content hash; other functions, and this
    package's when that directory is not writable, fall through to numba's own locators."""

    _package = Path(__file__).resolve().parents[1]

    def __init__(self, py_func: Callable[..., Any], py_file: str) -> None:
        super().__init__(py_func, py_file)
        directory = configured_cache_dir()
        assert isinstance(directory, Path)
        digest = self.get_source_stamp().hex()[:16]
        self._cache_path = str(directory / f"{Path(py_file).stem}-{digest}")

    def get_source_stamp(self) -> bytes:
        """SHA-256 of the kernel's source file, of :data:`SHARED_SOURCES` and of the further
        sources given to :func:`compile_kernel`, whose functions the kernels inline: numba's own
        stamp covers the kernel's file only, so a change in another file would otherwise load
        stale machine code."""
        source = Path(self._py_file)
        digest = hashlib.sha256(source.read_bytes())
        for path in (*SHARED_SOURCES, *_KERNEL_SOURCES.get(source.resolve(), ())):
            digest.update(path.read_bytes())
        return digest.digest()

    @classmethod
    def from_function(cls, py_func: Callable[..., Any], py_file: str) -> _ConfiguredLocator | None:
        """The locator for ``py_func`` defined in ``py_file``, or None if it does not apply."""
        if not Path(py_file).resolve().is_relative_to(cls._package):
            return None
        if not isinstance(configured_cache_dir(), Path):
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


if _ConfiguredLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _ConfiguredLocator)


@contextmanager
def _compile_lock(directory: str) -> Iterator[None]:
    """Hold an exclusive lock on the cache directory's lock file (no lock if it cannot be
    opened, e.g. a directory shared read-only)."""
    try:
        handle = open(Path(directory) / LOCK_NAME, "a")  # noqa: SIM115  (held across the yield)
    except OSError:
        yield
        return
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


def compile_kernel(
    py_func: Callable[..., Any],
    signature: str | numba.core.typing.templates.Signature,
    sources: tuple[Path, ...] = (),
) -> numba.core.registry.CPUDispatcher:
    """Compile ``py_func`` in nopython mode for ``signature``, from the cache where it holds
    the machine code, else compiling it and writing the cache (see the module documentation).

    Args:
        py_func: the kernel's Python source function.
        signature: its one signature (numba's string or type form).
        sources: further source files of numba functions it calls (stamped into its cache
            entry with :data:`SHARED_SOURCES`), e.g. other kernels' laws.

    Returns:
        The compiled dispatcher; ``dispatcher.stats`` counts its cache hits and misses.
    """
    if sources:
        _KERNEL_SOURCES[Path(py_func.__code__.co_filename).resolve()] = tuple(sources)
    use_cache = configured_cache_dir() is not False
    dispatcher = None
    if use_cache:
        try:
            dispatcher = numba.njit(cache=True)(py_func)
        except RuntimeError as error:
            warnings.warn(
                f"no writable cache directory for the numba kernel {py_func.__name__!r} "
                f"({error}); it is compiled in this process without a cache. Set {CACHE_ENV} "
                "to a writable directory to cache it",
                KernelCacheWarning,
                stacklevel=2,
            )
    if dispatcher is None:
        dispatcher = numba.njit(cache=False)(py_func)
        dispatcher.compile(signature)
    else:
        with _compile_lock(dispatcher._cache.cache_path):
            dispatcher.compile(signature)
    dispatcher.disable_compile()
    return dispatcher


def entry_point(dispatcher: numba.core.registry.CPUDispatcher) -> Callable[..., Any]:
    """The machine code of a kernel compiled for one signature (:func:`compile_kernel`),
    callable without numba's per-call dispatch (typing each argument to pick the signature):
    for a kernel with many arguments called at every 1 ms step, about 5 µs a call here. Its
    arguments are converted as that signature's types without a check against it, so the
    caller passes exactly those: arguments that a call through ``dispatcher`` accepted.

    Raises:
        ValueError: the dispatcher holds no or several signatures.
    """
    signatures = dispatcher.signatures
    if len(signatures) != 1:
        raise ValueError(
            f"the kernel {dispatcher.py_func.__name__!r} has {len(signatures)} compiled "
            "signatures; an entry point needs exactly one"
        )
    return dispatcher.overloads[signatures[0]].entry_point
