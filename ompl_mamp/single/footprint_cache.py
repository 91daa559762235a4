"""The primitive footprints (``tables.PrimitiveFootprints``) on disk, next to the HLUT cache.

Why: they depend only on the primitive set, the clearance cell and the margin, yet building them
takes seconds (about half of a run's setup on a 200 m map), and every ``solve`` or benchmark run
is a new process. The first run on a machine builds and saves them; later runs load them.
A file that does not load or whose checksum fails is rebuilt and overwritten (nothing trusts a
damaged cache), and a cache that cannot be written only costs the time.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mamp_base import budget
from mamp_base.inputs import read_npz_array

FORMAT = "ompl-mamp-footprints/1"


def cache_path(key: str, h: float, margin: float) -> Path:
    from primitives.hlut import cache_dir

    return cache_dir() / f"footprints-{key}-h{h:g}-m{margin:g}.npz"


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    sha = hashlib.sha256()
    for name in sorted(arrays):
        budget.check()  # 27 MB of footprints (the shipped set): read and hashed with the run budget polled
        a = np.ascontiguousarray(arrays[name])
        sha.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        sha.update(a.tobytes())
    return sha.hexdigest()


def load_or_build(cls: type, key: str, h: float, margin: float, build: Callable[[], object]):
    """The footprints of (primitive set ``key``, ``h``, ``margin``): from the cache when intact,
    else ``build()`` (then saved)."""
    path = cache_path(key, h, margin)
    fields = [f.name for f in dataclasses.fields(cls)]
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {n: read_npz_array(z, n) for n in z.files if n != "meta"}
            if meta.get("format") == FORMAT and meta.get("sha256") == _checksum(arrays):
                return cls(**{n: (meta["scalars"][n] if n in meta["scalars"] else arrays[n]) for n in fields})
            logging.getLogger("ompl_mamp.cache").warning("damaged cache file %s: rebuilt", path)
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as err:
            logging.getLogger("ompl_mamp.cache").warning("unreadable cache file %s (%s): rebuilt", path, err)
    fp = build()
    _save(path, fp, fields)
    return fp


def _save(path: Path, fp, fields: list[str]) -> None:
    from mamp_base.errors import UserError
    from mamp_base.files import output

    values = {n: getattr(fp, n) for n in fields}
    arrays = {n: v for n, v in values.items() if isinstance(v, np.ndarray)}
    scalars = {n: v for n, v in values.items() if n not in arrays}
    meta = {"format": FORMAT, "scalars": scalars, "sha256": _checksum(arrays)}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with output(path, "footprint cache") as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
    except (OSError, UserError) as err:
        logging.getLogger("ompl_mamp.cache").warning("cannot cache the footprints in %s: %s", path, err)
