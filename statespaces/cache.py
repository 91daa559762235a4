"""The one user cache directory of ompl-mamp (compiled kernels, HLUTs): ``$OMPL_MAMP_CACHE``,
else ``$XDG_CACHE_HOME/ompl-mamp``, else ``~/.cache/ompl-mamp``."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    """The cache directory, or a sub-directory of it (not created here)."""
    base = os.environ.get("OMPL_MAMP_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "ompl-mamp"
    )
    return Path(base, *parts)
