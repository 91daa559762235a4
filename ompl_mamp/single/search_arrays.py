"""Growable arrays of a compiled search: its nodes (a NamedTuple of equal-length arrays, one
field per node attribute) and its open list (a binary heap plus a hash map, ``Open``).

The kernels write into fixed arrays and return ``kernel_args.FULL`` when they are about to run
out; the planner then grows them here (doubling, so growth is amortised) and calls again.
"""

from __future__ import annotations

from typing import NamedTuple, TypeVar

import numpy as np

from ompl_mamp.single import _kernels as K
from ompl_mamp.single.kernel_args import S_HASH, S_HEAP, S_NODES

T = TypeVar("T", bound=tuple)


class Open(NamedTuple):
    """Binary heap on (f ascending, g descending) of node ids, and the hash map key -> node id."""

    hf: np.ndarray
    hg: np.ndarray
    hid: np.ndarray
    hk: np.ndarray  # keys (-1: empty slot); capacity a power of two
    hv: np.ndarray


def new_open(cap: int) -> Open:
    size = 1 << max(4, int(4 * cap - 1).bit_length())
    return Open(
        np.zeros(cap), np.zeros(cap), np.zeros(cap, np.int64), np.full(size, -1, np.int64), np.zeros(size, np.int64)
    )


def new_nodes(cls: type[T], cap: int, dtypes: tuple) -> T:
    return cls(*(np.zeros(cap, t) for t in dtypes))


def grown(a: np.ndarray, used: int, need: int) -> np.ndarray:
    b = np.zeros(2 * len(a) + need, dtype=a.dtype)
    b[:used] = a[:used]
    return b


def grow_records(records: T, used: int, need: int) -> T:
    """``records`` (equal-length arrays, ``used`` of them filled) with room for ``need`` more."""
    if used + need > len(records[0]):
        return type(records)(*(grown(a, used, need) for a in records))
    return records


def grow(nodes: T, op: Open, st: np.ndarray, need: int) -> tuple[T, Open]:
    """Room for ``need`` more nodes, heap entries and hash keys (``st`` holds the counts used)."""
    n, hs, hc = int(st[S_NODES]), int(st[S_HEAP]), int(st[S_HASH])
    nodes = grow_records(nodes, n, need)
    if hs + need > len(op.hf):
        op = op._replace(hf=grown(op.hf, hs, need), hg=grown(op.hg, hs, need), hid=grown(op.hid, hs, need))
    if 2 * (hc + need) > len(op.hk):
        m = len(op.hk)
        while 2 * (hc + need) > m // 2:
            m *= 2
        nk, nv = np.full(m, -1, dtype=np.int64), np.zeros(m, dtype=np.int64)
        K.hash_rehash(op.hk, op.hv, nk, nv)
        op = op._replace(hk=nk, hv=nv)
    return nodes, op


def nbytes(*bundles: tuple) -> int:
    return int(sum(a.nbytes for b in bundles for a in b if isinstance(a, np.ndarray)))
