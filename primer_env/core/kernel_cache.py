"""Numba's on-disk cache of the compiled kernels, kept consistent across files.

Numba keys a kernel's cache entry by the kernel's own source file only, and a kernel compiles its
callees into itself: the deconfliction's kernels hold the message bus's ``send``, the plan store's
hold the collision boxes. After an edit, a checkout or a pull that changes one file, the kernels of
the other files would keep running the old callee. :func:`refresh` (run when ``primer_env`` is
imported, before any kernel is called) compares a digest of every kernel file with the one stored
beside the cache and, when they differ, empties the cache entries of every kernel, which then
compile again on first use (about 20 s, once).
"""

from __future__ import annotations

import hashlib
import importlib
from collections.abc import Iterable
from pathlib import Path

from numba.core.dispatcher import Dispatcher

#: The modules whose functions are compiled with ``cache=True``.
KERNEL_MODULES = (
    "primer_env.core.camera",
    "primer_env.core.collision",
    "primer_env.core.comm",
    "primer_env.core.deconfliction",
    "primer_env.core.kinematics",
    "primer_env.core.metrics",
    "primer_env.core.perception",
    "primer_env.core.plan_store",
    "primer_env.core.trajectory",
    "primer_env.observation",
)
#: The digest's file name in each cache directory.
STAMP = "primer_kernels.sha256"


def sources_digest(modules: Iterable[str] = KERNEL_MODULES) -> str:
    """A digest of the source files of ``modules`` (their contents, in the given order)."""
    digest = hashlib.sha256()
    for name in modules:
        digest.update(name.encode())
        digest.update(Path(importlib.import_module(name).__file__).read_bytes())
    return digest.hexdigest()


def kernels(modules: Iterable[str] = KERNEL_MODULES) -> list[Dispatcher]:
    """The cached compiled functions defined in ``modules``."""
    found = []
    for name in modules:
        for obj in vars(importlib.import_module(name)).values():
            if (
                isinstance(obj, Dispatcher)
                and obj.py_func.__module__ == name
                and hasattr(obj._cache, "cache_path")
            ):
                found.append(obj)
    return found


def refresh(modules: Iterable[str] = KERNEL_MODULES) -> bool:
    """Empty every kernel's cache entries where the stored digest is not that of today's sources;
    returns whether any were emptied. A cache directory that cannot be written is left as it is
    (Numba then caches elsewhere or not at all)."""
    modules = tuple(modules)
    digest = sources_digest(modules)
    by_dir: dict[Path, list[Dispatcher]] = {}
    for kernel in kernels(modules):
        by_dir.setdefault(Path(kernel._cache.cache_path), []).append(kernel)
    emptied = False
    for directory, members in by_dir.items():
        stamp = directory / STAMP
        try:
            if stamp.is_file() and stamp.read_text().strip() == digest:
                continue
            directory.mkdir(parents=True, exist_ok=True)
            for kernel in members:
                kernel._cache.flush()
            stamp.write_text(digest + "\n")
        except OSError:
            continue
        emptied = True
    return emptied
