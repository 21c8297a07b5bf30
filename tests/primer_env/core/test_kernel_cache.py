"""Tests of ``primer_env.core.kernel_cache``: cached kernels are dropped when any kernel file
changed, and kept otherwise."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import primer_env
from primer_env.core import kernel_cache


def _stamps() -> list[Path]:
    dirs = {Path(k._cache.cache_path) for k in kernel_cache.kernels()}
    return [d / kernel_cache.STAMP for d in dirs]


def test_every_module_with_cached_kernels_is_listed() -> None:
    found = {k.py_func.__module__ for k in kernel_cache.kernels()}
    assert found == set(kernel_cache.KERNEL_MODULES)
    # and no module outside the list compiles with a cache
    root = Path(primer_env.__file__).parent
    cached = {
        ".".join(p.relative_to(root.parent).with_suffix("").parts)
        for p in root.rglob("*.py")
        if "njit(cache=True" in p.read_text()
    }
    assert cached == set(kernel_cache.KERNEL_MODULES)


def test_a_stale_digest_empties_the_caches_once_and_the_kernels_still_run() -> None:
    kernel_cache.refresh()
    assert not kernel_cache.refresh()  # the digest is today's: nothing to do
    for stamp in _stamps():
        stamp.write_text("a digest of other sources\n")
    assert kernel_cache.refresh()
    assert all(s.read_text().strip() == kernel_cache.sources_digest() for s in _stamps())
    assert not kernel_cache.refresh()
    env = primer_env.parallel_env(num_drones=2)
    env.reset(seed=0)
    obs = env.step({a: np.zeros(22) for a in env.agents})[0]
    assert set(obs) == set(env.possible_agents)


def test_the_digest_follows_the_sources() -> None:
    both = kernel_cache.sources_digest()
    assert kernel_cache.sources_digest(kernel_cache.KERNEL_MODULES[:-1]) != both
    assert kernel_cache.sources_digest() == both
