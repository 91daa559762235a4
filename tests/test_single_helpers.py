"""Shared by the single-agent tests: a small HLUT (cached on disk after the first build)."""

from functools import lru_cache


@lru_cache(maxsize=1)
def small_hlut(pset):
    from primitives.hlut import load_hlut

    return load_hlut(pset, rho=60)
